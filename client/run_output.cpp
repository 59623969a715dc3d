#include "run_output.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "chute/io/atomic_file.hpp"
#include "exit_codes.hpp"

namespace chute::cli {

namespace fs = std::filesystem;

bool read_text_file(const std::string& path, std::string& out) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    errno = EISDIR;
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return false;
  out = ss.str();
  return true;
}

std::string file_stem(const std::string& name) {
  std::string out = name;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(out[i]);
    const bool safe = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
                      c == '_' || (c == '.' && i > 0);
    if (!safe) out[i] = '_';
  }
  return out.empty() ? "chute" : out;
}

std::string unwritable(const std::string& path) {
  const fs::path p(path);
  std::error_code ec;
  if (fs::is_directory(p, ec)) return "it is a directory";
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir, ec)) return "no directory " + dir.string();
  if (access(dir.c_str(), W_OK | X_OK) != 0) return dir.string() + ": " + std::strerror(errno);
  if (fs::exists(p, ec) && access(p.c_str(), W_OK) != 0) return std::strerror(errno);
  return "";
}

int write_result(const char* command, const Run& run, Status status, const std::string& out_path) {
  try {
    write_file_atomically(out_path, run.result().dump(1) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: cannot write %s: %s\n", command, out_path.c_str(), e.what());
    return kIo;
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
  if (status == Status::failed) return kJobFailed;
  if (status == Status::interrupted) return kJobCancelled;
  return kOk;
}

}  // namespace chute::cli
