#pragma once
// `chute profiles` and `chute plot`: exports of a result document written by `chute run`
// (or fetched from the daemon). Exit codes: exit_codes.hpp (kNoProfiles: the result has
// no profiles or is not a chute result).
#include <string>
#include <vector>

namespace chute::cli {

/// chute profiles RESULT.json [--csv DIR]: writes profiles.csv, transverse.csv and
/// scalars.csv into DIR; without --csv prints the scalars as a table.
int cmd_profiles(const std::vector<std::string>& args);

/// chute plot RESULT.json [-o DIR]: writes profiles.svg and transverse.svg into DIR
/// (default: the current directory).
int cmd_plot(const std::vector<std::string>& args);

}  // namespace chute::cli
