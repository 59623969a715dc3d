#include "server/job_service.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "chute/io/atomic_file.hpp"
#include "server/events.hpp"
#include "server/job_json.hpp"
#include "server/run_source.hpp"
#include "server/sha256.hpp"

namespace chute::server {

using nlohmann::json;

struct JobService::Running {
  explicit Running(int w) : worker(w) {}
  int worker;
  std::atomic<bool> stop{false};
  bool cancel = false;      // under mu_: the stop is a cancel, not a shutdown
  std::string store_error;  // worker thread only: an append inside the run failed; the run stops
};

namespace {

constexpr const char* kResultFile = "result.json";

ev::At at_of(const Run& run) { return {run.simulation().step_count(), run.simulation().time()}; }

ProgressState progress_state(const Progress& p) {
  return ProgressState{to_string(p.phase), p.step,         p.t,     p.t_target,    p.fraction,
                       p.steps_per_s,      p.eta_s,        p.ke_per_grain,       p.q_star};
}

ResultText result_document(const Run& run, const std::string& id, bool unfinished) {
  return result_text(run.result(), id, unfinished);
}

void log_line(const std::string& line) {
  const std::string text = "chuted: " + line + "\n";
  std::fwrite(text.data(), 1, text.size(), stderr);
  std::fflush(stderr);
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A file name recorded in an event, safe to join to the job directory.
bool plain_file_name(const std::string& name) {
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
         name.find('\0') == std::string::npos;
}

}  // namespace

// Reports a running job: phases and throttled progress as events, live progress and
// provisional results to the service. Runs on the worker's thread, inside Run::execute.
class JobService::Observer : public RunObserver {
 public:
  Observer(JobService& svc, std::string id, const Run& run, Running& running)
      : svc_(svc), id_(std::move(id)), run_(run), running_(running), last_event_(std::chrono::steady_clock::now()) {}

  void on_phase(Phase p, const Simulation& sim) override {
    const ev::At at{sim.step_count(), sim.time()};
    std::vector<NewEvent> evs{ev::phase_changed(p, at)};
    if (p == Phase::sampling) evs.push_back(ev::steady_reached(at));
    svc_.append_in_run(id_, evs, running_);
  }

  void on_progress(const Progress& p) override {
    last_ = p;
    const auto now = std::chrono::steady_clock::now();
    const bool report = std::chrono::duration<double>(now - last_event_).count() >= svc_.opt_.progress_event_s;
    svc_.set_live(id_, p, report ? result_document(run_, id_, true).text : std::string());
    if (report) {
      svc_.append_in_run(id_, {ev::progress(p)}, running_);
      last_event_ = now;
    }
  }

 private:
  JobService& svc_;
  std::string id_;
  const Run& run_;
  Running& running_;
  std::chrono::steady_clock::time_point last_event_;
  std::optional<Progress> last_;

