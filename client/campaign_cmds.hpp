#pragma once
// chute campaign submit|status|table|fits|report: campaigns on a chuted daemon
// (docs/campaigns.md). Exit codes are those of the remote commands (remote_cmds.hpp).
#include <string>
#include <vector>

namespace chute::cli {

/// Runs `chute campaign ARGS...`; returns the exit code.
int cmd_campaign(const std::vector<std::string>& args);

}  // namespace chute::cli
