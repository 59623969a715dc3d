// The local client with awkward input: an output path that cannot be written, a spec name
// that is no file name, a directory given as the spec; and the one table of exit codes
// that the code, `chute --help` and docs/api.md share.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "checkpoint_support.hpp"
#include "exit_codes.hpp"

extern char** environ;

using namespace chute::testing;
namespace fs = std::filesystem;

namespace {

struct Outcome {
  int code = -1;       ///< exit code; -1 when it was still running at the deadline (then killed)
  double seconds = 0;  ///< until it ended or was killed
  std::string output;  ///< stdout and stderr
};

// Runs the client in `cwd` with the arguments; kills it after `limit_s`.
Outcome run_client(const std::vector<std::string>& args, const fs::path& cwd, double limit_s = 60) {
  std::vector<std::string> all = {CHUTE_CLI};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const fs::path log = cwd / "client.log";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, cwd.c_str());
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(posix_spawn(&pid, CHUTE_CLI, &fa, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  Outcome out;
  int st = 0;
  for (;;) {
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (waitpid(pid, &st, WNOHANG) == pid) {
      out.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      break;
    }
    if (out.seconds > limit_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::ifstream in(log);
  std::ostringstream ss;
  ss << in.rdbuf();
  out.output = ss.str();
  return out;
}

// 200 grains, 50 steps: done in well under a second
constexpr const char* kQuickSpec = R"({"name": "quick", "seed": 3,
  "geometry": {"W": 4, "Lx": 6, "N": 200}, "material": {"kn": 1e4},
  "protocol": {"t_start": 1, "t_transient_max": 3, "t_sample": 2, "steady_window": 0.5},
  "numerics": {"threads": 1, "max_steps": 50}})";

}  // namespace

TEST(CliInput, RunRefusesAnUnwritableOutputPathBeforeRunning) {
  const fs::path dir = scratch_dir();
  // the paper's spec: hours of work that a late failure to write would lose
  std::ofstream(dir / "paper.json") << "{}";
  const Outcome o = run_client({"run", "paper.json", "-o", "/nonexistent/x.json", "--quiet"}, dir, 60);
  EXPECT_EQ(o.code, chute::cli::kIo) << o.output;
  EXPECT_LT(o.seconds, 30) << "it ran the job first";
  EXPECT_NE(o.output.find("cannot write the result to /nonexistent/x.json"), std::string::npos) << o.output;
  // a directory as the output
  const Outcome d = run_client({"run", "paper.json", "-o", dir.string(), "--quiet"}, dir, 60);
  EXPECT_EQ(d.code, chute::cli::kIo) << d.output;
  EXPECT_NE(d.output.find("is a directory"), std::string::npos) << d.output;
}

TEST(CliInput, SpecNameIsMadeSafeAsAFileName) {
  const fs::path dir = scratch_dir();
  const fs::path work = dir / "work";
  fs::create_directories(work);
  nlohmann::json spec = nlohmann::json::parse(kQuickSpec);
  spec["name"] = "../escaped";
  std::ofstream(work / "spec.json") << spec.dump();
  const Outcome o = run_client({"run", "spec.json", "--quiet"}, work);
  ASSERT_EQ(o.code, chute::cli::kOk) << o.output;
  EXPECT_FALSE(fs::exists(dir / "escaped.result.json")) << "written outside the current directory";
  EXPECT_TRUE(fs::exists(work / "_._escaped.result.json")) << o.output;
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(work / "_._escaped.result.json"))["spec"]["name"], "../escaped");
}

TEST(CliInput, RunOfADirectorySaysItCannotReadIt) {
  const fs::path dir = scratch_dir();
  fs::create_directories(dir / "specs");
  const Outcome o = run_client({"run", "specs"}, dir);
  EXPECT_EQ(o.code, chute::cli::kIo) << o.output;
  EXPECT_NE(o.output.find("cannot read specs: Is a directory"), std::string::npos) << o.output;
  EXPECT_EQ(o.output.find("malformed"), std::string::npos) << o.output;
}

TEST(CliInput, ExitCodesAreOneTableInTheCodeTheHelpAndTheDocs) {
  std::set<int> codes;
  for (const auto& e : chute::cli::kExitCodes) {
    EXPECT_TRUE(codes.insert(e.code).second) << "exit code " << e.code << " means two things";
  }
  // docs/api.md: the rows of its exit-code table are the same codes and meanings
  std::ifstream docs(std::string(CHUTE_SOURCE_DIR) + "/docs/api.md");
  ASSERT_TRUE(docs) << "docs/api.md";
  std::map<int, std::string> documented;
  const std::regex row(R"(^\| (\d+) \| (.*) \|$)");
  bool in_table = false;
  for (std::string line; std::getline(docs, line);) {
    if (line == "| exit | meaning |") in_table = true;
    else if (in_table && line.rfind("|", 0) != 0) in_table = false;
    std::smatch m;
    if (in_table && std::regex_match(line, m, row)) documented[std::stoi(m[1])] = m[2];
  }
  ASSERT_EQ(documented.size(), std::size(chute::cli::kExitCodes)) << "one table in docs/api.md, every code";
  for (const auto& e : chute::cli::kExitCodes) EXPECT_EQ(documented[e.code], e.meaning) << "exit code " << e.code;
  // chute --help prints the table, and what every option does
  const fs::path dir = scratch_dir();
  const Outcome help = run_client({"--help"}, dir);
  EXPECT_EQ(help.code, 0);
  for (const auto& e : chute::cli::kExitCodes) EXPECT_NE(help.output.find(e.meaning), std::string::npos) << e.code;
  for (const char* option : {"-o RESULT.json ", "--quiet ", "--checkpoint-dir DIR ", "--csv DIR ", "-o DIR "}) {
    EXPECT_NE(help.output.find(std::string("  ") + option), std::string::npos) << option << " not described";
  }
  // the local codes no longer share numbers with the remote ones
  const Outcome none = run_client({"resume", dir.string(), "--quiet"}, dir);
  EXPECT_EQ(none.code, chute::cli::kNoCheckpoint) << none.output;
  EXPECT_NE(none.code, chute::cli::kUnreachable);
}
