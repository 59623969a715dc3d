// chute: command-line client. `chute run SPEC.json` runs a job locally, without a daemon;
// the remote commands (submit, list, ...) ask a chuted daemon.
#include <cstdio>
#include <string>
#include <vector>

#include "campaign_cmds.hpp"
#include "checkpoint_cmds.hpp"
#include "exit_codes.hpp"
#include "remote_cmds.hpp"
#include "results_cmds.hpp"
#include "snapshot_cmds.hpp"

namespace {

const char* kLocalUsage =
    "usage: chute run SPEC.json [-o RESULT.json] [--quiet] [--checkpoint-dir DIR] [--progress-file FILE]\n"
    "                 [--provisional-file FILE]\n"
    "       chute resume DIR [-o RESULT.json] [--quiet] [--progress-file FILE] [--provisional-file FILE]\n"
    "       chute inspect FILE.h5\n"
    "       chute profiles RESULT.json [--csv DIR]\n"
    "       chute plot RESULT.json [-o DIR]\n"
    "       chute snapshot CKPT.h5|TRAJ.h5|DIR -o DIR\n"
    "  run      run a chute job locally and write its result JSON\n"
    "  resume   continue the job checkpointed in DIR from its newest valid checkpoint\n"
    "  inspect  verify one checkpoint file and print a summary\n"
    "  profiles print the scalars of a result file, or write its profiles as CSV\n"
    "  plot     draw the profiles of a result file as SVG\n"
    "  snapshot write XDMF sidecars so that ParaView opens checkpoints and trajectories\n"
    "  -o RESULT.json        (run, resume) the result file; default NAME.result.json in the\n"
    "                        current directory, NAME the spec's name made safe as a file name\n"
    "  --quiet               (run, resume) no progress bar and no resume line\n"
    "  --checkpoint-dir DIR  (run) checkpoint into DIR on the spec's schedule, at each phase\n"
    "                        end and on SIGINT/SIGTERM; `chute resume DIR` continues from there\n"
    "  --progress-file FILE  (run, resume) keep FILE holding the latest progress as JSON,\n"
    "                        replaced atomically at each phase and at most once a second\n"
    "  --provisional-file FILE  (run, resume; with --progress-file) keep FILE holding the\n"
    "                        provisional result while the run goes on, at most every 5 s\n"
    "  --csv DIR             (profiles) write profiles.csv, transverse.csv, scalars.csv into DIR\n"
    "  -o DIR                (plot) write profiles.svg and transverse.svg into DIR (default .)\n"
    "  -o DIR                (snapshot) write the .xmf sidecars into DIR\n"
    "  -h, --help            this text\n";

void print_help() {
  std::printf("%s\n%s\nexit codes (every command):\n", kLocalUsage, chute::cli::remote_usage());
  for (const chute::cli::ExitCode& e : chute::cli::kExitCodes) std::printf("  %2d  %s\n", e.code, e.meaning);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace chute::cli;
  if (argc < 2) {
    std::fprintf(stderr, "%s", kLocalUsage);
    return kUsage;
  }
  const std::string cmd = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  if (cmd == "run") return cmd_run(args);
  if (cmd == "campaign") return chute::cli::cmd_campaign(args);
  // `chute profiles ID` and `chute resume ID` ask the daemon; with a file or directory they are local
  if (is_remote_command(cmd, args)) return cmd_remote(cmd, args);
  if (cmd == "profiles") return cmd_profiles(args);
  if (cmd == "plot") return cmd_plot(args);
  if (cmd == "resume") return cmd_resume(args);
  if (cmd == "inspect") return cmd_inspect(args);
  if (cmd == "snapshot") return chute::cli::cmd_snapshot(args);
  if (cmd == "-h" || cmd == "--help" || cmd == "help") {
    print_help();
    return kOk;
  }
  std::fprintf(stderr, "chute: unknown command '%s'\n%s", cmd.c_str(), kLocalUsage);
  return kUsage;
}
