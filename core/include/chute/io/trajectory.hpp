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

#include "chute/run/run.hpp"

namespace chute {

/// Root attribute (int32, the layout's version) that marks a trajectory file.
inline constexpr const char* kTrajectoryAttr = "chute_trajectory";

/// The path of frame k's flat N x 3 view of `element`.
std::string trajectory_frame_path(std::size_t k, const std::string& element);

/// An observer that appends a frame at every step that is a multiple of `every` (step 0
/// included; also the final state when it falls on one), flushing the file after each, and
/// rewrites the sidecar `<file>.xmf`; each frame goes first to the journal (journal_path).
/// A run at step 0 starts the file afresh. A run at a later step S (resumed from a
/// checkpoint) writes the frames at steps <= S into a new file that replaces the one it
/// finds (atomically), so that its trajectory is the one of a run never interrupted: from
/// the journal when it holds them, else from the old file, which is then read only by a
/// child process (a file torn by a kill that makes HDF5 crash never takes the run down).
/// A file that does not open, belongs to another spec, is inconsistent or lacks frames at
/// steps <= S is set aside as `<file>.rejected[.N]`, never opened again, and the frames
/// that could be read (none, at worst) are kept; see recovery().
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
  /// Empty, or what was wrong with a file found at the path (it was set aside) and which
  /// frames were lost with it.
  const std::string& recovery() const { return recovery_; }
  /// The journal beside `file` (FILE.journal): every frame also goes there, appended as one
  /// checksummed record, so that a resume can rebuild the frames up to its checkpoint
  /// whatever a kill did to the HDF5 file. Removed when the file is closed cleanly.
  static std::filesystem::path journal_path(const std::filesystem::path& file);

  std::uint64_t next_boundary(std::uint64_t step) const override;
  void on_boundary(const Simulation& sim) override;
  void on_end(Status status, const Simulation& sim) override;

 private:
  void create(const Run& run, const std::filesystem::path& path);
  void recover(const Run& run);
  // frames at steps <= `upto` into a new file `into`, from the journal or (in a child
  // process) from file_; empty, or why frames were lost (`kept`: how many were copied)
  std::string rebuild_from_journal(const Run& run, const std::filesystem::path& into, std::uint64_t upto);
  std::string copy_frames(const Run& run, const std::filesystem::path& into, std::uint64_t upto, std::size_t& kept);
  std::string frames_missing(std::size_t kept, std::int64_t last_kept, std::uint64_t upto) const;
  void open_written();     // a file this process or its child wrote whole and closed
  void rewrite_journal();  // the journal of the frames in the open file
  void open_datasets();
  void write_frame(const Simulation& sim);
  void write_element(std::size_t k, int e, const double* rows);  // row k of element e
  void write_clock(std::size_t k, std::int64_t step, double time);  // then frame k counts
  void write_sidecar();
  bool close();  // false: HDF5 could not close the file cleanly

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
  std::uint64_t spec_id_ = 0;
  std::vector<double> rec_;               // a journal record: step, time, the three elements' xyz, checksum
  int journal_ = -1;                      // the journal, open for appending
  std::int64_t file_id_ = -1;
  std::int64_t value_[3] = {-1, -1, -1};
  std::int64_t step_ = -1, time_ = -1;
};

}  // namespace chute
