#pragma once
// Where a job runs. Two executors, one job model: `local` runs the core Run on the daemon's
// own worker threads (JobService::run_job, today's worker pool); `slurm` submits each job as
// a batch job of a Slurm cluster and follows it (slurm_executor.hpp). Both turn what happens
// into the same events of the job's stream; the API and campaigns do not know which ran it.
//
// An executor other than local implements Executor: the service's worker thread that took
// the job calls run() with a JobHost, its only way to the job's stream and its stop flags.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "chute/run/run_events.hpp"
#include "server/event_store.hpp"
#include "server/jobs.hpp"

namespace chute::server {

/// chuted --executor slurm --slurm-* (docs/slurm.md).
struct SlurmOptions {
  std::string partition;                ///< sbatch --partition (required)
  std::string account;                  ///< sbatch --account; empty: the user's default
  std::string time_limit;               ///< sbatch --time in Slurm's forms (MM, HH:MM:SS, D-HH:MM); empty: the partition's
  double poll_s = 5;                    ///< wall seconds between looks at the scheduler and the job's files (0.1..3600)
  int signal_s = 120;                   ///< --signal=B:TERM@signal_s: seconds before the time limit the run checkpoints
  int cpus = 1;                         ///< --cpus-per-task of a spec with numerics.threads = 0
  double cancel_grace_s = 60;           ///< a cancel signals the run, then scancels it after this many seconds
  std::filesystem::path chute;          ///< the chute program the batch job runs (on the shared filesystem)
  std::vector<std::string> sbatch_args; ///< further sbatch arguments (--slurm-arg, repeatable)
};

struct ExecutorOptions {
  enum class Kind { local, slurm };
  Kind kind = Kind::local;
  SlurmOptions slurm;
};

/// What an executor may do to the job it runs; the job service implements it.
class JobHost {
 public:
  virtual ~JobHost() = default;
  /// The job as the worker took it.
  virtual const Job& job() const = 0;
  /// The job's table entry now.
  virtual Job current() const = 0;
  /// DATA/jobs/<id>: the job's files.
  virtual std::filesystem::path dir() const = 0;
  /// Appends to the job's stream; throws StoreError when the store cannot write.
  virtual void append(const std::vector<NewEvent>& events) = 0;
  /// Appends, retried while the store cannot write; false if the service stopped first.
  virtual bool append_retrying(const std::vector<NewEvent>& events) = 0;
  /// The service stops (shutdown) or the job is cancelled.
  virtual bool stop_asked() const = 0;
  virtual bool cancel_asked() const = 0;
  /// Live progress for GET /v1/jobs/{id}, between stored progress events.
  virtual void set_live(const Progress& p, std::string provisional = {}) = 0;
  /// Sleeps `seconds`, or less when a stop is asked.
  virtual void wait(double seconds) = 0;
  /// Seconds between stored progress events (--progress-every).
  virtual double progress_event_s() const = 0;
};

class Executor {
 public:
  virtual ~Executor() = default;
  virtual const char* name() const = 0;
  /// Runs the job (newly queued, or found queued or running at start) until it ends, is
  /// cancelled, or the service stops. A stop without a cancel leaves the job where it runs:
  /// no event, the next start() hands it back to run() to follow it again.
  virtual void run(int worker, JobHost& host) = 0;
};

/// The executor of `options`; nullptr for local (the service's own workers).
std::unique_ptr<Executor> make_executor(const ExecutorOptions& options);

}  // namespace chute::server
