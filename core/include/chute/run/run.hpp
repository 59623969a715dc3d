#pragma once
// The chute protocol driver: spin-up at theta_start, transient at theta until the
// flow is steady (or jams, or the budget runs out), then sampling.
//
// The driver owns the Simulation and calls its observers (chute/run/run_events.hpp) at step
// boundaries; observers never change the state. Every decision depends on the state only
// (never on wall-clock time), so a run is reproducible step for step, and a checkpointer
// observing it saves at any boundary it asks for without changing the trajectory.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "chute/engine/simulation.hpp"
#include "chute/run/run_events.hpp"
#include "chute/run/run_observers.hpp"
#include "chute/spec/spec.hpp"

namespace chute {

struct RunState;  // chute/run/run_state.hpp
namespace measure {
class ProfileSampler;  // chute/measure/profiles.hpp
}

class Run {
 public:
  explicit Run(Spec spec);
  ~Run();
  Run(const Run&) = delete;
  Run& operator=(const Run&) = delete;

  void add_observer(RunObserver* o) { observers_.push_back(o); }
  void set_progress_interval(double seconds) { progress_interval_s_ = seconds; }

  /// Runs to the end of the protocol, to max_steps, or until *stop becomes true (checked at
  /// every step boundary, about every 64 steps: Status::interrupted). A later execute()
  /// continues an interrupted run.
  Status execute(const std::atomic<bool>* stop = nullptr);

  const Spec& spec() const { return spec_; }
  const Simulation& simulation() const { return *sim_; }
  Phase phase() const { return phase_; }
  Status status() const { return status_; }
  double dt() const { return dt_; }
  double diag_interval() const { return series_->interval(); }
  const std::vector<SeriesPoint>& series() const { return series_->points(); }
  double steady_time() const { return steady_->steady_time(); }
  double wall_seconds() const { return wall_s_; }
  /// Why the run failed (empty unless status is failed).
  const std::string& diagnostic() const { return diagnostic_; }

  /// The steady-state detector of the transient; watch() adds a quantity to its test.
  SteadyStateDetector& steady_detector() { return *steady_; }
  /// The profile sampler of the sampling phase (registered after the protocol's own
  /// observers, before any other).
  const measure::ProfileSampler& sampler() const { return *sampler_; }
  measure::ProfileSampler& sampler() { return *sampler_; }

  /// Result document: spec, status, series, performance, and the measurement (profiles,
  /// transverse, scalars; provisional unless the run is steady). A JSON value: text only
  /// where it is written to a file or sent.
  nlohmann::json result() const;
  /// How old the bed was when sampling began (result key "bed_age", docs/results.md).
  nlohmann::json bed_age() const;
  /// The result's warnings: springs too soft for the load, a flow or a bed that drifted while sampled.
  std::vector<std::string> warnings() const;

  // checkpoint / restart (defined in run_state.cpp; see chute/run/run_state.hpp)
  /// Copies out everything that decides how the run continues.
  RunState export_state() const;
  /// Replaces the state by one exported from a Run of the same spec; not while executing.
  void import_state(const RunState& state);

  /// Starts this run from the engine state of another run with the same grains (a steady
  /// state, say): positions, velocities, spins, forces and contact history are taken
  /// over; the clock, the series and the measurement start afresh at t = 0 in the
  /// transient phase, at this spec's angle. The stiffness moves from the state's k_n to
  /// this spec's geometrically over `ramp_time` (a jump in k_n at fixed overlaps launches
  /// the bed); another skin takes effect at the first step's neighbour rebuild. Throws
  /// std::invalid_argument when the grains, the sidewall gap, the periodic length or the
  /// thread count differ, or when this spec's time step is not
  /// stable at the state's stiffness. Not while executing. A run cannot be checkpointed
  /// while its ramp lasts (export_state throws).
  void start_from(const RunState& state, double ramp_time);
  /// True while a stiffness ramp begun by start_from lasts.
  bool ramping() const { return ramp_time_ > 0 && sim_->time() < ramp_time_; }

 private:
  void enter(Phase p);
  void record_series();
  /// Empty, or the warning that the sampling period so far fails the steady test.
  std::string sampling_drift() const;
  /// Empty, or the warning that the bed drifted beyond its tolerances during sampling.
  std::string sampling_bed_drift() const;
  /// warnings() for the overlaps of the current state, which result() reports too.
  std::vector<std::string> warnings_for(const Simulation::OverlapStats& ov) const;
  bool health_check();
  Progress progress(double steps_per_s) const;
  /// The protocol's decision after the steps that end at this boundary; false: the run ends.
  bool after_steps(std::uint64_t every);
  /// Steps from now to the next boundary at which something may happen.
  std::uint64_t stretch(std::uint64_t cap, std::uint64_t every) const;

  Spec spec_;
  double dt_;
  std::unique_ptr<Simulation> sim_;
  EnergyGuard guard_;
  // held by pointer, as the sampler: their state is copied out through Checkpointable from
  // the const export_state
  std::unique_ptr<DiagnosticSeries> series_;
  std::unique_ptr<SteadyStateDetector> steady_;
  std::unique_ptr<measure::ProfileSampler> sampler_;
  std::vector<RunObserver*> observers_;
  Phase phase_ = Phase::spinup;
  Status status_ = Status::running;
  std::uint64_t phase_start_step_ = 0;
  std::string diagnostic_;
  double progress_interval_s_ = 0.5;
  double wall_s_ = 0;
  std::uint64_t steps_run_ = 0;
  std::array<std::uint64_t, 4> rng_state_{};  // generator state after building the scene
  double ramp_kn0_ = 0;     // stiffness at t = 0 of a run begun by start_from [mg/d]
  double ramp_time_ = 0;    // duration of its stiffness ramp [sqrt(d/g)]; 0: no ramp
};

}  // namespace chute
