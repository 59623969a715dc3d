#include "chute/run/run_observers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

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
  // the mean of the finite points of [from, to), NaN when there is none
  const auto finite_mean = [&](std::size_t from, std::size_t to) {
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t k = from; k < to; ++k) {
      const double v = series[k].*q.value;
      if (std::isfinite(v)) {
        sum += v;
        ++n;
      }
    }
    return n > 0 ? sum / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN();
  };
  switch (q.measure) {
    case Measure::mean:
      c.first = finite_mean(end - 2 * w, end - w);
      c.second = finite_mean(end - w, end);
      if (std::isnan(c.first) || std::isnan(c.second)) {
        c.measured = false;
        c.within = true;
        return c;
      }
      break;
    case Measure::change:
      c.first = series[end - w - 1].*q.value - series[end - 2 * w - 1].*q.value;
      c.second = series[end - 1].*q.value - series[end - w - 1].*q.value;
      break;
  }
  c.within = within_tolerance(c.first, c.second, q.tol >= 0 ? q.tol : tol, q.floor);  // false with a NaN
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

std::vector<Quantity> bed_quantities(const ProtocolSpec& pr) {
  return {{"z0", &SeriesPoint::z0, Measure::mean, pr.bed_z0_tol, 0.0},
          {"nu_creep", &SeriesPoint::nu_creep, Measure::mean, pr.bed_nu_tol, 0.0}};
}

double last_drift(std::span<const SeriesPoint> series, std::span<const Quantity> quantities, std::size_t per_window,
                  double t_from, double t_to, double tol) {
  for (std::size_t end = series.size(); end > 0; --end) {
    const std::span<const SeriesPoint> upto = series.first(end);
    const double t = upto.back().t;
    if (t > t_to) continue;
    if (t < t_from || !has_two_windows(upto, per_window)) break;
    for (const Quantity& q : quantities) {
      if (!compare_windows(upto, q, per_window, tol).within) return t;
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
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

void EnergyGuard::check(const Simulation& sim, RunControl& run) {
  const double ke = ke_per_mobile_grain(sim);
  const double before = last_ke_;
  last_ke_ = ke;
  const bool blown = !std::isfinite(ke);
  const bool growing = before > 0 && ke > kGuardFloor && ke > kGuardGrowth * before;
  if (!blown && !growing) return;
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
  run.finish(Status::failed, std::move(why));
}

// ---- diagnostic series ---------------------------------------------------------------

DiagnosticSeries::DiagnosticSeries(double dt, double t_total, std::optional<measure::BedProbe> bed)
    : dt_(dt),
      every_(std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(0.5 / dt)))),
      capacity_(static_cast<std::size_t>(t_total / (static_cast<double>(every_) * dt)) + 16),
      bed_(std::move(bed)) {
  points_.reserve(capacity_);
}

std::vector<StateArray> DiagnosticSeries::state_arrays() {
  const std::size_t m = points_.size();
  for (std::vector<double>* c : {&t_, &ke_, &out_, &nc_, &z0_, &nu_}) c->resize(m);
  for (std::size_t k = 0; k < m; ++k) {
    const SeriesPoint& p = points_[k];
    t_[k] = p.t;
    ke_[k] = p.ke_per_grain;
    out_[k] = p.outflow;
    nc_[k] = p.contacts_per_grain;
    z0_[k] = std::isfinite(p.z0) ? p.z0 : -1.0;  // -1: not measured
    nu_[k] = std::isfinite(p.nu_creep) ? p.nu_creep : -1.0;
  }
  std::vector<StateArray> a = {{"t", &t_}, {"ke_per_grain", &ke_}, {"outflow_mass", &out_}, {"contacts_per_grain", &nc_}};
  if (bed_) {
    a.push_back({"z0", &z0_});
    a.push_back({"nu_creep", &nu_});
  }
  return a;
}

void DiagnosticSeries::restored() {
  const std::size_t m = t_.size();
  for (const std::vector<double>* c : {&ke_, &out_, &nc_}) {
    if (c->size() != m) throw std::runtime_error("the series' columns have different lengths");
  }
  if (bed_ && (z0_.size() != m || nu_.size() != m)) throw std::runtime_error("the bed's columns differ in length from t");
  points_.clear();
  points_.reserve(std::max(capacity_, m));
  for (std::size_t k = 0; k < m; ++k) {
    SeriesPoint p{t_[k], ke_[k], out_[k], nc_[k]};
    if (bed_) {
      p.z0 = z0_[k] >= 0 ? z0_[k] : std::numeric_limits<double>::quiet_NaN();
      p.nu_creep = nu_[k] >= 0 ? nu_[k] : std::numeric_limits<double>::quiet_NaN();
    }
    points_.push_back(p);
  }
}

const SeriesPoint& DiagnosticSeries::record(const Simulation& sim) {
  points_.push_back(SeriesPoint{sim.time(), ke_per_mobile_grain(sim), sim.outflow_mass(),
                                2.0 * static_cast<double>(sim.contacts()) / static_cast<double>(sim.particles().n)});
  if (bed_) {
    const measure::BedMeasure m = bed_->measure(sim.particles());
    points_.back().z0 = m.z0;
    points_.back().nu_creep = m.nu_creep;
  }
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
      per_window_(static_cast<std::size_t>(std::llround(protocol.steady_window / series.interval()))) {
  if (protocol.watch_bed) {
    for (const steady::Quantity& q : steady::bed_quantities(protocol)) quantities_.push_back(q);
  }
}

void SteadyStateDetector::on_phase(Phase p, const Simulation& sim) {
  if (p == Phase::transient) start_step_ = sim.step_count();
}

std::vector<StateArray> SteadyStateDetector::state_arrays() {
  time_state_.assign(1, steady_time_);
  return {{"steady_time", &time_state_}};
}

std::vector<StateInt> SteadyStateDetector::state_counters() {
  start_state_ = static_cast<std::int64_t>(start_step_);
  return {{"transient_start", &start_state_}};
}

void SteadyStateDetector::restored() {
  if (time_state_.size() != 1) throw std::runtime_error("steady_time must hold one value");
  if (start_state_ < 0) throw std::runtime_error("transient_start is negative");
  steady_time_ = time_state_[0];
  start_step_ = static_cast<std::uint64_t>(start_state_);
}

void SteadyStateDetector::decide(const Simulation& sim, RunControl& run) {
  const double t_in = sim.time() - start_step_ * dt_;
  const std::size_t points_in = static_cast<std::size_t>((sim.step_count() - start_step_) / series_.every());
  const Status v = steady::verdict(series_.points(), quantities_, per_window_, points_in, t_in, pr_, dt_);
  if (v == Status::steady) {
    steady_time_ = sim.time();
    run.begin_sampling();
  } else if (v != Status::running) {
    run.finish(v);
  }
}

}  // namespace chute
