#pragma once
// The job service: submissions, the scheduler and its workers, and the job table.
// Every change is an event appended to the store and folded into the table in the same
// critical section, so the table always equals a replay of the log. Handlers call this;
// it calls the core Run.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <shared_mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "chute/spec/spec.hpp"
#include "server/event_store.hpp"
#include "server/events.hpp"
#include "server/executor.hpp"
#include "server/jobs.hpp"

namespace chute {
struct Progress;  // chute/run/run.hpp
}

namespace chute::server {

/// What one job may ask for; a submission past a limit is refused, naming the field.
struct Limits {
  std::int64_t max_grains = 200000;      ///< mobile grains per job
  double max_sim_time = 1e5;             ///< t_start + t_transient_max + t_sample [sqrt(d/g)]
  std::uint64_t max_steps = 2000000000;  ///< engine steps per job (max_steps, or the protocol's length / dt)
  std::size_t max_queued = 10000;        ///< jobs waiting in the queue
  int max_checkpoints_kept = 10;         ///< checkpoint.keep: files kept per job
};

struct ServiceOptions {
  std::filesystem::path data_dir;        ///< jobs/<id>/ holds each job's result and checkpoints
  int workers = 1;                       ///< jobs run at once (0: queue only)
  int cores = 0;                         ///< cores shared by the workers (0: all)
  double progress_event_s = 5.0;         ///< wall time between stored progress events [s]
  /// An infrastructure failure (I/O, disk full, permission in the job directory) suspends the
  /// job and queues it again after a backoff, at most this many times in a row; then it fails
  /// with cause "infrastructure" and can be resumed (POST /resume). Store failures (the event
  /// log cannot write) are retried without a bound: nothing can be recorded until it can.
  int infra_retries = 5;
  double retry_backoff_s = 1.0;          ///< the first backoff; it doubles at each retry [s]
  double retry_backoff_max_s = 15.0;     ///< the longest backoff [s]
  Limits limits;
  ExecutorOptions executor;              ///< where jobs run: local (the workers) or slurm
};

enum class ErrorKind { invalid, not_found, conflict, not_ready, unavailable };

/// A request the service refuses: kind (maps to the HTTP status), a stable code, the
/// field it concerns (empty when none) and a message for people.
class ServiceError : public std::runtime_error {
 public:
  ServiceError(ErrorKind kind, std::string code, const std::string& message, std::string field = {})
      : std::runtime_error(message), kind_(kind), code_(std::move(code)), field_(std::move(field)) {}
  ErrorKind kind() const { return kind_; }
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }

 private:
  ErrorKind kind_;
  std::string code_;
  std::string field_;
};

/// A job as the API shows it: the projection, overlaid with the live progress of a running worker.
struct JobSnapshot {
  Job job;
  bool live = false;               ///< progress comes from the worker, newer than the last event
  bool provisional_result = false; ///< provisional profiles are available
};

struct SubmitOutcome {
  JobSnapshot job;
  bool created = false;  ///< false: the same spec and seed was already submitted
};

struct JobPage {
  std::vector<JobSnapshot> jobs;  ///< newest first
  std::size_t total = 0;          ///< matching jobs over all pages
};

/// Whether the service can record what it does: degraded while the event store cannot write
/// or a job directory failed since the last successful write there, with the cause.
struct Health {
  bool degraded = false;
  std::string cause;  ///< empty when not degraded
};

struct ResultDocument {
  std::string json;
  bool provisional = false;
};

struct Metrics {
  std::map<std::string, std::size_t> jobs_by_status;
  double steps_per_s = 0;            ///< summed over running jobs
  std::uint64_t events_appended = 0; ///< by this process
  std::int64_t log_position = 0;
  std::size_t queued = 0;
  int workers = 0;
  int busy_workers = 0;
};

class JobService {
 public:
  JobService(EventStore& store, ServiceOptions options);
  ~JobService();
  JobService(const JobService&) = delete;
  JobService& operator=(const JobService&) = delete;

  /// Replays the log into the table, re-queues queued jobs, suspends and re-queues jobs
  /// that were running (the daemon died under them), then starts the workers.
  void start();
  /// Stops taking jobs; running jobs stop at their next step, checkpoint and are suspended,
  /// to be resumed at the next start. Returns when every worker has finished.
  void shutdown();