 public:
  /// Progress where the run stopped, for the job's last progress event.
  Progress final_progress(bool ended) const {
    Progress p = last_.value_or(Progress{});
    p.phase = run_.phase();
    p.t = run_.simulation().time();
    p.step = run_.simulation().step_count();
    if (!run_.series().empty()) p.ke_per_grain = run_.series().back().ke_per_grain;
    p.steps_per_s = 0;
    if (ended) {
      p.t_target = p.t;
      p.fraction = 1;
      p.eta_s = 0;
    }
    return p;
  }
};

JobService::JobService(EventStore& store, ServiceOptions options)
    : store_(store), opt_(std::move(options)), executor_(make_executor(opt_.executor)) {
  if (opt_.workers < 0) opt_.workers = 0;
  if (opt_.cores <= 0) opt_.cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

JobService::~JobService() { shutdown(); }

std::filesystem::path JobService::job_dir(const std::string& id) const { return opt_.data_dir / "jobs" / id; }

const Job& JobService::append_locked(const std::string& id, const std::vector<NewEvent>& events) {
  const Job* j = table_.find(id);
  std::vector<Event> stored;
  try {
    stored = store_.append(id, j ? j->version : 0, events);
  } catch (const StoreError& e) {
    note_fault(true, id, std::string("cannot store event '") + events.front().type + "': " + e.what());
    throw;
  }
  clear_fault(true);
  events_appended_ += stored.size();
  {
    std::unique_lock lock(table_mu_);
    for (const Event& e : stored) table_.apply(e);
  }
  { std::lock_guard wake(events_mu_); }  // after the table's lock: a waiter takes events_mu_, then table_mu_
  events_cv_.notify_all();
  return *table_.find(id);  // the table changes under mu_ only, which the caller holds
}

void JobService::append(const std::string& id, const std::vector<NewEvent>& events) {
  std::lock_guard lock(mu_);
  append_locked(id, events);
}

const Job& JobService::request_append_locked(const std::string& id, const std::vector<NewEvent>& events) {
  try {
    return append_locked(id, events);
  } catch (const StoreError& e) {
    throw ServiceError(ErrorKind::unavailable, "store_unavailable",
                       std::string("the event store cannot write (") + e.what() + "); nothing was changed, try again later");
  }
}

bool JobService::append_retrying(const std::string& id, const std::vector<NewEvent>& events) {
  for (int attempt = 1;; ++attempt) {
    std::unique_lock lock(mu_);
    try {
      append_locked(id, events);
      return true;
    } catch (const StoreError&) {
      // logged by append_locked; wait and try again, unless the service stops
    }
    const auto wait = std::chrono::duration<double>(backoff_s(attempt));
    if (cv_.wait_for(lock, wait, [&] { return stopping_; })) return false;
  }
}

void JobService::append_in_run(const std::string& id, const std::vector<NewEvent>& events, Running& running) {
  if (!running.store_error.empty()) return;  // the run is stopping; later events would be out of order
  try {
    append(id, events);
  } catch (const StoreError& e) {
    running.store_error = e.what();
    running.stop = true;
  }
}

double JobService::backoff_s(int attempt) const {
  double d = opt_.retry_backoff_s;
  for (int k = 1; k < attempt && d < opt_.retry_backoff_max_s; ++k) d *= 2;
  return std::min(d, opt_.retry_backoff_max_s);
}

void JobService::note_fault(bool store, const std::string& id, const std::string& what) {
  log_line("job " + id + ": " + what);
  std::lock_guard lock(fault_mu_);
  (store ? store_fault_ : disk_fault_) = what + " (job " + id + ")";
}

void JobService::clear_fault(bool store) {
  std::lock_guard lock(fault_mu_);
  (store ? store_fault_ : disk_fault_).clear();
}

Health JobService::health() const {
  std::lock_guard lock(fault_mu_);
  Health h;
  if (!store_fault_.empty()) h.cause = "event store: " + store_fault_;
  if (!disk_fault_.empty()) h.cause += (h.cause.empty() ? "" : "; ") + std::string("job directory: ") + disk_fault_;
  h.degraded = !h.cause.empty();
  return h;
}

void JobService::hold_locked(const std::string& id, double delay_s) {
  held_[id] = std::chrono::steady_clock::now() +
              std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(delay_s));
  cv_.notify_all();
}

void JobService::release_held_locked() {
  const auto now = std::chrono::steady_clock::now();
  for (auto it = held_.begin(); it != held_.end();) {
    if (it->second > now || running_.count(it->first)) {  // a worker still holds it: released after
      ++it;
      continue;
    }
    const Job* j = table_.find(it->first);
    if (j && j->status == JobStatus::queued) queue_.insert(queue_key(*j));
    it = held_.erase(it);
  }
}

bool JobService::cancel_asked(Running& running) {
  std::lock_guard lock(mu_);
  return running.cancel;
}

void JobService::start() {
  std::lock_guard lock(mu_);
  if (started_) return;
  started_ = true;
  {
    std::unique_lock tl(table_mu_);
    table_ = JobTable{};
    constexpr std::size_t kBatch = 10000;
    for (;;) {
      const std::vector<Event> batch = store_.read_all(table_.position(), kBatch);
      for (const Event& e : batch) table_.apply(e);
      if (batch.size() < kBatch) break;
    }
  }
  std::vector<Job> jobs;
  for (const auto& [id, job] : table_.jobs()) jobs.push_back(job);
  for (const Job& job : jobs) {
    switch (job.status) {
      case JobStatus::running:
        // a batch job of an executor outlives the daemon: a worker follows it again
        if (!executor_) append_locked(job.id, {ev::suspended("crash_recovery")});
        queue_.insert(queue_key(job));
        break;
      case JobStatus::cancelling:
        if (executor_) queue_.insert(queue_key(job));  // the worker finishes the cancel where the job runs
        else append_locked(job.id, {ev::finished(Status::interrupted, {job.progress.step, job.progress.t})});
        break;
      case JobStatus::queued: queue_.insert(queue_key(job)); break;
      default: break;
    }
  }
  for (int w = 0; w < opt_.workers; ++w) workers_.emplace_back([this, w] { worker_main(w); });
}

void JobService::shutdown() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
    for (auto& [id, r] : running_) r->stop = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
}

void JobService::check_limits(const Spec& spec) const {
  const Limits& L = opt_.limits;
  const std::int64_t n = grain_count(spec);
  if (n > L.max_grains) {
    throw ServiceError(ErrorKind::invalid, "limit_exceeded",
                       "this server runs at most " + std::to_string(L.max_grains) + " grains per job, the spec asks for " +
                           std::to_string(n),
                       "geometry.N");
  }
  if (spec.checkpoint.keep > L.max_checkpoints_kept) {
    throw ServiceError(ErrorKind::invalid, "limit_exceeded",
                       "this server keeps at most " + std::to_string(L.max_checkpoints_kept) +
                           " checkpoints per job, the spec asks for " + std::to_string(spec.checkpoint.keep),
                       "checkpoint.keep");
  }
  const auto& pr = spec.protocol;
  const double t_total = pr.t_start + pr.t_transient_max + pr.t_sample;
  if (t_total > L.max_sim_time) {
    std::ostringstream m;
    m << "t_start + t_transient_max + t_sample = " << t_total << " exceeds this server's limit of " << L.max_sim_time;
    throw ServiceError(ErrorKind::invalid, "limit_exceeded", m.str(), "protocol");
  }
  const double steps = std::min(static_cast<double>(spec.numerics.max_steps.value_or(UINT64_MAX)),
                                t_total / time_step(spec));
  if (steps > static_cast<double>(L.max_steps)) {
    std::ostringstream m;
    m << "the run would take about " << steps << " steps; this server allows at most " << L.max_steps
      << " per job (lower numerics.max_steps or the protocol's times)";
    throw ServiceError(ErrorKind::invalid, "limit_exceeded", m.str(), "numerics.max_steps");
  }
}

std::string JobService::id_of(const Spec& spec) { return sha256_hex(spec_to_json(spec)).substr(0, 16); }

SubmitOutcome JobService::submit(const Spec& spec, int priority) {
  check_limits(spec);
  const std::string canonical = spec_to_json(spec);
  const std::string key = sha256_hex(canonical);
  const std::string id = key.substr(0, 16);
  std::lock_guard lock(mu_);
  if (stopping_) throw ServiceError(ErrorKind::unavailable, "shutting_down", "the daemon is shutting down");
  if (const Job* existing = table_.find(id)) {
    if (existing->key != key) {
      throw ServiceError(ErrorKind::conflict, "id_collision", "another spec has the same job id; change the seed");
    }
    return {snapshot(*existing), false};
  }
  if (queue_.size() >= opt_.limits.max_queued) {
    throw ServiceError(ErrorKind::unavailable, "queue_full",
                       "the queue holds " + std::to_string(queue_.size()) + " jobs, the most this server accepts");
  }
  const Job& job = request_append_locked(id, {ev::submitted(canonical, priority, key)});
  queue_.insert(queue_key(job));
  SubmitOutcome out{snapshot(job), true};
  cv_.notify_one();
  return out;
}

JobSnapshot JobService::snapshot(const Job& job) const {
  JobSnapshot s{job};
  std::lock_guard lock(live_mu_);
  auto it = live_.find(job.id);
  if (it != live_.end() && (job.status == JobStatus::running || job.status == JobStatus::cancelling)) {
    s.job.progress = it->second.progress;
    s.live = true;
    s.provisional_result = !it->second.provisional.empty();
  }
  return s;
}

void JobService::set_live(const std::string& id, const Progress& p, std::string provisional) {
  std::lock_guard lock(live_mu_);
  Live& l = live_[id];
  l.progress = progress_state(p);
  if (!provisional.empty()) l.provisional = std::move(provisional);
}

std::optional<JobSnapshot> JobService::get(const std::string& id) const {
  std::shared_lock lock(table_mu_);
  const Job* j = table_.find(id);
  if (!j) return std::nullopt;
  return snapshot(*j);
}

JobPage JobService::list(std::optional<JobStatus> status, std::size_t offset, std::size_t limit) const {
  std::shared_lock lock(table_mu_);
  std::vector<const Job*> match;
  for (const auto& [id, job] : table_.jobs()) {
    if (!status || job.status == *status) match.push_back(&job);
  }
  std::sort(match.begin(), match.end(),
            [](const Job* a, const Job* b) { return a->submit_position > b->submit_position; });
  JobPage page;
  page.total = match.size();
  for (std::size_t k = offset; k < match.size() && page.jobs.size() < limit; ++k) page.jobs.push_back(snapshot(*match[k]));
  return page;
}

std::vector<Event> JobService::events(const std::string& id, std::int64_t after_version, std::size_t limit) const {
  {
    std::shared_lock lock(table_mu_);
    if (!table_.find(id)) throw ServiceError(ErrorKind::not_found, "not_found", "no job " + id);
  }
  return store_.read_stream(id, after_version, limit);
}

bool JobService::wait_for_events(const std::string& id, std::int64_t after_version,
                                 std::chrono::milliseconds timeout) const {
  std::unique_lock lock(events_mu_);
  return events_cv_.wait_for(lock, timeout, [&] {
    std::shared_lock table(table_mu_);
    const Job* j = table_.find(id);
    return j && j->version > after_version;
  });
}

ResultDocument JobService::profiles(const std::string& id) const {
  const std::optional<JobSnapshot> s = get(id);
  if (!s) throw ServiceError(ErrorKind::not_found, "not_found", "no job " + id);
  const Job& j = s->job;
  if (j.result_file && plain_file_name(*j.result_file)) {
    return {read_file(job_dir(id) / *j.result_file), j.result_provisional};
  }
  {
    std::lock_guard lock(live_mu_);
    auto it = live_.find(id);
    if (s->live && it != live_.end() && !it->second.provisional.empty()) return {it->second.provisional, true};
  }
  switch (j.status) {
    case JobStatus::queued:
      throw ServiceError(ErrorKind::not_ready, "not_ready", "job " + id + " is queued; profiles appear once it runs");
    case JobStatus::running:
    case JobStatus::cancelling:
      throw ServiceError(ErrorKind::not_ready, "not_ready",
                         "job " + id + " is running; provisional profiles appear with its first progress report");
    case JobStatus::failed:
      throw ServiceError(ErrorKind::not_ready, "no_result", "job " + id + " failed and has no profiles: " + j.error);
    default:
      throw ServiceError(ErrorKind::not_ready, "no_result", "job " + id + " has no published result");
  }
}

std::filesystem::path JobService::checkpoint_file(const std::string& id) const {
  const std::optional<JobSnapshot> s = get(id);
  if (!s) throw ServiceError(ErrorKind::not_found, "not_found", "no job " + id);
  const auto& cps = s->job.checkpoints;
  for (auto it = cps.rbegin(); it != cps.rend(); ++it) {
    if (!plain_file_name(it->file)) continue;
    const std::filesystem::path p = job_dir(id) / it->file;
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec) && !checkpoint_problem(p)) return p;
  }
  throw ServiceError(ErrorKind::not_found, "no_checkpoint", "job " + id + " has no checkpoint");
}

