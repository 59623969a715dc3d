#pragma once
// The job table: a projection folded from the event log. `apply` is a pure function of
// the job and one event, so replaying the log rebuilds exactly the table the daemon had.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "chute/run/job_vocabulary.hpp"
#include "server/event_store.hpp"

namespace chute::server {

// JobStatus, its names, is_final and has_final_result: chute/run/job_vocabulary.hpp
using chute::JobStatus;

struct CheckpointRef {
  std::string file;      ///< name inside the job directory
  std::uint64_t step = 0;
  double t = 0;
  std::string checksum;
  bool operator==(const CheckpointRef&) const = default;
};

/// Progress as last reported (by a progress event, or live by a running worker).
struct ProgressState {
  std::string phase = "spinup";
  std::uint64_t step = 0;
  double t = 0;
  double t_target = 0;
  double fraction = 0;
  double steps_per_s = 0;
  double eta_s = -1;
  double ke_per_grain = 0;
  double q_star = 0;
  bool operator==(const ProgressState&) const = default;
};

struct Job {
  std::string id;                   ///< also the stream name
  std::int64_t version = 0;         ///< version of the last event folded in
  std::int64_t submit_position = 0; ///< global position of `submitted`: orders "newest first"
  std::int64_t queue_position = 0;  ///< FIFO key within a priority (submission or resume request)
  JobStatus status = JobStatus::queued;
  int priority = 0;                 ///< higher runs first
  std::string spec_json;            ///< canonical spec
  std::string key;                  ///< sha256 of spec_json
  ProgressState progress;
  std::vector<CheckpointRef> checkpoints;    ///< on disk, oldest first
  std::vector<std::string> rejected_checkpoints;  ///< "file: reason", refused at a resume
  int checkpoint_failures = 0;               ///< writes that failed
  std::optional<std::string> result_file;    ///< published result (name inside the job directory)
  bool result_provisional = false;
  std::optional<double> steady_at;  ///< simulated time at which the flow became steady
  std::string error;                ///< failure reason
  std::string failure;              ///< "simulation" or "infrastructure" for a failed job, else empty
  std::string suspended_reason;     ///< last suspension, empty when none
  int threads = 0;                  ///< engine threads of the run (0 before it starts); kept on resume
  int starts = 0;                   ///< started events (a job runs from scratch once)
  int resumes = 0;
  bool cancel_requested = false;
  std::string slurm_job;            ///< the newest Slurm batch job of the job (slurm executor), else empty
  std::string submitted_at, started_at, finished_at, updated_at;
  bool operator==(const Job&) const = default;
};

/// Folds one event of the job's own stream into the job.
void apply(Job& job, const Event& e);

class JobTable {
 public:
  /// Folds an event of any stream; `submitted` creates the job, events of unknown streams are ignored.
  void apply(const Event& e);
  const Job* find(const std::string& id) const;
  const Job* find_by_key(const std::string& key) const;
  const std::map<std::string, Job>& jobs() const { return jobs_; }
  /// Position of the last event folded in.
  std::int64_t position() const { return position_; }
  bool operator==(const JobTable& o) const { return jobs_ == o.jobs_; }

 private:
  std::map<std::string, Job> jobs_;
  std::map<std::string, std::string> by_key_;
  std::int64_t position_ = 0;
};

/// The table folded from a whole log.
JobTable replay(const std::vector<Event>& log);

}  // namespace chute::server
