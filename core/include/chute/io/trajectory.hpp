#pragma once
// The optional trajectory of a run (spec field sampling.snapshot_every, in steps): position,
// velocity and angular velocity of every grain every K steps, as H5MD 1.1 time series in one
// HDF5 file, with an XDMF sidecar (chute/io/xdmf.hpp) that ParaView opens as a time series.
// Layout, kill safety and resume: docs/snapshots.md.
//
//   /particles/grains/<element>/value   float64 (F, N, 3)  element: position, velocity,
//   /particles/grains/<element>/step    int64 (F)            angular_velocity (step and time
//   /particles/grains/<element>/time    float64 (F)          are one dataset, hard-linked)
//   /particles/grains/radius, id        float64 / int64 (N)  time-independent
//   /xdmf/<k>/<element>                 float64 (N, 3)     frame k of the element: a virtual
//                                                          dataset over row k of its value
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "chute/run.hpp"

namespace chute {

/// Root attribute (int32, the layout's version) that marks a trajectory file.
inline constexpr const char* kTrajectoryAttr = "chute_trajectory";

/// The path of frame k's flat N x 3 view of `element`.
std::string trajectory_frame_path(std::size_t k, const std::string& element);

/// An observer that appends a frame at every step that is a multiple of `every` (step 0
/// included; also the final state when it falls on one), flushing the file after each, and
/// rewrites the sidecar `<file>.xmf`. A run at step 0 starts the file afresh; a run at a
/// later step (resumed from a checkpoint) keeps the frames up to its step and drops later
/// ones, so that its trajectory is the one of a run never interrupted. A file that does
/// not open, belongs to another spec or is inconsistent is set aside as `<file>.rejected`
/// (see recovery()) and a new one is begun.
class TrajectoryWriter : public RunObserver {
 public:
  /// Registers itself as an observer of `run`; throws std::runtime_error when the file
  /// cannot be created or written.
  TrajectoryWriter(Run& run, std::filesystem::path file, std::uint64_t every);
  ~TrajectoryWriter() override;
  TrajectoryWriter(const TrajectoryWriter&) = delete;
  TrajectoryWriter& operator=(const TrajectoryWriter&) = delete;

  /// Called with the reason when a frame cannot be written; the run goes on without
  /// further frames (an observer never stops the run).
  void set_error_handler(std::function<void(const std::string&)> handler) { on_error_ = std::move(handler); }
  /// Empty, or why frames stopped being written.
  const std::string& error() const { return error_; }

  const std::filesystem::path& file() const { return file_; }
  std::size_t frames() const { return frames_; }
  /// Empty, or what was wrong with a file found at the path (it was set aside).
  const std::string& recovery() const { return recovery_; }

  std::uint64_t next_boundary(std::uint64_t step) const override;
  void on_boundary(const Simulation& sim) override;
  void on_end(Status status, const Simulation& sim) override;

 private:
  void create(const Run& run);
  bool reopen(const Run& run);  // false: the file is not one this run can continue
  void open_datasets();
  void truncate_after(std::uint64_t step);
  void write_frame(const Simulation& sim);
  void write_sidecar();
  void close();

  std::filesystem::path file_;
  std::uint64_t every_;
  std::size_t n_ = 0;
  std::size_t frames_ = 0;
  std::uint64_t last_step_ = UINT64_MAX;  // step of the newest frame, UINT64_MAX: none
  std::string recovery_;
  std::string error_;
  std::function<void(const std::string&)> on_error_;
  std::string spec_hash_;
  std::vector<std::uint64_t> steps_;     // of the frames in the file, for the sidecar
  std::vector<double> times_;
  std::vector<double> buf_;               // one frame of one element, interleaved xyz
  std::int64_t file_id_ = -1;
  std::int64_t value_[3] = {-1, -1, -1};
  std::int64_t step_ = -1, time_ = -1;
};

}  // namespace chute
