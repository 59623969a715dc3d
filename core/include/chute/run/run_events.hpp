#pragma once
// The vocabulary of a run, for whoever follows one without driving it (the daemon's events,
// the client's progress bar, the sampler, the checkpointer): its phases and statuses, the
// diagnostic series, the progress report, and the observer interface. No engine types
// beyond a forward declaration.
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace chute {

class Simulation;  // chute/engine/simulation.hpp

enum class Phase { spinup, transient, sampling, done };
enum class Status { running, steady, jammed, not_steady, capped, interrupted, failed };

const char* to_string(Phase p);
const char* to_string(Status s);
/// The phase of a name to_string gives; empty for any other text.
std::optional<Phase> phase_from(std::string_view name);
/// The status of a name to_string gives; empty for any other text.
std::optional<Status> status_from(std::string_view name);

/// One point of the diagnostic series, taken every `diag_interval` of simulated time.
struct SeriesPoint {
  double t;            ///< simulated time [sqrt(d/g)]
  double ke_per_grain; ///< kinetic energy per mobile grain [mgd]
  double outflow;      ///< net mass through the periodic boundary since t = 0 [m]
  double contacts_per_grain;  ///< grain–grain contacts per grain (2 x pairs / grains)
  /// The bed (measure/bed.hpp), NaN where not measured (the bed watch off, or no slab in the band).
  double z0 = std::numeric_limits<double>::quiet_NaN();        ///< height where nu is half its maximum [d]
  double nu_creep = std::numeric_limits<double>::quiet_NaN();  ///< mean nu of the lower half of the bed [1]
};

struct Progress {
  Phase phase;
  double t;            ///< simulated time
  double t_target;     ///< simulated time at which the run is expected to end
  std::uint64_t step;
  double fraction;     ///< 0..1
  double steps_per_s;
  double eta_s;
  double ke_per_grain;
  double q_star;       ///< outflow rate over the last window, Q/(d sqrt(gd))
};

/// Called by Run::execute at step boundaries, on the thread that executes the run. An
/// observer never changes the simulation; what it does cannot change the trajectory.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  /// A phase begins (Phase::done: the protocol has ended).
  virtual void on_phase(Phase, const Simulation&) {}
  /// Every sampling.every steps of the sampling phase.
  virtual void on_sample(const Simulation&) {}
  /// Every diagnostic interval of simulated time.
  virtual void on_series(const SeriesPoint&) {}
  /// About every progress interval of wall time.
  virtual void on_progress(const Progress&) {}
  /// The first step after `step` at which this observer wants on_boundary called; the run
  /// ends a stretch of steps there. UINT64_MAX: none in particular.
  virtual std::uint64_t next_boundary(std::uint64_t /*step*/) const { return UINT64_MAX; }
  /// At a step boundary after everything of that step is done (series, phase changes,
  /// samples): the run's state is whole, and a run restored from it continues bit for bit.
  /// Called at least at each boundary next_boundary asked for, each phase change, and about
  /// every 64 steps.
  virtual void on_boundary(const Simulation&) {}
  /// Run::execute returns `status` (the state is the one of the last on_boundary or later).
  virtual void on_end(Status, const Simulation&) {}
};

/// What an observer that judges the run reports to it; the Run implements it and acts once
/// the observer returns (the protocol's own observers, chute/run/run_observers.hpp, report
/// through it at the boundaries they asked for).
class RunControl {
 public:
  virtual ~RunControl() = default;
  /// The run ends at this boundary with `status`; `why` is the result's diagnostic. The
  /// first report of a boundary stands.
  virtual void finish(Status status, std::string why = {}) = 0;
  /// The transient is over: the flow is steady and sampling begins.
  virtual void begin_sampling() = 0;
};

// ---- observer state ------------------------------------------------------------------

/// A named array of an observer's state, by reference; restoring resizes it to the stored
/// length.
struct StateArray {
  std::string name;
  std::vector<double>* data;
};

/// A named integer of an observer's state, by reference.
struct StateInt {
  std::string name;
  std::int64_t* value;
};

/// An observer whose accumulators are part of the run's state (the profile sampler, a
/// probe of a test): a checkpoint stores them under /sampler/<name> and a restore puts them
/// back before the run continues. Names are unique within an observer and contain no '/'.
class Checkpointable {
 public:
  virtual ~Checkpointable() = default;
  virtual std::vector<StateArray> state_arrays() = 0;
  virtual std::vector<StateInt> state_counters() { return {}; }
  /// Called once every array and counter is restored: checks that they agree (throws
  /// std::runtime_error naming what does not) and resets what is derived from them.
  virtual void restored() {}
};

/// An observer's state as plain copies, each list in name order: what a checkpoint holds.
struct ObserverState {
  std::string name;
  std::vector<std::pair<std::string, std::vector<double>>> arrays;
  std::vector<std::pair<std::string, std::int64_t>> counters;
};

/// Copies the state of `observer` out under `name`.
ObserverState save_state(std::string name, Checkpointable& observer);
/// Copies `state` into `observer` (every array and counter by name, then restored()).
/// Throws std::invalid_argument naming the section and the array or counter when the two
/// hold different names, and when restored() refuses the result.
void load_state(const ObserverState& state, Checkpointable& observer);

}  // namespace chute
