#include "checkpoint_cmds.hpp"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>

#include "chute/io/atomic_file.hpp"
#include "chute/spec/spec.hpp"
#include "exit_codes.hpp"
#include "progress_bar.hpp"
#include "run_output.hpp"
#include "snapshot_cmds.hpp"

namespace chute::cli {

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

const char* kRunUsage =
    "usage: chute run SPEC.json [-o RESULT.json] [--quiet] [--checkpoint-dir DIR] [--progress-file FILE]\n"
    "                 [--provisional-file FILE]\n";
const char* kResumeUsage =
    "usage: chute resume DIR [-o RESULT.json] [--quiet] [--progress-file FILE] [--provisional-file FILE]\n";
const char* kInspectUsage = "usage: chute inspect FILE.h5\n";

void report_failed_writes(Checkpointer& ck) {
  ck.set_event_handler([](const CheckpointEvent& e) {
    if (e.kind == CheckpointEvent::Kind::failed) std::fprintf(stderr, "\nchute: checkpoint not written: %s\n", e.detail.c_str());
  });
}

// Keeps FILE holding the run's latest progress as one JSON object, replaced atomically at
// each phase start and at most once a second (a batch job's progress, read by chuted):
//   phase, step, t, t_target, fraction, steps_per_s, eta_s, ke_per_grain, q_star (as in the
//   daemon's progress events) and phases: [{phase, step, t}] for each phase begun by this
//   process, in order
class ProgressFile : public RunObserver {
 public:
  /// With `provisional`, also keeps that file holding the run's provisional result
  /// document, rewritten at most every kProvisionalEvery seconds while it runs.
  ProgressFile(std::string path, const Run& run, std::string provisional)
      : path_(std::move(path)), run_(run), provisional_(std::move(provisional)) {}

  void on_phase(Phase p, const Simulation& sim) override {
    last_.phase = p;
    last_.step = sim.step_count();
    last_.t = sim.time();
    phases_.push_back({{"phase", to_string(p)}, {"step", last_.step}, {"t", last_.t}});
    write();
  }
  /// Where the run stopped, once it returns.
  void finish(const Run& run) {
    last_.step = run.simulation().step_count();
    last_.t = run.simulation().time();
    last_.steps_per_s = 0;
    if (!run.series().empty()) last_.ke_per_grain = run.series().back().ke_per_grain;
    write();
  }
  void on_progress(const Progress& p) override {
    last_ = p;
    const auto now = std::chrono::steady_clock::now();
    // the result first, so that a progress file never announces more than it holds
    if (!provisional_.empty() && now - result_written_ >= kProvisionalEvery) write_provisional(now);
    if (now - written_ >= std::chrono::seconds(1)) write();
  }

 private:
  static constexpr std::chrono::seconds kProvisionalEvery{5};

  void write_provisional(std::chrono::steady_clock::time_point now) {
    result_written_ = now;
    try {
      nlohmann::json doc = run_.result();
      doc["provisional"] = true;  // the run is still going
      write_file_atomically(provisional_, doc.dump(1));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "\nchute: provisional result not written: %s\n", e.what());
    }
  }

  void write() {
    written_ = std::chrono::steady_clock::now();
    const nlohmann::json j = {{"phase", to_string(last_.phase)}, {"step", last_.step},
                              {"t", last_.t},                    {"t_target", last_.t_target},
                              {"fraction", last_.fraction},      {"steps_per_s", last_.steps_per_s},
                              {"eta_s", last_.eta_s},            {"ke_per_grain", last_.ke_per_grain},
                              {"q_star", last_.q_star},          {"phases", phases_}};
    try {
      write_file_atomically(path_, j.dump() + "\n");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "\nchute: progress file not written: %s\n", e.what());
    }
  }

  std::string path_;
  const Run& run_;
  std::string provisional_;
  Progress last_{Phase::spinup, 0, 0, 0, 0, 0, -1, 0, 0};
  std::chrono::steady_clock::time_point written_{}, result_written_{};
  nlohmann::json phases_ = nlohmann::json::array();  // the phases begun in this process
};

