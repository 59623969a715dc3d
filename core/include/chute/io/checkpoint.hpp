#pragma once
// Checkpoint / restart. One HDF5 file holds everything a Run needs to continue bit for
// bit: the grains (laid out as H5MD 1.1), the contact history, the driver's state, the
// observers' accumulators and the spec. The layout and the checks made on reading are
// stated in docs/checkpoint.md.
//
//   write_checkpoint    one file, atomically (temporary file, fsync, rename, fsync dir)
//   read_checkpoint     one file, verified; a bad file throws CheckpointError naming the check
//   open_or_resume      a job directory: newest valid file (older ones as fallback), or a fresh run
//   Checkpointer        an observer of a Run that writes checkpoints on the spec's schedule
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "chute/run/run.hpp"
#include "chute/run/run_state.hpp"
#include "chute/spec/spec.hpp"

namespace chute {

/// Version of the file layout; a reader refuses files with a larger number.
inline constexpr int kCheckpointSchema = 2;

/// FNV-1a, 64 bit, over `bytes` bytes (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
std::uint64_t fnv1a64(const void* data, std::size_t bytes);
/// The spec's identity: fnv1a64 of its canonical JSON (spec_to_json).
std::uint64_t spec_hash(const Spec& spec);
/// 16 lower-case hex digits.
std::string hex64(std::uint64_t v);

// ---- errors --------------------------------------------------------------------------

/// The check a file failed.
enum class CheckpointCheck {
  io,               ///< writing, renaming or syncing failed
  truncated,        ///< shorter than HDF5's recorded end of file, or empty
  unreadable,       ///< not an HDF5 file, or HDF5 cannot open or read it
  not_a_checkpoint, ///< HDF5, but no chute_schema_version attribute
  future_schema,    ///< written by a newer chute (schema version above kCheckpointSchema)
  old_schema,       ///< schema version below 1
  spec_mismatch,    ///< the file belongs to another spec than the one expected
  missing,          ///< a required group or dataset is absent
  shape,            ///< a dataset has the wrong shape or element type
  checksum,         ///< a dataset's bytes do not match its stored fnv1a64 checksum
  not_finite,       ///< a NaN or infinity in a floating-point dataset
  inconsistent,     ///< values that contradict each other or the spec
};
const char* to_string(CheckpointCheck c);

class CheckpointError : public std::runtime_error {
 public:
  CheckpointError(CheckpointCheck check, const std::string& path, const std::string& detail);
  CheckpointCheck check() const { return check_; }
  const std::string& path() const { return path_; }

 private:
  CheckpointCheck check_;
  std::string path_;
};

// ---- one file ------------------------------------------------------------------------

/// A verified checkpoint in memory.
struct Checkpoint {
  int schema = kCheckpointSchema;
  std::string program_version;
  std::string spec_json;        ///< canonical JSON, as stored
  std::uint64_t spec_hash = 0;  ///< fnv1a64 of spec_json
  Spec spec;
  RunState state;
  std::vector<ObserverState> sections;  ///< further observers' state (the Run's sampler is in state)
  std::string digest;           ///< fnv1a64 over every dataset's path and checksum, hex

