#pragma once
// The job event schema: every change of a job is one of these events in the job's stream.
// Data fields (a JSON object; times are simulated time [sqrt(d/g)], steps are engine steps):
//
//   submitted           spec (canonical, defaults filled), priority (int), key (sha256 of spec)
//   started             worker (int), threads (int)
//   resumed             worker, threads, checkpoint (file name or null: from scratch), step, t, phase
//   phase_changed       phase (spinup|transient|sampling|done), step, t
//   progress            phase, step, t, t_target, fraction (0..1), steps_per_s, eta_s,
//                       ke_per_grain [mgd], q_star
//   checkpoint_written  file (name inside the job directory), step, t, checksum; a file
//                       written again under the same name replaces its entry
//   checkpoint_rejected file, reason (refused at a resume and set aside as file.rejected,
//                       or file.rejected.N when that name is taken); the file leaves the list
//   checkpoint_removed  file (pruned: only the spec's checkpoint.keep newest stay)
//   checkpoint_failed   file, reason (a write that failed; the run goes on)
//   steady_reached      step, t
//   result_published    file, bytes, sha256, provisional (bool)
//   completed | jammed | not_steady | capped | cancelled
//                       status (the run's status), step, t
//   failed              reason, step, t, cause: "simulation" (the run itself failed) or
//                       "infrastructure" (I/O, disk full, permission: retried, then left here)
//   cancel_requested    (none)
//   suspended           reason: "shutdown" (SIGTERM), "crash_recovery" (found running at start),
//                       "infrastructure: ..." (a passing I/O fault; retried after a backoff) or
//                       "store: ..." (the event store could not write; retried once it can)
//   resume_requested    (none)
//   slurm_submitted     slurm_job (the scheduler's job id, text), partition, threads: the slurm
//                       executor submitted the job as this batch job (again after a time limit,
//                       a preemption or a lost node); the job stays queued until Slurm starts it
//
// A job's life: submitted → started → (phase_changed | progress | checkpoint_*)* →
// result_published → one final event; cancel_requested → cancelled, resume_requested →
// resumed; suspended → resumed. Readers ignore unknown types and unknown fields.
#include <cstdint>
#include <optional>
#include <string>

#include "chute/run/run_events.hpp"
#include "server/event_store.hpp"

namespace chute::server::ev {

inline constexpr const char* kSubmitted = "submitted";
inline constexpr const char* kStarted = "started";
inline constexpr const char* kResumed = "resumed";
inline constexpr const char* kPhaseChanged = "phase_changed";
inline constexpr const char* kProgress = "progress";
inline constexpr const char* kCheckpointWritten = "checkpoint_written";
inline constexpr const char* kCheckpointRejected = "checkpoint_rejected";
inline constexpr const char* kCheckpointRemoved = "checkpoint_removed";
inline constexpr const char* kCheckpointFailed = "checkpoint_failed";
inline constexpr const char* kSteadyReached = "steady_reached";
inline constexpr const char* kResultPublished = "result_published";
inline constexpr const char* kCompleted = "completed";
inline constexpr const char* kJammed = "jammed";
inline constexpr const char* kNotSteady = "not_steady";
inline constexpr const char* kCapped = "capped";
inline constexpr const char* kFailed = "failed";
inline constexpr const char* kCancelRequested = "cancel_requested";
inline constexpr const char* kCancelled = "cancelled";
inline constexpr const char* kSuspended = "suspended";
inline constexpr const char* kResumeRequested = "resume_requested";
inline constexpr const char* kSlurmSubmitted = "slurm_submitted";

/// Where a run stands: its step and simulated time.
struct At {
  std::uint64_t step = 0;
  double t = 0;
};

NewEvent submitted(const std::string& canonical_spec_json, int priority, const std::string& key);
NewEvent started(int worker, int threads);
NewEvent resumed(int worker, int threads, const std::optional<std::string>& checkpoint_file, At at, Phase phase);
NewEvent phase_changed(Phase phase, At at);
NewEvent progress(const Progress& p);
NewEvent checkpoint_written(const std::string& file, At at, const std::string& checksum);
NewEvent checkpoint_rejected(const std::string& file, const std::string& reason);
NewEvent checkpoint_removed(const std::string& file);
NewEvent checkpoint_failed(const std::string& file, const std::string& reason);
NewEvent steady_reached(At at);
NewEvent result_published(const std::string& file, std::uint64_t bytes, const std::string& sha256, bool provisional);
/// The final event for a run that ended with `status` (steady → completed, interrupted → cancelled).
NewEvent finished(Status status, At at);
/// How a job failed: its run failed (not retried), or the machine failed it (retried first).
enum class Cause { simulation, infrastructure };
NewEvent failed(const std::string& reason, At at, Cause cause = Cause::simulation);
NewEvent cancel_requested();
NewEvent suspended(const std::string& reason);
NewEvent resume_requested();
NewEvent slurm_submitted(const std::string& slurm_job, const std::string& partition, int threads);

}  // namespace chute::server::ev
