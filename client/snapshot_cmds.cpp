#include "snapshot_cmds.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>

#include "chute/io/xdmf.hpp"
#include "exit_codes.hpp"

namespace chute::cli {

namespace fs = std::filesystem;

namespace {

constexpr int kExitOk = kOk;
constexpr int kExitUsage = kUsage;
constexpr int kExitIo = kIo;
constexpr int kExitNotGrains = kNoCheckpoint;  // a file without grains is no usable checkpoint

const char* kSnapshotUsage =
    "usage: chute snapshot FILE_OR_DIR -o DIR\n"
    "  FILE_OR_DIR: a checkpoint (ckpt-*.h5), a trajectory (*.traj.h5, trajectory.h5) or a\n"
    "  checkpoint directory (every checkpoint and the trajectory in it); writes DIR/<name>.xmf,\n"
    "  which references the HDF5 file where it is, for ParaView\n";

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

fs::path trajectory_path_for_result(const fs::path& result_path) {
  std::string s = result_path.string();
  if (ends_with(s, ".result.json")) s.resize(s.size() - 12);
  else if (ends_with(s, ".json")) s.resize(s.size() - 5);
  return fs::path(s + ".traj.h5");
}

std::unique_ptr<TrajectoryWriter> attach_trajectory(Run& run, const fs::path& file) {
  const int every = run.spec().sampling.snapshot_every;
  if (every <= 0) return nullptr;
  auto w = std::make_unique<TrajectoryWriter>(run, file, static_cast<std::uint64_t>(every));
  if (!w->recovery().empty()) std::fprintf(stderr, "chute: trajectory: %s\n", w->recovery().c_str());
  w->set_error_handler([](const std::string& why) {
    std::fprintf(stderr, "\nchute: trajectory stopped: %s (the run goes on)\n", why.c_str());
  });
  return w;
}

int cmd_snapshot(const std::vector<std::string>& args) {
  std::string in, out_dir;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "-o" && i + 1 < args.size()) out_dir = args[++i];
    else if (in.empty() && !args[i].empty() && args[i][0] != '-') in = args[i];
    else {
      std::fprintf(stderr, "chute snapshot: unexpected argument '%s'\n%s", args[i].c_str(), kSnapshotUsage);
      return kExitUsage;
    }
  }
  if (in.empty() || out_dir.empty()) {
    std::fprintf(stderr, "%s", kSnapshotUsage);
    return kExitUsage;
  }
  std::error_code ec;
  std::vector<fs::path> files;
  if (fs::is_directory(in, ec)) {
    for (const auto& e : fs::directory_iterator(in, ec)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && ends_with(name, ".h5") && (name.rfind("ckpt-", 0) == 0 || name == "trajectory.h5")) {
        files.push_back(e.path());
      }
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) {
      std::fprintf(stderr, "chute snapshot: %s holds no checkpoint (ckpt-*.h5) and no trajectory.h5\n", in.c_str());
      return kExitNotGrains;
    }
  } else if (ends_with(in, ".json")) {
    std::fprintf(stderr,
                 "chute snapshot: %s is a result document, which holds profiles, not grains; give a checkpoint, "
                 "a checkpoint directory or a trajectory (spec field sampling.snapshot_every)\n",
                 in.c_str());
    return kExitNotGrains;
  } else {
    files.push_back(in);
  }
  fs::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "chute snapshot: cannot create %s: %s\n", out_dir.c_str(), ec.message().c_str());
    return kExitIo;
  }
  for (const fs::path& f : files) {
    const fs::path xmf = fs::path(out_dir) / sidecar_path(f.filename());
    try {
      const std::size_t frames = write_xdmf_sidecar(f, xmf);
      std::printf("%s: %zu frame%s of %s\n", xmf.string().c_str(), frames, frames == 1 ? "" : "s", f.string().c_str());
    } catch (const XdmfError& e) {
      std::fprintf(stderr, "chute snapshot: %s\n", e.what());
      return kExitNotGrains;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "chute snapshot: cannot write %s: %s\n", xmf.string().c_str(), e.what());
      return kExitIo;
    }
  }
  return kExitOk;
}

}  // namespace chute::cli
