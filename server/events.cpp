#include "server/events.hpp"

#include <nlohmann/json.hpp>

namespace chute::server::ev {

using nlohmann::json;

namespace {
NewEvent make(const char* type, const json& data) { return NewEvent{type, data.dump()}; }
json at_fields(At at) { return {{"step", at.step}, {"t", at.t}}; }
}  // namespace

NewEvent submitted(const std::string& canonical_spec_json, int priority, const std::string& key) {
  return make(kSubmitted, {{"spec", json::parse(canonical_spec_json)}, {"priority", priority}, {"key", key}});
}

NewEvent started(int worker, int threads) { return make(kStarted, {{"worker", worker}, {"threads", threads}}); }

NewEvent resumed(int worker, int threads, const std::optional<std::string>& checkpoint_file, At at, Phase phase) {
  json d = at_fields(at);
  d["worker"] = worker;
  d["threads"] = threads;
  d["checkpoint"] = checkpoint_file ? json(*checkpoint_file) : json(nullptr);
  d["phase"] = to_string(phase);
  return make(kResumed, d);
}

NewEvent phase_changed(Phase phase, At at) {
  json d = at_fields(at);
  d["phase"] = to_string(phase);
  return make(kPhaseChanged, d);
}

NewEvent progress(const Progress& p) {
  return make(kProgress, {{"phase", to_string(p.phase)},
                          {"step", p.step},
                          {"t", p.t},
                          {"t_target", p.t_target},
                          {"fraction", p.fraction},
                          {"steps_per_s", p.steps_per_s},
                          {"eta_s", p.eta_s},
                          {"ke_per_grain", p.ke_per_grain},
                          {"q_star", p.q_star}});
}

NewEvent checkpoint_written(const std::string& file, At at, const std::string& checksum) {
  json d = at_fields(at);
  d["file"] = file;
  d["checksum"] = checksum;
  return make(kCheckpointWritten, d);
}

NewEvent checkpoint_rejected(const std::string& file, const std::string& reason) {
  return make(kCheckpointRejected, {{"file", file}, {"reason", reason}});
}

NewEvent checkpoint_removed(const std::string& file) { return make(kCheckpointRemoved, {{"file", file}}); }

NewEvent checkpoint_failed(const std::string& file, const std::string& reason) {
  return make(kCheckpointFailed, {{"file", file}, {"reason", reason}});
}

NewEvent steady_reached(At at) { return make(kSteadyReached, at_fields(at)); }

NewEvent result_published(const std::string& file, std::uint64_t bytes, const std::string& sha256, bool provisional) {
  return make(kResultPublished, {{"file", file}, {"bytes", bytes}, {"sha256", sha256}, {"provisional", provisional}});
}

NewEvent finished(Status status, At at) {
  const char* type = kFailed;
  switch (status) {
    case Status::steady: type = kCompleted; break;
    case Status::jammed: type = kJammed; break;
    case Status::not_steady: type = kNotSteady; break;
    case Status::capped: type = kCapped; break;
    case Status::interrupted: type = kCancelled; break;
    case Status::running:
    case Status::failed: type = kFailed; break;
  }
  json d = at_fields(at);
  d["status"] = to_string(status);
  if (status == Status::running || status == Status::failed) {
    d["reason"] = std::string("run ended with status ") + to_string(status);
  }
  return make(type, d);
}

NewEvent failed(const std::string& reason, At at, Cause cause) {
  json d = at_fields(at);
  d["reason"] = reason;
  d["cause"] = cause == Cause::infrastructure ? "infrastructure" : "simulation";
  return make(kFailed, d);
}

NewEvent cancel_requested() { return make(kCancelRequested, json::object()); }
NewEvent suspended(const std::string& reason) { return make(kSuspended, {{"reason", reason}}); }
NewEvent resume_requested() { return make(kResumeRequested, json::object()); }
NewEvent slurm_submitted(const std::string& slurm_job, const std::string& partition, int threads) {
  return make(kSlurmSubmitted, {{"slurm_job", slurm_job}, {"partition", partition}, {"threads", threads}});
}

}  // namespace chute::server::ev
