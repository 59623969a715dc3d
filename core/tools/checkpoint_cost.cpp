// chute_checkpoint_cost [DIR] [THREADS] [STEPS]: size, write time and read time of one
// checkpoint of the 12,000-grain benchmark scene (default spec, W = 10, N = 12000) after
// STEPS steps (default 200), and each as a fraction of the wall time of one simulated time
// unit, from the step rate over those steps.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "chute/io/checkpoint.hpp"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::temp_directory_path() / ("chute_ckpt_cost_" + std::to_string(getpid()));
  const int threads = argc > 2 ? std::atoi(argv[2]) : 2;
  const int steps = argc > 3 ? std::atoi(argv[3]) : 200;
  fs::create_directories(dir);
  constexpr int kRepeats = 5;

  chute::Spec spec;
  spec.name = "checkpoint_cost";
  spec.geometry.N = 12000;
  spec.numerics.threads = threads;
  spec.numerics.max_steps = steps;
  chute::Run run(spec);
  run.execute();
  const double steps_per_s = steps / run.wall_seconds();
  const double unit_s = 1.0 / run.dt() / steps_per_s;  // wall seconds per simulated time unit

  const fs::path path = dir / "cost.h5";
  std::vector<double> write_s, read_s, restore_s;
  std::uintmax_t bytes = 0;
  for (int k = 0; k < kRepeats; ++k) {
    const chute::CheckpointInfo info = chute::write_checkpoint(run, path);
    write_s.push_back(info.seconds);
    bytes = info.bytes;
  }
  for (int k = 0; k < kRepeats; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const chute::Checkpoint ck = chute::read_checkpoint(path, chute::spec_hash(spec));
    read_s.push_back(seconds_since(t0));
    const auto t1 = std::chrono::steady_clock::now();
    const auto resumed = ck.make_run();
    restore_s.push_back(seconds_since(t1));
  }
  fs::remove_all(dir);

  const auto& p = run.simulation().particles();
  const double w = median(write_s), r = median(read_s), m = median(restore_s);
  std::printf("grains            %zu (%zu mobile + %zu base), %zu list pairs, %d thread(s)\n", p.n, p.n - p.n_frozen,
              p.n_frozen, run.simulation().neighbours().pairs(), threads);
  std::printf("step rate         %.1f steps/s over %d steps, dt = %.4g -> %.1f s wall per time unit\n", steps_per_s,
              steps, run.dt(), unit_s);
  std::printf("checkpoint size   %.2f MB\n", static_cast<double>(bytes) / 1e6);
  std::printf("write (fsync'd)   %.1f ms = %.2e of one time unit\n", 1e3 * w, w / unit_s);
  std::printf("read + verify     %.1f ms = %.2e of one time unit\n", 1e3 * r, r / unit_s);
  std::printf("rebuild the Run   %.1f ms\n", 1e3 * m);
  std::printf("default schedule  every %.0f time units: writing costs %.2e of the run\n", spec.checkpoint.every_t,
              w / (spec.checkpoint.every_t * unit_s));
  return 0;
}
