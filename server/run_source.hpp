#pragma once
// Where a worker gets a job's Run and what it leaves behind: a fresh Run from the spec,
// or one restored from the newest valid checkpoint in the job's directory; periodic
// checkpoints while it runs and a final one when it is stopped. The checkpoint format
// itself belongs to the core (chute/io/checkpoint.hpp); this is the daemon's only seam to it.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "chute/run.hpp"
#include "server/jobs.hpp"

namespace chute::server {

struct OpenedRun {
  std::unique_ptr<Run> run;
  std::optional<CheckpointRef> restored_from;                   ///< empty: from scratch
  std::vector<std::pair<std::string, std::string>> rejected;    ///< (file, why) skipped on the way
};

/// The run of `spec`, continued from the newest valid checkpoint in `job_dir` if there is one.
OpenedRun open_run(const Spec& spec, const std::filesystem::path& job_dir);

using CheckpointCallback = std::function<void(const CheckpointRef&)>;

/// An observer that writes checkpoints into `job_dir` at the spec's cadence and reports each
/// one; null when this build has no checkpointing.
std::unique_ptr<RunObserver> make_checkpointer(Run& run, const std::filesystem::path& job_dir,
                                               CheckpointCallback on_written);

/// Writes a checkpoint of a stopped run; empty when this build has no checkpointing.
std::optional<CheckpointRef> write_final_checkpoint(Run& run, const std::filesystem::path& job_dir);

/// Whether the checkpoint seam is wired to the core's checkpoint library.
bool checkpointing_available();

}  // namespace chute::server
