#pragma once
// The protocol's own observers. A Run owns one of each and registers them before any
// other: they choose their step boundaries through RunObserver::next_boundary, follow the
// phases through on_phase, and the Run asks them for their verdict at the boundaries they
// asked for.
//
//   EnergyGuard          every ~0.01 time units: a blow-up fails the run within a few steps
//   DiagnosticSeries     every diagnostic interval: kinetic energy, outflowing mass, contacts,
//                        and the bed (z0, creeping-zone nu) when protocol.watch_bed
//   SteadyStateDetector  at each diagnostic point of the transient: steady, jammed, not steady
//
// The steady test itself is a pure function of a series of named quantities
// (steady::compare_windows), testable on a made-up series with no engine.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "chute/measure/bed.hpp"
#include "chute/run/run_events.hpp"
#include "chute/spec/spec.hpp"

namespace chute {

// ---- the steady test -----------------------------------------------------------------

namespace steady {

/// How a quantity is compared between two windows.
enum class Measure {
  mean,    ///< its mean over the points of each window (the kinetic energy)
  change,  ///< its change across each window (a running count: the outflowing mass)
};

/// A quantity of the diagnostic series the steady test watches. A `mean` is taken over the
/// window's finite points (NaN: not measured there); a window with none compares as
/// agreeing (there is nothing to watch: a bed too shallow for the creeping band).
struct Quantity {
  const char* name;
  double SeriesPoint::*value;
  Measure measure;
  double floor;  ///< resolution: two windows closer than this always agree [the quantity's unit], >= 0
  /// relative tolerance; < 0: the protocol's steady_tol. 0 with a floor: an absolute tolerance.
  double tol = -1;
};

/// The two windows of one quantity.
struct Comparison {
  const char* name;
  double first;   ///< the earlier window's mean or change (NaN: not measured in it)
  double second;  ///< the later window's
  bool within;    ///< within_tolerance(first, second, tol, floor), or not measured
  bool measured = true;  ///< false when a window holds no finite point
};

/// a1 and a2 differ by at most tol times the larger magnitude, or by `floor`.
bool within_tolerance(double a1, double a2, double tol, double floor);

/// Whether `series` holds two windows of `per_window` points for every measure (a
/// `change` window spans per_window intervals, so it needs one point more).
bool has_two_windows(std::span<const SeriesPoint> series, std::size_t per_window);

/// `q` over the last two windows of `per_window` points of `series`
/// (has_two_windows must hold); `tol` is the relative tolerance where q.tol < 0.
Comparison compare_windows(std::span<const SeriesPoint> series, const Quantity& q, std::size_t per_window,
                           double tol);

/// Where the transient stands at a diagnostic point, the last of `series`, `points_in`
/// points and `t_in` of simulated time after it began: Status::jammed when the last
/// point's kinetic energy per grain is below jam_ke; steady when both windows of
/// steady_window (`per_window` points each) lie inside the transient and every quantity
/// agrees between them; not_steady when the transient's budget is spent (within half a step
/// `dt`); Status::running otherwise.
Status verdict(std::span<const SeriesPoint> series, std::span<const Quantity> quantities, std::size_t per_window,
               std::size_t points_in, double t_in, const ProtocolSpec& protocol, double dt);

/// The quantities the protocol watches: the mean kinetic energy per grain (no floor) and
/// the outflowing mass with a floor of two grain masses (the crossing count's resolution).
std::vector<Quantity> protocol_quantities();

/// The bed's quantities (protocol.watch_bed): the mean z0 within bed_z0_tol [d] and the mean
/// creeping-zone volume fraction within bed_nu_tol, both absolute (floor = the tolerance,
/// no relative part): a relative steady_tol of 5% would let z0 move by a grain diameter and
/// nu by 0.03, more than the whole ageing of a bed.
std::vector<Quantity> bed_quantities(const ProtocolSpec& protocol);

/// The time of the last point of `series`, among those with t in [t_from, t_to] that end two
/// windows of `per_window` points, at which some quantity of `quantities` did not agree
/// between them; NaN when there is none (or no such point).
double last_drift(std::span<const SeriesPoint> series, std::span<const Quantity> quantities, std::size_t per_window,
                  double t_from, double t_to, double tol);

}  // namespace steady

// ---- observers -----------------------------------------------------------------------

/// Non-finite or geometrically growing kinetic energy. Checked every kGuardTime of simulated
/// time (at most every 10 steps); above a floor of 0.01 mgd per grain the energy cannot
/// physically double that fast, while an unstable integration grows by a fixed factor
/// every step. Its one value, the energy at the last check, is not checkpointed: a run
/// continued from a checkpoint re-arms the guard at its first check.
class EnergyGuard : public RunObserver {
 public:
  EnergyGuard(const Spec& spec, double dt);
  std::uint64_t next_boundary(std::uint64_t step) const override { return step + every_ - step % every_; }
  bool due(std::uint64_t step) const { return step % every_ == 0; }
  /// Reports a failed run to `run` when the integration is unstable, saying why: the cause,
  /// the step, the deepest pair and a time step to try.
  void check(const Simulation& sim, RunControl& run);
  void rearm() { last_ke_ = -1; }

