#include "chute/run/run_observers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "chute/engine/material.hpp"
#include "chute/engine/simulation.hpp"

namespace chute {

// ---- the steady test -----------------------------------------------------------------

namespace steady {

bool within_tolerance(double a1, double a2, double tol, double floor) {
  return std::fabs(a2 - a1) <= std::max(tol * std::max(std::fabs(a1), std::fabs(a2)), floor);
}

bool has_two_windows(std::span<const SeriesPoint> series, std::size_t per_window) {
  return per_window >= 1 && series.size() > 2 * per_window;
}

Comparison compare_windows(std::span<const SeriesPoint> series, const Quantity& q, std::size_t per_window,
                           double tol) {
  const std::size_t end = series.size(), w = per_window;
  Comparison c{q.name, 0.0, 0.0, false};
  switch (q.measure) {
    case Measure::mean:
      for (std::size_t k = end - 2 * w; k < end - w; ++k) c.first += series[k].*q.value;
      for (std::size_t k = end - w; k < end; ++k) c.second += series[k].*q.value;
      c.first /= w;
      c.second /= w;
      break;
    case Measure::change:
      c.first = series[end - w - 1].*q.value - series[end - 2 * w - 1].*q.value;
      c.second = series[end - 1].*q.value - series[end - w - 1].*q.value;
      break;
  }
  c.within = within_tolerance(c.first, c.second, tol, q.floor);
  return c;
}

Status verdict(std::span<const SeriesPoint> series, std::span<const Quantity> quantities, std::size_t per_window,
               std::size_t points_in, double t_in, const ProtocolSpec& pr, double dt) {
  if (series.back().ke_per_grain < pr.jam_ke) return Status::jammed;
  if (points_in >= 2 * per_window && has_two_windows(series, per_window)) {
    bool steady = true;
    for (const Quantity& q : quantities) steady = steady && compare_windows(series, q, per_window, pr.steady_tol).within;
    if (steady) return Status::steady;
  }
  if (t_in >= pr.t_transient_max - 0.5 * dt) return Status::not_steady;
  return Status::running;
}

std::vector<Quantity> protocol_quantities() {
  return {{"ke_per_grain", &SeriesPoint::ke_per_grain, Measure::mean, 0.0},
          {"outflow_mass", &SeriesPoint::outflow, Measure::change, 2.0}};
}

}  // namespace steady

// ---- energy guard --------------------------------------------------------------------

namespace {
// gravity raises ln KE by at most 2 g / v per unit time, 14 at the floor's speed
// 0.14 sqrt(gd), a factor 1.15 over kGuardTime
constexpr double kGuardTime = 0.01;       ///< [sqrt(d/g)]
constexpr std::uint64_t kGuardMaxSteps = 10;
constexpr double kGuardFloor = 1e-2;      ///< [mgd] per grain
constexpr double kGuardGrowth = 2.0;

double ke_per_mobile_grain(const Simulation& sim) {
  return sim.kinetic_energy() / static_cast<double>(sim.particles().n - sim.particles().n_frozen);
}
}  // namespace

EnergyGuard::EnergyGuard(const Spec& spec, double dt)
    : every_(std::clamp<std::uint64_t>(static_cast<std::uint64_t>(kGuardTime / dt), 1, kGuardMaxSteps)),
      dt_over_tc_(spec.numerics.dt_over_tc) {}

std::string EnergyGuard::check(const Simulation& sim) {
  const double ke = ke_per_mobile_grain(sim);
  const double before = last_ke_;
  last_ke_ = ke;
  const bool blown = !std::isfinite(ke);
  const bool growing = before > 0 && ke > kGuardFloor && ke > kGuardGrowth * before;
  if (!blown && !growing) return {};
  const Simulation::OverlapStats ov = sim.overlaps();
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "%s at t = %.4f (step %llu): the integration is unstable; deepest pair: grains %zu and %zu, overlap "
                "%.3g d; try numerics.dt_over_tc <= %.3g",
                blown ? "kinetic energy is not finite" : "kinetic energy per grain more than doubled within 0.01 time units",
                sim.time(), static_cast<unsigned long long>(sim.step_count()), ov.i, ov.j, ov.max, 0.5 * dt_over_tc_);
  std::string why = buf;
  if (growing) {
    std::snprintf(buf, sizeof buf, " (%.3g -> %.3g mgd per grain)", before, ke);
    why += buf;
  }
  return why;
}

// ---- diagnostic series ---------------------------------------------------------------

DiagnosticSeries::DiagnosticSeries(double dt, double t_total)
    : dt_(dt), every_(std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(0.5 / dt)))) {
  points_.reserve(static_cast<std::size_t>(t_total / interval()) + 16);
}

const SeriesPoint& DiagnosticSeries::record(const Simulation& sim) {
  points_.push_back(SeriesPoint{sim.time(), ke_per_mobile_grain(sim), sim.outflow_mass(),
                                2.0 * static_cast<double>(sim.contacts()) / static_cast<double>(sim.particles().n)});
  return points_.back();
}

double DiagnosticSeries::q_star(double W) const {
  if (points_.empty()) return 0.0;
  const std::size_t back = std::min<std::size_t>(points_.size() - 1, 20);
  const SeriesPoint& a = points_[points_.size() - 1 - back];
  const SeriesPoint& b = points_.back();
  const double span = b.t - a.t;
  return span > 0 ? (b.outflow - a.outflow) / (span * W * kGrainDensity) : 0.0;
}

// ---- steady-state detector -----------------------------------------------------------

SteadyStateDetector::SteadyStateDetector(const ProtocolSpec& protocol, const DiagnosticSeries& series, double dt)
    : pr_(protocol),
      series_(series),
      dt_(dt),
      quantities_(steady::protocol_quantities()),
      per_window_(static_cast<std::size_t>(std::llround(protocol.steady_window / series.interval()))) {}

void SteadyStateDetector::on_phase(Phase p, const Simulation& sim) {
  if (p == Phase::transient) start_step_ = sim.step_count();
}

Status SteadyStateDetector::decide(const Simulation& sim) {
  const double t_in = sim.time() - start_step_ * dt_;
  const std::size_t points_in = static_cast<std::size_t>((sim.step_count() - start_step_) / series_.every());
  const Status v = steady::verdict(series_.points(), quantities_, per_window_, points_in, t_in, pr_, dt_);
  if (v == Status::steady) steady_time_ = sim.time();
  return v;
}

}  // namespace chute
