#pragma once
// Where a worker gets a job's Run and how it runs it: a fresh Run from the spec, or one
// restored from the newest valid checkpoint in the job's directory; checkpoints on the
// spec's schedule while it runs and a final one when it is stopped. The checkpoint format
// and the directory's layout belong to the core (chute/io/checkpoint.hpp); this is the
// daemon's only seam to them.
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "chute/run/run.hpp"
#include "server/jobs.hpp"

namespace chute::server {

struct OpenedRun {
  std::unique_ptr<Run> run;
  std::optional<CheckpointRef> restored_from;                 ///< empty: from scratch
  std::vector<std::pair<std::string, std::string>> rejected;  ///< (file, why), set aside as *.rejected
};

/// The run of `spec`, continued from the newest checkpoint in `job_dir` that passes
/// verification and belongs to `spec`; newer files that fail are set aside. From scratch
/// when there is none.
OpenedRun open_run(const Spec& spec, const std::filesystem::path& job_dir);

/// What the checkpointer did: wrote a file, pruned an old one, or failed to write.
struct CheckpointNote {
  enum class Kind { written, removed, failed };
  Kind kind;
  CheckpointRef ref;   ///< file (and for `written`: step, time, digest)
  std::string detail;  ///< why a write failed
};

/// Runs `run` like Run::execute(stop), checkpointing into `job_dir` on the schedule of its
/// spec, at each phase end, at the end, and when *stop becomes true (so a stopped run can
/// continue). Reports each checkpoint through `on_note`, on the calling thread.
Status execute_checkpointed(Run& run, const std::filesystem::path& job_dir, const std::atomic<bool>* stop,
                            const std::function<void(const CheckpointNote&)>& on_note);

/// Why the checkpoint file at `path` fails verification; empty when it is valid.
std::optional<std::string> checkpoint_problem(const std::filesystem::path& path);

/// The checkpoint files in `job_dir` (names, newest first).
std::vector<std::string> checkpoint_files(const std::filesystem::path& job_dir);
/// The step, time and digest of the checkpoint at `path`; empty when it fails verification.
std::optional<CheckpointRef> checkpoint_ref(const std::filesystem::path& path);

/// Whether this build checkpoints (GET /v1/health reports it).
bool checkpointing_available();

}  // namespace chute::server