JobSnapshot JobService::cancel(const std::string& id) {
  std::lock_guard lock(mu_);
  const Job* j = table_.find(id);
  if (!j) throw ServiceError(ErrorKind::not_found, "not_found", "no job " + id);
  auto running = running_.find(id);
  switch (j->status) {
    case JobStatus::queued:
      // a job that an executor has submitted is cancelled where it runs, by the worker that takes it
      if (running == running_.end() && (!executor_ || j->slurm_job.empty())) {
        const QueueKey key = queue_key(*j);
        const Job& after = request_append_locked(
            id, {ev::cancel_requested(), ev::finished(Status::interrupted, {j->progress.step, j->progress.t})});
        queue_.erase(key);
        held_.erase(id);
        return snapshot(after);
      }
      [[fallthrough]];  // taken by a worker that has not started it yet
    case JobStatus::running: {
      const Job& after = request_append_locked(id, {ev::cancel_requested()});
      if (running != running_.end()) {
        running->second->cancel = true;
        running->second->stop = true;
      }
      return snapshot(after);
    }
    case JobStatus::cancelling: return snapshot(*j);
    default:
      throw ServiceError(ErrorKind::conflict, "invalid_transition",
                         std::string("job ") + id + " is " + to_string(j->status) +
                             "; only queued or running jobs can be cancelled");
  }
}