// The arguments of run and resume: INPUT [-o RESULT.json] [--quiet] [--progress-file FILE]
// [--provisional-file FILE] (and, for run, [--checkpoint-dir DIR]); false after saying what
// is wrong and the usage.
struct RunArgs {
  std::string input, out_path, checkpoint_dir, progress_file, provisional_file;
  bool quiet = false;
};
bool parse_run_args(const char* command, const char* usage, const std::vector<std::string>& args,
                    bool checkpoint_flag, RunArgs& a) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "-o" && i + 1 < args.size()) a.out_path = args[++i];
    else if (args[i] == "--quiet") a.quiet = true;
    else if (args[i] == "--progress-file" && i + 1 < args.size()) a.progress_file = args[++i];
    else if (args[i] == "--provisional-file" && i + 1 < args.size()) a.provisional_file = args[++i];
    else if (checkpoint_flag && args[i] == "--checkpoint-dir" && i + 1 < args.size()) a.checkpoint_dir = args[++i];
    else if (a.input.empty() && !args[i].empty() && args[i][0] != '-') a.input = args[i];
    else {
      std::fprintf(stderr, "%s: unexpected argument '%s'\n%s", command, args[i].c_str(), usage);
      return false;
    }
  }
  if (a.input.empty()) std::fprintf(stderr, "%s", usage);
  if (!a.provisional_file.empty() && a.progress_file.empty()) {
    std::fprintf(stderr, "%s: --provisional-file needs --progress-file\n%s", command, usage);
    return false;
  }
  return !a.input.empty();
}

// run and resume once they hold the Run: the result file checked first (a run's result
// is not lost at its end), then the run under the signals and the progress bar,
// checkpointed into a.checkpoint_dir when given, and its result written.
int execute_and_write(const char* command, Run& run, RunArgs a) {
  if (a.out_path.empty()) a.out_path = file_stem(run.spec().name) + ".result.json";
  if (const std::string why = unwritable(a.out_path); !why.empty()) {
    std::fprintf(stderr, "%s: cannot write the result to %s: %s\n", command, a.out_path.c_str(), why.c_str());
    return kIo;
  }
  ProgressBar bar(!a.quiet && isatty(STDERR_FILENO));
  run.add_observer(&bar);
  std::optional<ProgressFile> progress;
  if (!a.progress_file.empty()) run.add_observer(&progress.emplace(a.progress_file, run, a.provisional_file));
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  Status status;
  std::unique_ptr<TrajectoryWriter> trajectory;  // with a checkpoint dir, it goes there
  try {
    if (a.checkpoint_dir.empty()) trajectory = attach_trajectory(run, trajectory_path_for_result(a.out_path));
    status = a.checkpoint_dir.empty() ? run.execute(&g_stop) : execute_with_checkpoints(run, a.checkpoint_dir, &g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", command, e.what());
    return kIo;
  }
  bar.finish();
  if (progress) progress->finish(run);
  return write_result(command, run, status, a.out_path);
}

}  // namespace

Status execute_with_checkpoints(Run& run, const std::string& dir, const std::atomic<bool>* stop) {
  // the trajectory observes before the checkpointer: a frame due at a checkpoint's step is
  // in the file before the checkpoint, so a run resumed from it finds the frame there
  const auto trajectory = attach_trajectory(run, std::filesystem::path(dir) / "trajectory.h5");
  Checkpointer ck(run, CheckpointOptions::from_spec(run.spec(), dir));
  report_failed_writes(ck);
  return run.execute(stop);
}

