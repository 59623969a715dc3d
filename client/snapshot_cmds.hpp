#pragma once
// Particles for ParaView:
//   chute snapshot FILE_OR_DIR -o DIR   XDMF sidecars for checkpoints and trajectories
// and the trajectory a run writes when its spec asks for one (sampling.snapshot_every).
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "chute/io/trajectory.hpp"
#include "chute/run/run.hpp"

namespace chute::cli {

int cmd_snapshot(const std::vector<std::string>& args);

/// The trajectory of a run writing its result to `result_path` without a checkpoint
/// directory: NAME.result.json -> NAME.traj.h5.
std::filesystem::path trajectory_path_for_result(const std::filesystem::path& result_path);

/// A TrajectoryWriter observing `run` into `file` when the run's spec asks for one
/// (sampling.snapshot_every > 0), else null; a file set aside is reported on stderr.
std::unique_ptr<TrajectoryWriter> attach_trajectory(Run& run, const std::filesystem::path& file);

}  // namespace chute::cli
