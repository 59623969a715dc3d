#pragma once
// The client's local runs and checkpoint commands:
//   chute run SPEC.json [-o RESULT.json] [--quiet] [--checkpoint-dir DIR]   run a job here
//   chute resume DIR [-o RESULT.json] [--quiet]   continue the job checkpointed in DIR
//   chute inspect FILE.h5                         verify one checkpoint and summarise it
// Exit codes: exit_codes.hpp.
#include <atomic>
#include <string>
#include <vector>

#include "chute/io/checkpoint.hpp"
#include "chute/run/run.hpp"

namespace chute::cli {

int cmd_run(const std::vector<std::string>& args);
int cmd_resume(const std::vector<std::string>& args);
int cmd_inspect(const std::vector<std::string>& args);

/// Executes `run` like Run::execute(stop), checkpointing into `dir` on the schedule of the
/// run's spec (`checkpoint` field), at each phase end, at the end and when *stop is set.
/// Failed writes are reported on stderr and the run goes on. Throws std::runtime_error when
/// `dir` holds another spec's checkpoints or a later checkpoint of this one.
Status execute_with_checkpoints(Run& run, const std::string& dir, const std::atomic<bool>* stop);

}  // namespace chute::cli