JobSnapshot JobService::resume(const std::string& id) {
  std::lock_guard lock(mu_);
  const Job* j = table_.find(id);
  if (!j) throw ServiceError(ErrorKind::not_found, "not_found", "no job " + id);
  if (j->status != JobStatus::cancelled && j->status != JobStatus::failed) {
    throw ServiceError(ErrorKind::conflict, "invalid_transition",
                       std::string("job ") + id + " is " + to_string(j->status) +
                           "; only cancelled or failed jobs can be resumed");
  }
  if (stopping_) throw ServiceError(ErrorKind::unavailable, "shutting_down", "the daemon is shutting down");
  const Job& after = request_append_locked(id, {ev::resume_requested()});
  infra_failures_.erase(id);
  queue_.insert(queue_key(after));
  cv_.notify_one();
  return snapshot(after);
}

Metrics JobService::metrics() const {
  Metrics m;
  for (JobStatus s : kJobStatuses) m.jobs_by_status[to_string(s)] = 0;
  {
    std::shared_lock lock(table_mu_);
    for (const auto& [id, job] : table_.jobs()) {
      ++m.jobs_by_status[to_string(job.status)];
      if (job.status == JobStatus::queued) ++m.queued;
    }
    m.log_position = table_.position();
  }
  {
    std::lock_guard lock(live_mu_);
    for (const auto& [id, l] : live_) m.steps_per_s += l.progress.steps_per_s;
  }
  m.events_appended = events_appended_.load();
  m.busy_workers = busy_.load();
  m.workers = opt_.workers;
  return m;
}

