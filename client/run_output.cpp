#include "run_output.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

namespace chute::cli {

bool read_text_file(const std::string& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  out = ss.str();
  return true;
}

int write_result(const char* command, const Run& run, Status status, const std::string& out_path) {
  std::ofstream out(out_path, std::ios::binary);
  out << run.result().dump(1) << "\n";
  out.close();
  if (!out) {
    std::fprintf(stderr, "%s: cannot write %s\n", command, out_path.c_str());
    return 4;
  }
  const Simulation& sim = run.simulation();
  const Particles& p = sim.particles();
  std::printf("%s: status %s after t = %.2f (%llu steps, %zu mobile + %zu base grains)\n", run.spec().name.c_str(),
              to_string(status), sim.time(), static_cast<unsigned long long>(sim.step_count()), p.n - p.n_frozen,
              p.n_frozen);
  if (!run.diagnostic().empty()) std::printf("  diagnostic: %s\n", run.diagnostic().c_str());
  if (!run.series().empty()) {
    std::printf("  kinetic energy per grain %.4g mgd, %.2f contacts per grain\n", run.series().back().ke_per_grain,
                run.series().back().contacts_per_grain);
  }
  for (const std::string& w : run.warnings()) std::printf("  warning: %s\n", w.c_str());
  std::printf("  %d thread(s), %.1f s wall\n", sim.params().threads, run.wall_seconds());
  std::printf("  result written to %s\n", out_path.c_str());
  return 0;
}

}  // namespace chute::cli