int cmd_run(const std::vector<std::string>& args) {
  RunArgs a;
  if (!parse_run_args("chute run", kRunUsage, args, true, a)) return kUsage;
  std::string text;
  if (!read_text_file(a.input, text)) {
    std::fprintf(stderr, "chute run: cannot read %s: %s\n", a.input.c_str(), std::strerror(errno));
    return kIo;
  }
  Spec spec;
  try {
    spec = parse_spec(text);
  } catch (const SpecError& e) {
    std::fprintf(stderr, "chute run: invalid spec: %s\n", e.what());
    return kBadSpec;
  }
  Run run(spec);
  return execute_and_write("chute run", run, a);
}

int cmd_resume(const std::vector<std::string>& args) {
  RunArgs a;
  if (!parse_run_args("chute resume", kResumeUsage, args, false, a)) return kUsage;
  Resumed r;
  try {
    r = resume_from(a.input);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chute resume: %s\n", e.what());
    return kNoCheckpoint;
  }
  for (const Rejected& rej : r.rejected) {
    std::fprintf(stderr, "chute resume: skipped %s (set aside as .rejected)\n", rej.reason.c_str());
  }
  Run& run = *r.run;
  if (!a.quiet) {
    std::printf("%s: resuming from %s at t = %.3f (step %llu, %s)\n", run.spec().name.c_str(), r.path.c_str(),
                run.simulation().time(), static_cast<unsigned long long>(run.simulation().step_count()),
                to_string(run.phase()));
  }
  a.checkpoint_dir = a.input;
  return execute_and_write("chute resume", run, a);
}

int cmd_inspect(const std::vector<std::string>& args) {
  if (args.size() != 1 || args[0].empty() || args[0][0] == '-') {
    std::fprintf(stderr, "%s", kInspectUsage);
    return kUsage;
  }
  Checkpoint ck;
  try {
    ck = read_checkpoint(args[0]);
  } catch (const CheckpointError& e) {
    std::fprintf(stderr, "chute inspect: refused: %s\n", e.what());
    return kNoCheckpoint;
  }
  const RunState& s = ck.state;
  std::size_t wall = 0;
  for (std::size_t i = 0; i < s.particles.n; ++i) {
    wall += (s.walls.lo_x[i] != 0 || s.walls.lo_y[i] != 0 || s.walls.lo_z[i] != 0) +
            (s.walls.hi_x[i] != 0 || s.walls.hi_y[i] != 0 || s.walls.hi_z[i] != 0);
  }
  std::printf("%s: valid checkpoint (schema %d, written by chute %s, digest %s)\n", args[0].c_str(), ck.schema,
              ck.program_version.c_str(), ck.digest.c_str());
  std::printf("  spec      %s (hash %s)\n", ck.spec.name.c_str(), hex64(ck.spec_hash).c_str());
  std::printf("  time      t = %.6g, step %llu\n", s.time, static_cast<unsigned long long>(s.step));
  std::printf("  phase     %s since step %llu, status %s\n", to_string(s.phase),
              static_cast<unsigned long long>(s.phase_start_step), to_string(s.status));
  std::printf("  grains    N = %zu (%zu mobile + %zu base)\n", s.particles.n, s.particles.n - s.particles.n_frozen,
              s.particles.n_frozen);
  std::printf("  contacts  %zu grain-grain in contact, %zu list pairs, %zu sidewall springs\n", s.touching,
              s.contacts.partner.size(), wall);
  std::size_t points = 0;
  for (const auto& [name, column] : s.series.arrays) {
    if (name == "t") points = column.size();
  }
  std::printf("  engine    %d thread(s), dt = %.6g, %llu neighbour builds, %zu series points\n", s.threads, s.dt,
              static_cast<unsigned long long>(s.contacts.builds), points);
  std::int64_t samples = 0;
  for (const auto& [name, value] : s.sampler.counters) {
    if (name == "samples") samples = value;
  }
  std::printf("  sampler   %lld profile samples\n", static_cast<long long>(samples));
  for (const ObserverState& d : ck.sections) {
    std::printf("  observer  %s: %zu arrays, %zu counters\n", d.name.c_str(), d.arrays.size(), d.counters.size());
  }
  return kOk;
}

}  // namespace chute::cli
