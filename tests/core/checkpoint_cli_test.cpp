// The client end to end: `chute run --checkpoint-dir` killed with SIGKILL at random moments
// and in the middle of checkpoint writes, then `chute resume`, gives the result file of the
// run that was never killed; `chute inspect` summarises a file or refuses it.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "checkpoint_support.hpp"
#include "chute/engine/rng.hpp"
#include "chute/scene/chute.hpp"
#include "core/scenes.hpp"

extern char** environ;

using namespace chute::testing;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// 200 grains on one thread, about 4700 steps; checkpoints every 0.5 time units and every
// 10 ms of wall time, so that a kill often lands in a write.
constexpr const char* kSpec = R"({"name": "ckpt_kill", "seed": 3,
  "geometry": {"W": 4, "Lx": 6, "N": 200}, "material": {"kn": 1e4},
  "protocol": {"t_start": 1, "t_transient_max": 3, "t_sample": 2, "steady_window": 0.5, "steady_tol": 0.9,
               "bed_z0_tol": 100, "bed_nu_tol": 0.99},
  "numerics": {"threads": 1}, "sampling": {"every": 10},
  "checkpoint": {"every_t": 0.5, "every_wall_s": 0.01, "keep": 3}})";

pid_t spawn_cli(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> all = {CHUTE_CLI};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, CHUTE_CLI, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  EXPECT_EQ(rc, 0) << "cannot start " << CHUTE_CLI;
  return pid;
}

// exit code, or minus the signal that ended the process
int wait_for(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
}

int run_cli(const std::vector<std::string>& args, const fs::path& log) { return wait_for(spawn_cli(args, log)); }

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

nlohmann::json result_without_timing(const fs::path& f) {
  nlohmann::json j = nlohmann::json::parse(slurp(f));
  j["performance"].erase("wall_s");
  j["performance"].erase("particle_steps_per_s");
  return j;
}

bool holds(const fs::path& dir, const std::string& suffix) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) return true;
  }
  return false;
}

// A scratch folder with kSpec as spec.json and the result of its uninterrupted run.
struct ReferenceRun {
  fs::path dir = scratch_dir();
  fs::path spec = dir / "spec.json";
  nlohmann::json result;
  ReferenceRun() {
    std::ofstream(spec) << kSpec;
    const fs::path out = dir / "ref.json";
    EXPECT_EQ(run_cli({"run", spec.string(), "-o", out.string(), "--quiet"}, dir / "ref.log"), 0) << slurp(dir / "ref.log");
    result = result_without_timing(out);
  }
};

// whether the process has ended; then `code` is its exit code, or minus its signal
bool exited(pid_t pid, int& code) {
  int st = 0;
  if (waitpid(pid, &st, WNOHANG) != pid) return false;
  code = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
  return true;
}

}  // namespace

