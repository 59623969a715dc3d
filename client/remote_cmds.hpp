#pragma once
// chute's remote commands: submit, list, status, watch, profiles, cancel, resume, all
// against a chuted daemon (--server URL, default $CHUTE_SERVER or http://127.0.0.1:8080).
//
// Exit codes (stable, for scripts):
//   0 success (for watch and submit --wait: the job ended with a result)
//   1 the server answered something unexpected (5xx, not JSON)
//   2 usage error
//   3 the server refused the spec (400)
//   4 a local file could not be read or written
//   5 the server could not be reached
//   6 no such job (404)
//   7 the job is not in a state that allows this (409), e.g. cancel a finished job
//   8 the job failed (watch, submit --wait)
//   9 the job was cancelled (watch, submit --wait)
//  10 the server wants a token, or another one (401)
#include <string>
#include <vector>

namespace chute::cli {

/// Whether `cmd args...` is a remote command. `resume` and `profiles` also name local
/// commands (a checkpoint directory, a result file): they are remote when --server is
/// given, or when their argument is a job id (16 hex digits) that names no local file.
bool is_remote_command(const std::string& cmd, const std::vector<std::string>& args);

/// Runs a remote command with the arguments after its name; returns the exit code.
int cmd_remote(const std::string& cmd, const std::vector<std::string>& args);

}  // namespace chute::cli