 private:
  std::uint64_t every_;
  double dt_over_tc_;
  double last_ke_ = -1;  // kinetic energy per grain at the last check [mgd]
};

/// The diagnostic series, taken every `diag_interval` of simulated time (0.5, at least every
/// step): kinetic energy per mobile grain, the net mass through the periodic boundary (the
/// outflow count), contacts per grain and, with a bed probe, z0 and the creeping zone's
/// volume fraction (NaN without). Its state is the series, as columns named t,
/// ke_per_grain, outflow_mass, contacts_per_grain and, with the probe, z0 and nu_creep (-1
/// where not measured): /sampler/series of a checkpoint.
class DiagnosticSeries : public RunObserver, public Checkpointable {
 public:
  /// `t_total`: the protocol's length, for the reservation (no allocation while it runs).
  /// `bed`: the probe of the bed, if it is watched.
  DiagnosticSeries(double dt, double t_total, std::optional<measure::BedProbe> bed = std::nullopt);
  bool watches_bed() const { return bed_.has_value(); }
  std::uint64_t next_boundary(std::uint64_t step) const override { return step + every_ - step % every_; }
  bool due(std::uint64_t step) const { return step % every_ == 0; }
  std::uint64_t every() const { return every_; }
  double interval() const { return static_cast<double>(every_) * dt_; }

  /// Takes the point of the simulation's current state.
  const SeriesPoint& record(const Simulation& sim);
  const std::vector<SeriesPoint>& points() const { return points_; }
  void restore(std::vector<SeriesPoint> points) { points_ = std::move(points); }
  /// The outflow rate over the last (up to) 20 intervals, Q/(d sqrt(gd)), for a gap `W`.
  double q_star(double W) const;

  std::vector<StateArray> state_arrays() override;
  /// The points back from the columns; throws std::runtime_error when their lengths differ.
  void restored() override;

 private:
  double dt_;
  std::uint64_t every_;
  std::size_t capacity_;
  std::vector<SeriesPoint> points_;
  std::optional<measure::BedProbe> bed_;
  std::vector<double> t_, ke_, out_, nc_, z0_, nu_;  // the columns of the state, filled on demand
};

/// The transient's end. Steady: over the last two windows of steady_window, every watched
/// quantity changes by less than steady_tol (steady::verdict); jammed: kinetic
/// energy per grain below jam_ke; not steady: the transient's budget is spent. With
/// protocol.watch_bed the bed's quantities are watched too (steady::bed_quantities). It follows
/// the phases (on_phase) and reads the series it is given; its state is the time the flow
/// was found steady and the transient's first step (checkpointed as /sampler/steady).
class SteadyStateDetector : public RunObserver, public Checkpointable {
 public:
  SteadyStateDetector(const ProtocolSpec& protocol, const DiagnosticSeries& series, double dt);
  /// Watches `q` too (the protocol's quantities are watched from the start).
  void watch(const steady::Quantity& q) { quantities_.push_back(q); }
  const std::vector<steady::Quantity>& quantities() const { return quantities_; }

  void on_phase(Phase p, const Simulation& sim) override;
  /// At a diagnostic point of the transient: reports to `run` a steady flow (begin_sampling),
  /// a jammed pile or a spent budget (finish with jammed or not_steady); nothing: go on.
  void decide(const Simulation& sim, RunControl& run);
  /// The time the flow was found steady [sqrt(d/g)]; -1 while not.
  double steady_time() const { return steady_time_; }
  /// The step at which the transient began.
  std::uint64_t transient_start() const { return start_step_; }
  std::size_t per_window() const { return per_window_; }
  void restore(double steady_time, std::uint64_t transient_start) {
    steady_time_ = steady_time;
    start_step_ = transient_start;
  }
  /// Its state: steady_time (one value) and the counter transient_start: /sampler/steady.
  std::vector<StateArray> state_arrays() override;
  std::vector<StateInt> state_counters() override;
  void restored() override;

 private:
  std::vector<double> time_state_;
  std::int64_t start_state_ = 0;
  ProtocolSpec pr_;
  const DiagnosticSeries& series_;
  double dt_;
  std::vector<steady::Quantity> quantities_;
  std::size_t per_window_;
  std::uint64_t start_step_ = 0;
  double steady_time_ = -1;
};

}  // namespace chute
