#include "checkpoint_cmds.hpp"

#include "run_output.hpp"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <fstream>

#include "progress_bar.hpp"
#include "snapshot_cmds.hpp"

namespace chute::cli {

namespace {

constexpr int kExitOk = 0;
constexpr int kExitUsage = 2;
constexpr int kExitIo = 4;

std::atomic<bool> g_resume_stop{false};
void on_resume_signal(int) { g_resume_stop.store(true); }

const char* kResumeUsage = "usage: chute resume DIR [-o RESULT.json] [--quiet]\n";
const char* kInspectUsage = "usage: chute inspect FILE.h5\n";

void report_failed_writes(Checkpointer& ck) {
  ck.set_event_handler([](const CheckpointEvent& e) {
    if (e.kind == CheckpointEvent::Kind::failed) std::fprintf(stderr, "\nchute: checkpoint not written: %s\n", e.detail.c_str());
  });
}

}  // namespace

Status execute_with_checkpoints(Run& run, const std::string& dir, const std::atomic<bool>* stop,
                                const std::vector<StateSection>& sections) {
  // the trajectory observes before the checkpointer: a frame due at a checkpoint's step is
  // in the file before the checkpoint, so a run resumed from it finds the frame there
  const auto trajectory = attach_trajectory(run, std::filesystem::path(dir) / "trajectory.h5");
  Checkpointer ck(run, CheckpointOptions::from_spec(run.spec(), dir));
  for (const StateSection& s : sections) ck.add_section(s);
  report_failed_writes(ck);
  return run.execute(stop);
}

int cmd_resume(const std::vector<std::string>& args) {
  std::string dir, out_path;
  bool quiet = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "-o" && i + 1 < args.size()) out_path = args[++i];
    else if (args[i] == "--quiet") quiet = true;
    else if (dir.empty() && !args[i].empty() && args[i][0] != '-') dir = args[i];
    else {
      std::fprintf(stderr, "chute resume: unexpected argument '%s'\n%s", args[i].c_str(), kResumeUsage);
      return kExitUsage;
    }
  }
  if (dir.empty()) {
    std::fprintf(stderr, "%s", kResumeUsage);
    return kExitUsage;
  }
  Resumed r;
  try {
    r = resume_from(dir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chute resume: %s\n", e.what());
    return kExitNoCheckpoint;
  }
  for (const Rejected& rej : r.rejected) {
    std::fprintf(stderr, "chute resume: skipped %s (set aside as .rejected)\n", rej.reason.c_str());
  }
  Run& run = *r.run;
  if (out_path.empty()) out_path = run.spec().name + ".result.json";
  if (!quiet) {
    std::printf("%s: resuming from %s at t = %.3f (step %llu, %s)\n", run.spec().name.c_str(), r.path.c_str(),
                run.simulation().time(), static_cast<unsigned long long>(run.simulation().step_count()),
                to_string(run.phase()));
  }

  ProgressBar bar(!quiet && isatty(STDERR_FILENO));
  run.add_observer(&bar);
  std::signal(SIGINT, on_resume_signal);
  std::signal(SIGTERM, on_resume_signal);
  Status status;
  try {
    status = execute_with_checkpoints(run, dir, &g_resume_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "chute resume: %s\n", e.what());
    return kExitIo;
  }
  bar.finish();

  return write_result("chute resume", run, status, out_path);
}

int cmd_inspect(const std::vector<std::string>& args) {
  if (args.size() != 1 || args[0].empty() || args[0][0] == '-') {
    std::fprintf(stderr, "%s", kInspectUsage);
    return kExitUsage;
  }
  Checkpoint ck;
  try {
    ck = read_checkpoint(args[0]);
  } catch (const CheckpointError& e) {
    std::fprintf(stderr, "chute inspect: refused: %s\n", e.what());
    return kExitNoCheckpoint;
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
  std::printf("  engine    %d thread(s), dt = %.6g, %llu neighbour builds, %zu series points\n", s.threads, s.dt,
              static_cast<unsigned long long>(s.contacts.builds), s.series.size());
  std::int64_t samples = 0;
  for (const auto& [name, value] : s.sampler.counters) {
    if (name == "samples") samples = value;
  }
  std::printf("  sampler   %lld profile samples\n", static_cast<long long>(samples));
  for (const ObserverState& d : ck.sections) {
    std::printf("  observer  %s: %zu arrays, %zu counters\n", d.name.c_str(), d.arrays.size(), d.counters.size());
  }
  return kExitOk;
}

}  // namespace chute::cli
