// chute: command-line client. `chute run SPEC.json` runs a job locally, without a daemon.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "chute/run.hpp"
#include "chute/spec.hpp"
#include "checkpoint_cmds.hpp"
#include "progress_bar.hpp"
#include "remote_cmds.hpp"
#include "results_cmds.hpp"
#include "run_output.hpp"
#include "snapshot_cmds.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

constexpr int kExitOk = 0;
constexpr int kExitUsage = 2;
constexpr int kExitBadSpec = 3;
constexpr int kExitIo = 4;

const char* kUsage =
    "usage: chute run SPEC.json [-o RESULT.json] [--quiet] [--checkpoint-dir DIR]\n"
    "       chute resume DIR [-o RESULT.json] [--quiet]\n"
    "       chute inspect FILE.h5\n"
    "       chute profiles RESULT.json --csv DIR\n"
    "       chute plot RESULT.json -o DIR\n"
    "       chute snapshot CKPT.h5|TRAJ.h5|DIR -o DIR\n"
    "  run      run a chute job locally and write its result JSON (checkpointing into DIR)\n"
    "  resume   continue the job checkpointed in DIR from its newest valid checkpoint\n"
    "  inspect  verify one checkpoint file and print a summary\n"
    "  profiles write the profiles of a result file as CSV\n"
    "  plot     draw the profiles of a result file as SVG\n"
    "  snapshot write XDMF sidecars so that ParaView opens checkpoints and trajectories\n";


int cmd_run(const std::vector<std::string>& args) {
  std::string spec_path, out_path, checkpoint_dir;
  bool quiet = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "-o" && i + 1 < args.size()) out_path = args[++i];
    else if (args[i] == "--quiet") quiet = true;
    else if (args[i] == "--checkpoint-dir" && i + 1 < args.size()) checkpoint_dir = args[++i];
    else if (spec_path.empty() && args[i][0] != '-') spec_path = args[i];
    else { std::fprintf(stderr, "chute run: unexpected argument '%s'\n%s", args[i].c_str(), kUsage); return kExitUsage; }
  }
  if (spec_path.empty()) { std::fprintf(stderr, "%s", kUsage); return kExitUsage; }
  std::string text;
  if (!chute::cli::read_text_file(spec_path, text)) {
    std::fprintf(stderr, "chute run: cannot read %s: %s\n", spec_path.c_str(), std::strerror(errno));
    return kExitIo;
  }
  chute::Spec spec;
  try {
    spec = chute::parse_spec(text);
  } catch (const chute::SpecError& e) {
    std::fprintf(stderr, "chute run: invalid spec: %s\n", e.what());
    return kExitBadSpec;
  }
  if (out_path.empty()) out_path = spec.name + ".result.json";

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  chute::Run run(spec);
  chute::cli::ProgressBar bar(!quiet && isatty(STDERR_FILENO));
  run.add_observer(&bar);
  chute::Status status;
  std::unique_ptr<chute::TrajectoryWriter> trajectory;  // with a checkpoint dir, it goes there
  try {
    if (checkpoint_dir.empty()) trajectory = chute::cli::attach_trajectory(run, chute::cli::trajectory_path_for_result(out_path));
    status = checkpoint_dir.empty() ? run.execute(&g_stop)
                                    : chute::cli::execute_with_checkpoints(run, checkpoint_dir, &g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chute run: %s\n", e.what());
    return kExitIo;
  }
  bar.finish();

  return chute::cli::write_result("chute run", run, status, out_path);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) { std::fprintf(stderr, "%s", kUsage); return kExitUsage; }
  const std::string cmd = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  if (cmd == "run") return cmd_run(args);
  // `chute profiles ID` and `chute resume ID` ask the daemon; with a file or directory they are local
  if (chute::cli::is_remote_command(cmd, args)) return chute::cli::cmd_remote(cmd, args);
  if (cmd == "profiles") return chute::cli::cmd_profiles(args);
  if (cmd == "plot") return chute::cli::cmd_plot(args);
  if (cmd == "resume") return chute::cli::cmd_resume(args);
  if (cmd == "inspect") return chute::cli::cmd_inspect(args);
  if (cmd == "snapshot") return chute::cli::cmd_snapshot(args);
  if (cmd == "-h" || cmd == "--help" || cmd == "help") { std::printf("%s", kUsage); return kExitOk; }
  std::fprintf(stderr, "chute: unknown command '%s'\n%s", cmd.c_str(), kUsage);
  return kExitUsage;
}
