#pragma once
// chute's remote commands: submit, list, status, watch, profiles, cancel, resume, all
// against a chuted daemon (--server URL, default $CHUTE_SERVER or http://127.0.0.1:8080).
// Exit codes: exit_codes.hpp (the one table of the whole client).
#include <string>
#include <vector>

namespace chute::cli {

/// Whether `cmd args...` is a remote command. `resume` and `profiles` also name local
/// commands (a checkpoint directory, a result file): they are remote when --server is
/// given, or when their argument is a job id (16 hex digits) that names no local file.
bool is_remote_command(const std::string& cmd, const std::vector<std::string>& args);

/// The usage lines of the remote commands (part of `chute --help`).
const char* remote_usage();

/// Runs a remote command with the arguments after its name; returns the exit code.
int cmd_remote(const std::string& cmd, const std::vector<std::string>& args);

}  // namespace chute::cli