  /// The id a job of `spec` has: the first 16 hex digits of the SHA-256 of its canonical JSON.
  static std::string id_of(const Spec& spec);
  SubmitOutcome submit(const Spec& spec, int priority);
  /// Throws the ServiceError that submit would for a spec past the limits (campaigns check
  /// every member before creating any).
  void check_submittable(const Spec& spec) const { check_limits(spec); }
  std::optional<JobSnapshot> get(const std::string& id) const;
  JobPage list(std::optional<JobStatus> status, std::size_t offset, std::size_t limit) const;
  std::vector<Event> events(const std::string& id, std::int64_t after_version, std::size_t limit) const;
  /// Waits until the job's stream is past `after_version` (true), or `timeout` passes (false).
  bool wait_for_events(const std::string& id, std::int64_t after_version, std::chrono::milliseconds timeout) const;
  ResultDocument profiles(const std::string& id) const;
  /// The newest checkpoint file of the job that exists and verifies.
  std::filesystem::path checkpoint_file(const std::string& id) const;
  /// Queued: cancelled at once. Running: stops at its next step (status cancelling).
  JobSnapshot cancel(const std::string& id);
  /// Cancelled or failed: queued again, to continue from its newest checkpoint.
  JobSnapshot resume(const std::string& id);
  Metrics metrics() const;
  Health health() const;
  /// A copy of the job table (the projection only, no live progress).
  JobTable table() const;

  const ServiceOptions& options() const { return opt_; }

 private:
  struct Running;
  struct Live {
    ProgressState progress;
    std::string provisional;  // provisional result document, empty until the first snapshot
  };
  using QueueKey = std::tuple<int, std::int64_t, std::string>;  // (-priority, queue position, id)
  class Observer;
  friend class Observer;
  class Host;
  friend class Host;

  static QueueKey queue_key(const Job& j) { return {-j.priority, j.queue_position, j.id}; }
  // under mu_: append to the job's stream and fold the stored events into the table
  // StoreError: noted as the store's fault and logged with the job id, then rethrown
  const Job& append_locked(const std::string& id, const std::vector<NewEvent>& events);
  void append(const std::string& id, const std::vector<NewEvent>& events);
  // append_locked for a request: a store that cannot write answers `unavailable`
  const Job& request_append_locked(const std::string& id, const std::vector<NewEvent>& events);
  // append, retried with backoff while the store cannot write; false if the service stopped first
  bool append_retrying(const std::string& id, const std::vector<NewEvent>& events);
  // append from inside a run: a store failure stops the run (it is suspended once the store writes)
  void append_in_run(const std::string& id, const std::vector<NewEvent>& events, Running& running);
  // an infrastructure failure of a run: suspend and retry after a backoff, or fail when exhausted
  void infrastructure_failure(const Job& job, Running& running, const std::string& what, bool begun, ev::At at);
  // puts a queued job back in the queue after `delay_s`
  void hold_locked(const std::string& id, double delay_s);
  void release_held_locked();
  double backoff_s(int attempt) const;
  void note_fault(bool store, const std::string& id, const std::string& what);
  void clear_fault(bool store);
  bool cancel_asked(Running& running);
  void worker_main(int worker);
  void run_job(int worker, const Job& job, Running& running);
  // the job on executor_ (slurm), through a Host
  void run_on_executor(int worker, const Job& job, Running& running);
  void check_limits(const Spec& spec) const;
  std::filesystem::path job_dir(const std::string& id) const;
  JobSnapshot snapshot(const Job& job) const;
  void set_live(const std::string& id, const Progress& p, std::string provisional);

  EventStore& store_;
  ServiceOptions opt_;
  std::unique_ptr<Executor> executor_;  // null: local, run_job on the workers

  std::mutex mu_;  // writes: the store's appends, the queue, the running set
  std::condition_variable cv_;
  std::set<QueueKey> queue_;
  std::map<std::string, std::chrono::steady_clock::time_point> held_;  // queued jobs waiting out a backoff
  std::map<std::string, int> infra_failures_;  // consecutive infrastructure failures per job
  std::map<std::string, std::unique_ptr<Running>> running_;
  bool stopping_ = false;
  bool started_ = false;
  std::vector<std::thread> workers_;

  mutable std::shared_mutex table_mu_;  // the table: written under mu_ too, read under this alone
  JobTable table_;

  mutable std::mutex fault_mu_;
  std::string store_fault_;  // why the last append failed; empty once one succeeds
  std::string disk_fault_;   // why a job directory write failed; empty once one succeeds

  mutable std::mutex live_mu_;
  std::map<std::string, Live> live_;

  mutable std::mutex events_mu_;  // with events_cv_: wakes wait_for_events after each append
  mutable std::condition_variable events_cv_;

  std::atomic<std::uint64_t> events_appended_{0};
  std::atomic<int> busy_{0};  // workers holding a job
};

}  // namespace chute::server