JobTable JobService::table() const {
  std::shared_lock lock(table_mu_);
  return table_;
}

void JobService::worker_main(int worker) {
  for (;;) {
    Job job;
    Running* running = nullptr;
    {
      std::unique_lock lock(mu_);
      for (;;) {
        if (stopping_) return;
        release_held_locked();
        if (!queue_.empty()) break;
        if (held_.empty()) {
          cv_.wait(lock);
        } else {
          auto first = held_.begin()->second;
          for (const auto& [hid, when] : held_) first = std::min(first, when);
          cv_.wait_until(lock, first);
        }
      }
      const std::string id = std::get<2>(*queue_.begin());
      queue_.erase(queue_.begin());
      job = *table_.find(id);
      running = running_.emplace(id, std::make_unique<Running>(worker)).first->second.get();
      if (job.status == JobStatus::cancelling || job.cancel_requested) running->cancel = running->stop = true;
      ++busy_;
    }
    if (executor_) run_on_executor(worker, job, *running);
    else run_job(worker, job, *running);
    --busy_;
    {
      std::lock_guard lock(live_mu_);
      live_.erase(job.id);
    }
    std::lock_guard lock(mu_);
    running_.erase(job.id);
  }
}

void JobService::run_job(int worker, const Job& job, Running& running) {
  const std::string& id = job.id;
  ev::At at{job.progress.step, job.progress.t};
  bool begun = false;  // the started or resumed event is stored: the log says running
  try {
    Spec spec = parse_stored_spec(job.spec_json);
    const int threads = job.threads > 0                  ? job.threads
                        : spec.numerics.threads > 0      ? spec.numerics.threads
                                                         : std::max(1, opt_.cores / std::max(1, opt_.workers));
    spec.numerics.threads = threads;
    const std::filesystem::path dir = job_dir(id);
    std::filesystem::create_directories(dir);

    OpenedRun opened = open_run(spec, dir);
    Run& run = *opened.run;
    std::vector<NewEvent> begin;
    for (const auto& [file, why] : opened.rejected) begin.push_back(ev::checkpoint_rejected(file, why));
    // the list follows the directory, also where the store missed a write or a removal
    const std::vector<std::string> on_disk = checkpoint_files(dir);
    for (const CheckpointRef& c : job.checkpoints) {
      const bool rejected = std::any_of(opened.rejected.begin(), opened.rejected.end(),
                                        [&](const auto& r) { return r.first == c.file; });
      if (!rejected && std::find(on_disk.begin(), on_disk.end(), c.file) == on_disk.end()) {
        begin.push_back(ev::checkpoint_removed(c.file));
      }
    }
    for (const std::string& file : on_disk) {
      const bool listed = std::any_of(job.checkpoints.begin(), job.checkpoints.end(),
                                      [&](const CheckpointRef& c) { return c.file == file; });
      if (listed) continue;
      const std::optional<CheckpointRef> ref =
          opened.restored_from && opened.restored_from->file == file ? opened.restored_from : checkpoint_ref(dir / file);
      if (ref) begin.push_back(ev::checkpoint_written(ref->file, {ref->step, ref->t}, ref->checksum));
    }
    if (job.starts == 0 && !opened.restored_from) {
      begin.push_back(ev::started(worker, threads));
    } else {
      begin.push_back(ev::resumed(worker, threads,
                                  opened.restored_from ? std::optional(opened.restored_from->file) : std::nullopt,
                                  at_of(run), run.phase()));
    }
    try {
      append(id, begin);
    } catch (const StoreError&) {
      // the job is still queued in the log: back to the queue once the store may write again
      std::lock_guard lock(mu_);
      hold_locked(id, backoff_s(1));
      return;
    }
    begun = true;

    Observer observer(*this, id, run, running);
    run.add_observer(&observer);
    run.set_progress_interval(std::min(0.5, opt_.progress_event_s));
    const Status status = execute_checkpointed(run, dir, &running.stop, [&](const CheckpointNote& n) {
      switch (n.kind) {
        case CheckpointNote::Kind::written:
          clear_fault(false);
          append_in_run(id, {ev::checkpoint_written(n.ref.file, {n.ref.step, n.ref.t}, n.ref.checksum)}, running);
          break;
        case CheckpointNote::Kind::removed: append_in_run(id, {ev::checkpoint_removed(n.ref.file)}, running); break;
        case CheckpointNote::Kind::failed:
          note_fault(false, id, "checkpoint " + n.ref.file + " failed: " + n.detail);
          append_in_run(id, {ev::checkpoint_failed(n.ref.file, n.detail)}, running);
          break;
      }
    });
    at = at_of(run);
    const bool cancel = cancel_asked(running);
    if (status == Status::interrupted && !cancel && !running.store_error.empty()) {
      throw StoreError(running.store_error);
    }
    if (status == Status::interrupted) {
      std::vector<NewEvent> end{ev::progress(observer.final_progress(false))};
      if (cancel) {
        // a cancel ends cancelled even where the directory cannot take the partial result
        const ResultText doc = result_document(run, id, true);
        try {
          write_file_atomically(dir / kResultFile, doc.text);
          end.push_back(ev::result_published(kResultFile, doc.text.size(), sha256_hex(doc.text), true));
        } catch (const std::exception& e) {
          note_fault(false, id, std::string("the partial result of the cancelled job is not saved: ") + e.what());
        }
        end.push_back(ev::finished(Status::interrupted, at));
      } else {
        end.push_back(ev::suspended("shutdown"));
      }
      append_retrying(id, end);
      return;
    }
    const ResultText doc = result_document(run, id, false);
    write_file_atomically(dir / kResultFile, doc.text);
    clear_fault(false);
    const bool stored =
        append_retrying(id, {ev::progress(observer.final_progress(true)),
                             ev::result_published(kResultFile, doc.text.size(), sha256_hex(doc.text), doc.provisional),
                             status == Status::failed && !run.diagnostic().empty() ? ev::failed(run.diagnostic(), at)
                                                                                   : ev::finished(status, at)});
    if (stored) {
      std::lock_guard lock(mu_);
      infra_failures_.erase(id);
    }
  } catch (const SpecError& e) {
    append_retrying(id, {ev::failed(e.what(), at)});
  } catch (const std::logic_error& e) {
    append_retrying(id, {ev::failed(e.what(), at)});
  } catch (const StoreError& e) {
    // the run stopped because the store could not write; suspend it once the store writes again
    log_line("job " + id + ": suspended, the event store cannot write: " + e.what());
    if (!append_retrying(id, {ev::suspended(std::string("store: ") + e.what())})) return;
    std::lock_guard lock(mu_);
    hold_locked(id, 0);
  } catch (const std::exception& e) {
    infrastructure_failure(job, running, e.what(), begun, at);
  }
}

