#include "results_cmds.hpp"

#include "run_output.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "chute/measure/results.hpp"
#include "exit_codes.hpp"

namespace chute::cli {

namespace {

const char* kProfilesUsage = "usage: chute profiles RESULT.json [--csv DIR]\n";
const char* kPlotUsage = "usage: chute plot RESULT.json [-o DIR]\n";


// RESULT.json plus one optional flag with a value; false on a usage error
bool parse_args(const std::vector<std::string>& args, const std::string& flag, std::string& input,
                std::string& value, bool& has_value) {
  has_value = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == flag) {
      if (i + 1 >= args.size()) return false;
      value = args[++i];
      has_value = true;
    } else if (input.empty() && !args[i].empty() && args[i][0] != '-') {
      input = args[i];
    } else {
      return false;
    }
  }
  return !input.empty();
}

// false when the document is not JSON or has no scalars
bool print_scalars(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("scalars") || !j["scalars"].is_object()) return false;
  if (j.value("provisional", false)) std::printf("(provisional: the sampling period did not finish)\n");
  std::printf("%-24s %14s %12s  %-10s %s\n", "scalar", "value", "+-", "unit", "note");
  for (const auto& [name, s] : j["scalars"].items()) {
    const nlohmann::json v = s.value("value", nlohmann::json());
    std::string value = v.is_number() ? std::to_string(v.get<double>()) : (v.is_string() ? v.get<std::string>() : "null");
    const nlohmann::json u = s.value("uncertainty", nlohmann::json());
    const std::string unc = u.is_number() ? std::to_string(u.get<double>()) : "-";
    const std::string note = s.value("reason", s.value("uncertainty_reason", std::string()));
    std::printf("%-24s %14s %12s  %-10s %s\n", name.c_str(), value.c_str(), unc.c_str(),
                s.value("unit", std::string()).c_str(), note.c_str());
  }
  return true;
}

// `chute NAME RESULT.json [FLAG DIR]`: the arguments and the result's text
struct ResultArgs {
  std::string input, dir, text;
  bool has_dir = false;
};

// kOk, or the exit code to return (the reason said on stderr)
int read_result_args(const char* name, const char* usage, const std::string& flag,
                     const std::vector<std::string>& args, ResultArgs& a) {
  if (!parse_args(args, flag, a.input, a.dir, a.has_dir)) {
    std::fprintf(stderr, "%s", usage);
    return kUsage;
  }
  if (!read_text_file(a.input, a.text)) {
    std::fprintf(stderr, "chute %s: cannot read %s: %s\n", name, a.input.c_str(), std::strerror(errno));
    return kIo;
  }
  return kOk;
}

// the files `write(text, dir)` writes, each said on stdout
template <class Write>
int write_files(const char* name, const ResultArgs& a, Write write) {
  try {
    for (const auto& path : write(a.text, a.dir)) std::printf("wrote %s\n", path.c_str());
  } catch (const chute::measure::ResultsError& e) {
    std::fprintf(stderr, "chute %s: %s: %s\n", name, a.input.c_str(), e.what());
    return e.kind() == chute::measure::ResultsError::Kind::io ? kIo : kNoProfiles;
  }
  return kOk;
}

}  // namespace

int cmd_profiles(const std::vector<std::string>& args) {
  ResultArgs a;
  if (const int rc = read_result_args("profiles", kProfilesUsage, "--csv", args, a); rc != kOk) return rc;
  if (!a.has_dir) {
    if (print_scalars(a.text)) return kOk;
    std::fprintf(stderr, "chute profiles: %s is not a chute result with scalars\n", a.input.c_str());
    return kNoProfiles;
  }
  return write_files("profiles", a, chute::measure::write_profiles_csv);
}

int cmd_plot(const std::vector<std::string>& args) {
  ResultArgs a;
  a.dir = ".";
  if (const int rc = read_result_args("plot", kPlotUsage, "-o", args, a); rc != kOk) return rc;
  return write_files("plot", a, chute::measure::write_profile_plots);
}

}  // namespace chute::cli
