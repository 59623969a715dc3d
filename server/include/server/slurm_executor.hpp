#pragma once
// The slurm executor: each job is one Slurm batch job running `chute run` (or `chute resume`)
// in the job's directory, which must be on a filesystem the compute nodes share. The batch
// job writes, each atomically (write, then rename): progress.json (the run's progress),
// ckpt-*.h5 (checkpoints), run-result.json (the run's result document) and run.exit
// ("SLURM_JOB_ID RESTART_COUNT EXIT_CODE" once chute exits). The daemon reads those files
// and `scontrol show job` every poll_s seconds and turns them into the job's events.
// No accounting database is needed: a job's state, reason and exit code come from
// slurmctld while it remembers the job (MinJobAge), and from run.exit after that.
#include <optional>
#include <string>

#include "server/executor.hpp"

namespace chute::server {

/// A batch job as slurmctld reports it (`scontrol show job -o ID`).
struct SlurmJobState {
  std::string state;   ///< JobState: PENDING, RUNNING, COMPLETED, FAILED, TIMEOUT, ...
  std::string reason;  ///< Reason: None, BeginTime, NonZeroExitCode, ...
  std::string exit_code;  ///< ExitCode: "EXIT:SIGNAL"
  int restarts = 0;    ///< Restarts: times the job was requeued
};

/// The fields of one line of `scontrol show job -o`; empty when it has no JobState.
std::optional<SlurmJobState> parse_scontrol_job(const std::string& line);

/// Whether Slurm is done with a job in `state` (it will not run again on its own).
bool slurm_state_final(const std::string& state);

/// The batch script for a job in `dir`, run with `chute`.
std::string slurm_batch_script(const std::filesystem::path& dir, const std::filesystem::path& chute,
                               const std::string& job_id);

}  // namespace chute::server