  /// A Run of the stored spec, continued from the stored state (with the stored thread count).
  std::unique_ptr<Run> make_run() const;
  /// Copies the stored state of the observer saved as `name` into `observer`
  /// (load_state); throws CheckpointError (missing / inconsistent) when there is none or
  /// the names differ.
  void restore(const std::string& name, Checkpointable& observer) const;
};

/// What was written.
struct CheckpointInfo {
  std::filesystem::path path;
  std::uint64_t step = 0;
  double time = 0;
  std::uintmax_t bytes = 0;
  std::string digest;
  double seconds = 0;  ///< wall time of the write, fsyncs included
};

/// Writes `state` atomically to `path`: a temporary file `path.tmp` in the same directory,
/// flushed, closed and fsynced, renamed over `path`, then the directory fsynced. A state
/// with status `interrupted` is stored as `running` (it continues where it stopped).
/// Throws CheckpointError (io, not_finite) and leaves no temporary file behind.
/// `sections`: further observers' state (save_state), each under /sampler/<name>.
CheckpointInfo write_checkpoint(const RunState& state, const Spec& spec, const std::filesystem::path& path,
                                const std::vector<ObserverState>& sections = {});
CheckpointInfo write_checkpoint(const Run& run, const std::filesystem::path& path,
                                const std::vector<ObserverState>& sections = {});

/// Reads and verifies one file. With `expected_spec_hash`, a file of another spec is refused.
Checkpoint read_checkpoint(const std::filesystem::path& path,
                           std::optional<std::uint64_t> expected_spec_hash = std::nullopt);

// ---- a directory ---------------------------------------------------------------------
//
//   DIR/spec.json                  the job's canonical spec (written once, atomically)
//   DIR/ckpt-<step, 20 digits>.h5  checkpoints; the newest K are kept
//   DIR/*.h5.tmp                   a write in progress (or killed): ignored, then removed
//   DIR/*.h5.rejected[.N]          a file that failed verification, set aside (.N: the name was taken)

std::filesystem::path checkpoint_path(const std::filesystem::path& dir, std::uint64_t step);
/// Checkpoint files in `dir`, newest (highest step) first.
std::vector<std::filesystem::path> list_checkpoints(const std::filesystem::path& dir);
/// Renames a file that failed verification to FILE.rejected, or FILE.rejected.N (N = 1, 2,
/// ...) when that name is taken, so that no earlier set-aside file is overwritten. Returns
/// the new path; empty when the rename failed (the file then stays where it is).
std::filesystem::path set_aside_rejected(const std::filesystem::path& file);
/// The spec in DIR/spec.json, if there is one; throws SpecError if it does not parse.
std::optional<Spec> read_directory_spec(const std::filesystem::path& dir);

struct Rejected {
  std::filesystem::path path;
  std::string reason;
};

struct FoundCheckpoint {
  Checkpoint checkpoint;
  std::filesystem::path path;
  std::vector<Rejected> rejected;  ///< newer files that failed verification, newest first
};

/// The newest checkpoint in `dir` that passes verification (and matches
/// `expected_spec_hash` when given), falling back to older ones. Throws CheckpointError
/// (missing) listing every rejection when none is valid.
FoundCheckpoint find_latest_checkpoint(const std::filesystem::path& dir,
                                       std::optional<std::uint64_t> expected_spec_hash = std::nullopt);

struct Resumed {
  std::unique_ptr<Run> run;
  Checkpoint checkpoint;           ///< what was restored, for the observers' sections (default when fresh)
  std::filesystem::path path;      ///< the file continued from; empty: a fresh run
  std::vector<Rejected> rejected;  ///< renamed to *.rejected so that they are not tried again
};

/// The one way to a job's Run (the daemon's workers; `chute resume` through resume_from):
/// continued from the newest checkpoint in `dir` that passes verification and belongs to
/// `spec`, newer files that fail set aside as *.rejected; a fresh Run of `spec` when there
/// is none.
Resumed open_or_resume(const Spec& spec, const std::filesystem::path& dir);

/// `chute resume DIR`: the same for the spec in DIR/spec.json (of any spec when there is
/// none), but a directory without a valid checkpoint throws CheckpointError (missing),
/// listing every rejection.
Resumed resume_from(const std::filesystem::path& dir);

// ---- schedule ------------------------------------------------------------------------

struct CheckpointOptions {
  std::filesystem::path dir;
  double every_t = 10.0;       ///< simulated time between checkpoints [sqrt(d/g)]
  double every_wall_s = 600.0; ///< wall-clock time between checkpoints [s]
  int keep = 3;                ///< newest files kept

  static CheckpointOptions from_spec(const Spec& spec, std::filesystem::path dir);
};

struct CheckpointEvent {
  enum class Kind { written, removed, failed };
  Kind kind;
  std::filesystem::path path;
  std::string detail;   ///< why a write failed
  CheckpointInfo info;  ///< for `written`
};

/// Checkpoints a Run as one of its observers: at the first boundary of a fresh run, every
/// `every_t` of simulated time (the run ends a stretch of steps exactly there) or
/// `every_wall_s` of wall time (at the next boundary), at the start of each protocol phase,
/// and when Run::execute returns (at the end, at the cap, or stopped), unless the run failed.
/// It only reads the state, so where and when it saves never changes the trajectory. A
/// failed write is reported as an event and the run goes on. Keep it alive while the Run
/// executes.
class Checkpointer : public RunObserver {
 public:
  /// Registers itself as an observer of `run`. Creates the directory and DIR/spec.json;
  /// throws std::runtime_error when DIR/spec.json holds another spec or DIR holds a
  /// checkpoint later than the run's current step.
  Checkpointer(Run& run, CheckpointOptions options);
  ~Checkpointer() override;
  Checkpointer(const Checkpointer&) = delete;
  Checkpointer& operator=(const Checkpointer&) = delete;

  /// Adds `observer`'s state to every checkpoint, under /sampler/<name>; keep it alive
  /// while this Checkpointer saves.
  void add_section(std::string name, Checkpointable& observer);
  void set_event_handler(std::function<void(const CheckpointEvent&)> handler);

  std::size_t files_written() const { return written_; }
  const std::optional<CheckpointInfo>& last() const { return last_; }

  void on_phase(Phase p, const Simulation& sim) override;
  std::uint64_t next_boundary(std::uint64_t step) const override;
  void on_boundary(const Simulation& sim) override;
  void on_end(Status status, const Simulation& sim) override;

 private:
  void save();
  void prune();
  void emit(const CheckpointEvent& e);

  Run& run_;
  CheckpointOptions opt_;
  std::vector<std::pair<std::string, Checkpointable*>> sections_;
  std::function<void(const CheckpointEvent&)> handler_;
  std::uint64_t next_step_ = 0;          // simulated-time schedule
  std::uint64_t saved_step_ = UINT64_MAX;
  bool phase_due_ = false;               // a phase has begun since the last save
  std::int64_t last_save_ns_ = 0;        // steady-clock time of the last save
  std::int64_t wall_ns_ = 0;             // every_wall_s in ns
  std::size_t written_ = 0;
  std::optional<CheckpointInfo> last_;
};

}  // namespace chute