// The executor's view of the job it runs.
class JobService::Host : public JobHost {
 public:
  Host(JobService& svc, const Job& job, Running& running) : svc_(svc), job_(job), running_(running) {}
  const Job& job() const override { return job_; }
  Job current() const override {
    std::shared_lock lock(svc_.table_mu_);
    const Job* j = svc_.table_.find(job_.id);
    return j ? *j : job_;
  }
  std::filesystem::path dir() const override { return svc_.job_dir(job_.id); }
  void append(const std::vector<NewEvent>& events) override { svc_.append(job_.id, events); }
  bool append_retrying(const std::vector<NewEvent>& events) override { return svc_.append_retrying(job_.id, events); }
  bool stop_asked() const override { return running_.stop.load(); }
  bool cancel_asked() const override { return svc_.cancel_asked(running_); }
  void set_live(const Progress& p, std::string provisional) override {
    svc_.set_live(job_.id, p, std::move(provisional));
  }
  void wait(double seconds) override {
    // in short sleeps: the workers' condition variable wakes workers for new jobs, not this
    using Clock = std::chrono::steady_clock;
    const Clock::time_point end =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (!running_.stop.load() && Clock::now() < end) {
      std::this_thread::sleep_for(std::min<Clock::duration>(std::chrono::milliseconds(50), end - Clock::now()));
    }
  }
  double progress_event_s() const override { return svc_.opt_.progress_event_s; }