TEST(CheckpointCli, KilledRunsResumeToTheUninterruptedResult) {
  const ReferenceRun ref;
  const fs::path& dir = ref.dir;
  const fs::path& spec = ref.spec;
  const nlohmann::json& expected = ref.result;
  ASSERT_EQ(expected["status"], "steady");
  const auto total_steps = expected["steps"].get<std::uint64_t>();
  ASSERT_GT(total_steps, 1000u);

  // Each kill lands on observed progress, not after a wall-clock delay (which on a loaded
  // machine can outlast the run): once a checkpoint at or past a random step of the first
  // 80% of the run is on disk, or, on odd rounds, at the next checkpoint write after it.
  // The run still has a fifth of its steps to go then; should it still end before the
  // signal (exit 0), its result must be the uninterrupted one, and it does not count as a kill.
  chute::Rng rng(20261214);
  int killed_running = 0, killed_in_write = 0;
  for (int k = 0; k < 6; ++k) {
    const fs::path ck = dir / ("ck" + std::to_string(k));
    const fs::path out = dir / ("out" + std::to_string(k) + ".json");
    const pid_t pid = spawn_cli({"run", spec.string(), "--checkpoint-dir", ck.string(), "-o", out.string(), "--quiet"},
                                dir / ("run" + std::to_string(k) + ".log"));
    ASSERT_GT(pid, 0);
    const auto target = static_cast<std::uint64_t>(rng.uniform(0.0, 0.8) * static_cast<double>(total_steps));
    int status = 0;  // the exit code when it ended by itself
    bool gone = false;
    const auto deadline = Clock::now() + std::chrono::seconds(300);
    while (newest_checkpoint_step(ck) < static_cast<std::int64_t>(target) && !(gone = exited(pid, status)) &&
           Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    ASSERT_FALSE(gone) << "the run ended before its checkpoint at step " << target;
    ASSERT_GE(newest_checkpoint_step(ck), static_cast<std::int64_t>(target)) << "no progress after 300 s";
    const bool in_write = k % 2 == 1;
    if (in_write) {
      while (!(gone = exited(pid, status)) && !holds(ck, ".h5.tmp")) {
      }
    }
    if (!gone) {
      kill(pid, SIGKILL);
      const int end = wait_for(pid);
      gone = end != -SIGKILL;
      if (!gone) {
        ++killed_running;
        killed_in_write += in_write;
      } else {
        status = end;
      }
    }
    if (gone) {  // the run ended by itself: whatever ended it, its result is the uninterrupted one
      ASSERT_EQ(status, 0) << "the run ended with " << status << " before the kill: " << slurp(dir / ("run" + std::to_string(k) + ".log"));
      EXPECT_EQ(result_without_timing(out), expected) << "run " << k << " that ended before its kill";
    }

    const fs::path res = dir / ("res" + std::to_string(k) + ".json");
    const fs::path log = dir / ("resume" + std::to_string(k) + ".log");
    ASSERT_EQ(run_cli({"resume", ck.string(), "-o", res.string(), "--quiet"}, log), 0) << slurp(log);
    EXPECT_EQ(result_without_timing(res), expected) << "kill " << k;
    EXPECT_FALSE(holds(ck, ".h5.tmp")) << "resume leaves no torn write behind";
  }
  std::printf("%d of 6 kills landed while the run went on, %d in a checkpoint write\n", killed_running, killed_in_write);
  EXPECT_GE(killed_running, 3) << "too few kills landed while the run was going";
  EXPECT_GE(killed_in_write, 1) << "no kill landed in a checkpoint write";
}

// SIGTERM: the run stops at a step boundary, checkpoints there, writes an interrupted
// result and exits 9 (stopped); resuming finishes it exactly.
TEST(CheckpointCli, SigtermCheckpointsAndResumeFinishesTheRun) {
  const ReferenceRun ref;
  const fs::path& dir = ref.dir;
  const fs::path& spec = ref.spec;
  const fs::path ck = dir / "ck";
  const fs::path out = dir / "out.json";
  const pid_t pid = spawn_cli({"run", spec.string(), "--checkpoint-dir", ck.string(), "-o", out.string(), "--quiet"},
                              dir / "run.log");
  const auto deadline = Clock::now() + std::chrono::seconds(120);
  while (!holds(ck, ".h5") && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::microseconds(200));
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  kill(pid, SIGTERM);
  const int code = wait_for(pid);
  const nlohmann::json stopped = nlohmann::json::parse(slurp(out));
  // a stopped run exits 9 (exit_codes.hpp), one that ended first 0
  EXPECT_EQ(code, stopped["status"] == "interrupted" ? 9 : 0) << slurp(dir / "run.log");
  if (stopped["status"] == "interrupted") {
    const auto steps = stopped["steps"].get<std::uint64_t>();
    EXPECT_TRUE(fs::exists(chute::checkpoint_path(ck, steps))) << "no checkpoint at the step where the run stopped";
  } else {
    EXPECT_EQ(stopped["status"], "steady") << "the run ended before the signal";
  }
  const fs::path res = dir / "res.json";
  ASSERT_EQ(run_cli({"resume", ck.string(), "-o", res.string(), "--quiet"}, dir / "resume.log"), 0)
      << slurp(dir / "resume.log");
  EXPECT_EQ(result_without_timing(res), ref.result);
}

TEST(CheckpointCli, InspectSummarisesAFileAndRefusesADamagedOne) {
  const fs::path dir = scratch_dir();
  const fs::path spec = dir / "spec.json";
  nlohmann::json j = nlohmann::json::parse(kSpec);
  j["numerics"]["max_steps"] = 300;
  std::ofstream(spec) << j.dump();
  const fs::path ck = dir / "ck";
  ASSERT_EQ(run_cli({"run", spec.string(), "--checkpoint-dir", ck.string(), "-o", (dir / "o.json").string(), "--quiet"},
                    dir / "run.log"),
            0)
      << slurp(dir / "run.log");
  const fs::path file = chute::checkpoint_path(ck, 300);
  ASSERT_TRUE(fs::exists(file));
  ASSERT_EQ(run_cli({"inspect", file.string()}, dir / "inspect.log"), 0);
  const std::string text = slurp(dir / "inspect.log");
  const chute::Spec parsed = chute::parse_spec(kSpec);
  const std::int64_t base = chute::base_grain_count(parsed);
  const std::string grains = "N = " + std::to_string(200 + base) + " (200 mobile + " + std::to_string(base) + " base)";
  for (const std::string part : {"valid checkpoint", "ckpt_kill", "step 300", "phase     spinup", grains.c_str(),
                                 "contacts"}) {
    EXPECT_NE(text.find(part), std::string::npos) << part << " in:\n" << text;
  }
  fs::resize_file(file, fs::file_size(file) / 2);
  EXPECT_EQ(run_cli({"inspect", file.string()}, dir / "bad.log"), 11);
  EXPECT_NE(slurp(dir / "bad.log").find("truncated"), std::string::npos) << slurp(dir / "bad.log");
}

TEST(CheckpointCli, ResumeOfADirectoryWithoutCheckpointsFails) {
  const fs::path dir = scratch_dir();
  EXPECT_EQ(run_cli({"resume", dir.string(), "--quiet"}, dir / "log"), 11);
  EXPECT_NE(slurp(dir / "log").find("no valid checkpoint"), std::string::npos) << slurp(dir / "log");
}

// `chute run` prints every warning of the result in its summary (here the drift of a flow
// declared steady by a loose test while it still slows down).
TEST(CheckpointCli, RunSummaryPrintsTheResultsWarnings) {
  const fs::path dir = scratch_dir();
  const fs::path spec = dir / "spec.json";
  std::ofstream(spec) << kDriftingSpec;
  ASSERT_EQ(run_cli({"run", spec.string(), "-o", (dir / "o.json").string(), "--quiet"}, dir / "run.log"), 0)
      << slurp(dir / "run.log");
  const nlohmann::json r = nlohmann::json::parse(slurp(dir / "o.json"));
  ASSERT_EQ(r.at("warnings").size(), 1u);
  const std::string text = slurp(dir / "run.log");
  EXPECT_NE(text.find("  warning: " + r.at("warnings")[0].get<std::string>()), std::string::npos) << text;
}

// Files of schema 1 (before the diagnostic series and the steady detector kept their state
// under /sampler) are read and continued: resumed by today's chute from a checkpoint of the
// transient and one of the sampling phase, written by chute at 8ac84c7, the run ends with the
// result that chute gave uninterrupted (its scalars; one added since, chi_Txx_gammadot, is
// left out of the comparison), and its new checkpoints are of today's schema.
TEST(CheckpointCli, ASchemaOneCheckpointResumesToTheResultOfItsUninterruptedRun) {
  const fs::path data = fs::path(CHUTE_SOURCE_DIR) / "tests/core/data/schema1";
  const nlohmann::json expected = result_without_timing(data / "uninterrupted.result.json");
  for (const char* file : {"ckpt-00000000000000002514.h5", "ckpt-00000000000000003773.h5"}) {
    const fs::path dir = scratch_dir(std::string("schema1-") + file);
    fs::copy_file(data / file, dir / file);
    fs::copy_file(data / "spec.json", dir / "spec.json");
    const chute::Checkpoint ck = chute::read_checkpoint(dir / file);
    ASSERT_EQ(ck.schema, 1) << file;
    const fs::path res = dir / "res.json";
    ASSERT_EQ(run_cli({"resume", dir.string(), "-o", res.string(), "--quiet"}, dir / "resume.log"), 0)
        << slurp(dir / "resume.log");
    // the same result, but for scalars added since (they are new, not different)
    nlohmann::json got = result_without_timing(res);
    std::vector<std::string> added;
    for (const auto& [name, v] : got["scalars"].items()) {
      if (!expected["scalars"].contains(name)) added.push_back(name);
    }
    for (const std::string& name : added) got["scalars"].erase(name);
    EXPECT_LE(added.size(), 1u) << "scalars new since the fixture: revisit the fixture";
    // the list is rebuilt less often since the shifted rebuild test (the trajectory is the
    // same, bit for bit): the counts may differ, but never upwards
    nlohmann::json want = expected;
    EXPECT_LE(got["performance"]["neighbour_builds"].get<long>(), want["performance"]["neighbour_builds"].get<long>());
    got["performance"].erase("neighbour_builds");
    want["performance"].erase("neighbour_builds");
    EXPECT_EQ(got, want) << file;
    const chute::FoundCheckpoint last = chute::find_latest_checkpoint(dir);
    EXPECT_NE(last.path.filename(), file);
    EXPECT_EQ(last.checkpoint.schema, chute::kCheckpointSchema) << file;
  }
}
