#include "server/jobs.hpp"

#include <nlohmann/json.hpp>

#include "server/events.hpp"

namespace chute::server {

using nlohmann::json;

namespace {

template <class T>
T field(const json& d, const char* key, T fallback) {
  auto it = d.find(key);
  if (it == d.end() || it->is_null()) return fallback;
  try {
    return it->get<T>();
  } catch (const json::exception&) {
    return fallback;
  }
}

void take_position(ProgressState& p, const json& d) {
  p.step = field<std::uint64_t>(d, "step", p.step);
  p.t = field<double>(d, "t", p.t);
}

void end_progress(ProgressState& p, const json& d) {
  take_position(p, d);
  p.steps_per_s = 0;
  p.eta_s = 0;
}

void finish(Job& job, JobStatus status, const Event& e, const json& d) {
  job.status = status;
  job.cancel_requested = false;
  job.finished_at = e.time;
  end_progress(job.progress, d);
  if (status != JobStatus::cancelled && status != JobStatus::failed) job.progress.fraction = 1;
  if (status == JobStatus::cancelled) job.progress.eta_s = -1;
}

}  // namespace

void apply(Job& job, const Event& e) {
  json d;
  try {
    d = json::parse(e.data);
  } catch (const json::parse_error&) {
    d = json::object();
  }
  if (!d.is_object()) d = json::object();
  job.version = e.version;
  job.updated_at = e.time;
  const std::string& t = e.type;
  const JobStatus live = job.cancel_requested ? JobStatus::cancelling : JobStatus::running;

  if (t == ev::kSubmitted) {
    job.id = e.stream;
    job.submit_position = e.position;
    job.queue_position = e.position;
    job.status = JobStatus::queued;
    job.spec_json = d.contains("spec") ? d["spec"].dump() : "{}";
    job.priority = field<int>(d, "priority", 0);
    job.key = field<std::string>(d, "key", "");
    job.submitted_at = e.time;
  } else if (t == ev::kStarted) {
    job.status = live;
    ++job.starts;
    job.threads = field<int>(d, "threads", job.threads);
    job.started_at = e.time;
    job.progress = ProgressState{};
    job.suspended_reason.clear();
    job.error.clear();
    job.failure.clear();
  } else if (t == ev::kResumed) {
    job.status = live;
    ++job.resumes;
    job.threads = field<int>(d, "threads", job.threads);
    if (job.started_at.empty()) job.started_at = e.time;
    job.progress.phase = field<std::string>(d, "phase", job.progress.phase);
    take_position(job.progress, d);
    job.progress.steps_per_s = 0;
    job.progress.eta_s = -1;
    job.result_file.reset();
    job.result_provisional = false;
    job.finished_at.clear();
    job.error.clear();
    job.failure.clear();
    job.suspended_reason.clear();
  } else if (t == ev::kPhaseChanged) {
    job.progress.phase = field<std::string>(d, "phase", job.progress.phase);
    take_position(job.progress, d);
  } else if (t == ev::kProgress) {
    ProgressState& p = job.progress;
    p.phase = field<std::string>(d, "phase", p.phase);
    take_position(p, d);
    p.t_target = field<double>(d, "t_target", p.t_target);
    p.fraction = field<double>(d, "fraction", p.fraction);
    p.steps_per_s = field<double>(d, "steps_per_s", p.steps_per_s);
    p.eta_s = field<double>(d, "eta_s", p.eta_s);
    p.ke_per_grain = field<double>(d, "ke_per_grain", p.ke_per_grain);
    p.q_star = field<double>(d, "q_star", p.q_star);
  } else if (t == ev::kCheckpointWritten) {
    CheckpointRef ref{field<std::string>(d, "file", ""), field<std::uint64_t>(d, "step", 0), field<double>(d, "t", 0.0),
                      field<std::string>(d, "checksum", "")};
    std::erase_if(job.checkpoints, [&](const CheckpointRef& c) { return c.file == ref.file; });
    job.checkpoints.push_back(std::move(ref));
  } else if (t == ev::kCheckpointRejected) {
    const std::string file = field<std::string>(d, "file", "");
    job.rejected_checkpoints.push_back(file + ": " + field<std::string>(d, "reason", ""));
    std::erase_if(job.checkpoints, [&](const CheckpointRef& c) { return c.file == file; });
  } else if (t == ev::kCheckpointRemoved) {
    const std::string file = field<std::string>(d, "file", "");
    std::erase_if(job.checkpoints, [&](const CheckpointRef& c) { return c.file == file; });
  } else if (t == ev::kCheckpointFailed) {
    ++job.checkpoint_failures;
  } else if (t == ev::kSteadyReached) {
    job.steady_at = field<double>(d, "t", 0.0);
  } else if (t == ev::kResultPublished) {
    job.result_file = field<std::string>(d, "file", "");
    job.result_provisional = field<bool>(d, "provisional", false);
  } else if (t == ev::kCompleted) {
    finish(job, JobStatus::completed, e, d);
  } else if (t == ev::kJammed) {
    finish(job, JobStatus::jammed, e, d);
  } else if (t == ev::kNotSteady) {
    finish(job, JobStatus::not_steady, e, d);
  } else if (t == ev::kCapped) {
    finish(job, JobStatus::capped, e, d);
  } else if (t == ev::kFailed) {
    finish(job, JobStatus::failed, e, d);
    job.error = field<std::string>(d, "reason", "failed");
    job.failure = field<std::string>(d, "cause", "simulation");
  } else if (t == ev::kCancelRequested) {
    if (job.status == JobStatus::queued || job.status == JobStatus::running) {
      job.cancel_requested = true;
      job.status = JobStatus::cancelling;
    }
  } else if (t == ev::kCancelled) {
    finish(job, JobStatus::cancelled, e, d);
  } else if (t == ev::kSuspended) {
    job.status = JobStatus::queued;
    job.suspended_reason = field<std::string>(d, "reason", "");
    job.progress.steps_per_s = 0;
    job.progress.eta_s = -1;
  } else if (t == ev::kResumeRequested) {
    job.status = JobStatus::queued;
    job.queue_position = e.position;
    job.cancel_requested = false;
    job.finished_at.clear();
    job.slurm_job.clear();  // a resumed job is submitted anew
  } else if (t == ev::kSlurmSubmitted) {
    job.slurm_job = field<std::string>(d, "slurm_job", "");
    job.threads = field<int>(d, "threads", job.threads);
  }
}

void JobTable::apply(const Event& e) {
  position_ = std::max(position_, e.position);
  auto it = jobs_.find(e.stream);
  if (it == jobs_.end()) {
    if (e.type != ev::kSubmitted) return;
    it = jobs_.emplace(e.stream, Job{}).first;
  }
  server::apply(it->second, e);
  if (e.type == ev::kSubmitted) by_key_[it->second.key] = e.stream;
}

const Job* JobTable::find(const std::string& id) const {
  auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : &it->second;
}

const Job* JobTable::find_by_key(const std::string& key) const {
  auto it = by_key_.find(key);
  return it == by_key_.end() ? nullptr : find(it->second);
}

JobTable replay(const std::vector<Event>& log) {
  JobTable t;
  for (const Event& e : log) t.apply(e);
  return t;
}

}  // namespace chute::server