 private:
  JobService& svc_;
  const Job& job_;
  Running& running_;
};

void JobService::run_on_executor(int worker, const Job& job, Running& running) {
  Host host(*this, job, running);
  executor_->run(worker, host);
}

void JobService::infrastructure_failure(const Job& job, Running& running, const std::string& what, bool begun,
                                        ev::At at) {
  const std::string& id = job.id;
  note_fault(false, id, what);
  if (cancel_asked(running)) {
    append_retrying(id, {ev::finished(Status::interrupted, at)});
    return;
  }
  int attempt = 0;
  {
    std::lock_guard lock(mu_);
    attempt = ++infra_failures_[id];
  }
  if (attempt > opt_.infra_retries) {
    log_line("job " + id + ": failed after " + std::to_string(opt_.infra_retries) +
             " retries; POST /v1/jobs/" + id + "/resume runs it again");
    if (append_retrying(id, {ev::failed("infrastructure: " + what, at, ev::Cause::infrastructure)})) {
      std::lock_guard lock(mu_);
      infra_failures_.erase(id);
    }
    return;
  }
  const double delay = backoff_s(attempt);
  log_line("job " + id + ": retry " + std::to_string(attempt) + " of " + std::to_string(opt_.infra_retries) +
           " in " + std::to_string(delay) + " s");
  if (begun && !append_retrying(id, {ev::suspended("infrastructure: " + what)})) return;
  std::lock_guard lock(mu_);
  hold_locked(id, delay);
}

}  // namespace chute::server
