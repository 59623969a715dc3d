#include "chute/run.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <nlohmann/json.hpp>

#include "chute/measure/profiles.hpp"
#include "chute/measure/results_json.hpp"
#include "chute/scene/chute.hpp"
#include "chute/spec_json.hpp"

namespace chute {

const char* to_string(Phase p) {
  switch (p) {
    case Phase::spinup: return "spinup";
    case Phase::transient: return "transient";
    case Phase::sampling: return "sampling";
    case Phase::done: return "done";
  }
  return "?";
}

const char* to_string(Status s) {
  switch (s) {
    case Status::running: return "running";
    case Status::steady: return "steady";
    case Status::jammed: return "jammed";
    case Status::not_steady: return "not_steady";
    case Status::capped: return "capped";
    case Status::interrupted: return "interrupted";
    case Status::failed: return "failed";
  }
  return "?";
}

std::optional<Phase> phase_from(std::string_view name) {
  for (Phase p : {Phase::spinup, Phase::transient, Phase::sampling, Phase::done}) {
    if (name == to_string(p)) return p;
  }
  return std::nullopt;
}

std::optional<Status> status_from(std::string_view name) {
  for (Status s : {Status::running, Status::steady, Status::jammed, Status::not_steady, Status::capped,
                   Status::interrupted, Status::failed}) {
    if (name == to_string(s)) return s;
  }
  return std::nullopt;
}

namespace {
constexpr double kUnstableOverlap = 0.5;  ///< deepest grain–grain overlap a run may reach [d]
constexpr double kSoftOverlap = 0.01;     ///< mean overlap above which volume fractions are biased [d]
// Energy guard: the kinetic energy is checked every kGuardTime of simulated time (at
// most every kGuardMaxSteps steps). Above kGuardFloor per grain it cannot physically
// double that fast (gravity raises ln KE by at most 2 g / v per unit time, 14 at the
// floor's speed 0.14 sqrt(gd), a factor 1.15 over kGuardTime); an unstable integration
// grows geometrically, by a fixed factor every step.
constexpr double kGuardTime = 0.01;       ///< [sqrt(d/g)]
constexpr std::uint64_t kGuardMaxSteps = 10;
constexpr double kGuardFloor = 1e-2;      ///< [mgd] per grain
constexpr double kGuardGrowth = 2.0;

// The steady test's comparison of a quantity over two stretches: a1 and a2 differ by at most
// tol times the larger magnitude, or by `floor`, the resolution below which no change counts.
bool within_tolerance(double a1, double a2, double tol, double floor) {
  return std::fabs(a2 - a1) <= std::max(tol * std::max(std::fabs(a1), std::fabs(a2)), floor);
}
}  // namespace

Run::Run(Spec spec) : spec_(std::move(spec)), dt_(time_step(spec_)) {
  validate(spec_);
  ChuteScene scene = build_chute(spec_);
  rng_state_ = scene.rng_state;
  sim_ = std::make_unique<Simulation>(std::move(scene.particles), engine_params(spec_, scene.box));
  sampler_ = std::make_unique<measure::ProfileSampler>(measure::sampler_config(spec_));
  observers_.push_back(sampler_.get());
  // diagnostics every 0.5 time units (at least every step)
  diag_steps_ = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(0.5 / dt_)));
  guard_steps_ = std::clamp<std::uint64_t>(static_cast<std::uint64_t>(kGuardTime / dt_), 1, kGuardMaxSteps);
  const auto& pr = spec_.protocol;
  const double t_total = pr.t_start + pr.t_transient_max + pr.t_sample;
  series_.reserve(static_cast<std::size_t>(t_total / diag_interval()) + 16);
}

Run::~Run() = default;


// Runs every guard interval: non-finite or geometrically growing kinetic energy fails
// the run within a few steps of the blow-up, with the cause, the step, the deepest pair
// and a time step to try.
bool Run::energy_guard() {
  const double mobile = static_cast<double>(sim_->particles().n - sim_->particles().n_frozen);
  const double ke = sim_->kinetic_energy() / mobile;
  const double before = guard_ke_;
  guard_ke_ = ke;
  const bool blown = !std::isfinite(ke);
  const bool growing = before > 0 && ke > kGuardFloor && ke > kGuardGrowth * before;
  if (!blown && !growing) return true;
  const Simulation::OverlapStats ov = sim_->overlaps();
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "%s at t = %.4f (step %llu): the integration is unstable; deepest pair: grains %zu and %zu, overlap "
                "%.3g d; try numerics.dt_over_tc <= %.3g",
                blown ? "kinetic energy is not finite" : "kinetic energy per grain more than doubled within 0.01 time units",
                sim_->time(), static_cast<unsigned long long>(sim_->step_count()), ov.i, ov.j, ov.max,
                0.5 * spec_.numerics.dt_over_tc);
  diagnostic_ = buf;
  if (growing) {
    std::snprintf(buf, sizeof buf, " (%.3g -> %.3g mgd per grain)", before, ke);
    diagnostic_ += buf;
  }
  return false;
}

// A state that cannot be right: non-finite energy, or a grain below the base or outside
// the sidewalls (by more than half a radius). Sets the diagnostic and returns false.
bool Run::health_check() {
  const Particles& p = sim_->particles();
  char buf[256];
  if (!std::isfinite(series_.back().ke_per_grain)) {
    std::snprintf(buf, sizeof buf, "kinetic energy is not finite at t = %.4f (step %llu): the integration blew up",
                  sim_->time(), static_cast<unsigned long long>(sim_->step_count()));
    diagnostic_ = buf;
    return false;
  }
  // an overlap this deep is no granular contact: the springs are far too soft for the
  // load, or the integration has gone unstable
  const Simulation::OverlapStats ov = sim_->overlaps();
  if (ov.max > kUnstableOverlap) {
    std::snprintf(buf, sizeof buf,
                  "grains %zu and %zu overlap by %.3g d (more than %.2g d) at t = %.4f (step %llu): unstable or far "
                  "too soft; try numerics.dt_over_tc <= %.3g or a larger material.kn",
                  ov.i, ov.j, ov.max, kUnstableOverlap, sim_->time(),
                  static_cast<unsigned long long>(sim_->step_count()), 0.5 * spec_.numerics.dt_over_tc);
    diagnostic_ = buf;
    return false;
  }
  const double hw = sim_->params().box.half_w;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    const bool below = p.z[i] < 0.0;
    const bool outside = sim_->params().box.walls && std::fabs(p.y[i]) > hw - 0.5 * p.radius[i];
    if (below || outside) {
      std::snprintf(buf, sizeof buf, "grain %zu %s at t = %.4f (x %.3f, y %.3f, z %.3f)", i,
                    below ? "fell through the base" : "left the gap between the sidewalls", sim_->time(),
                    p.x[i], p.y[i], p.z[i]);
      diagnostic_ = buf;
      return false;
    }
  }
  return true;
}

void Run::enter(Phase p) {
  phase_ = p;
  phase_start_step_ = sim_->step_count();
  if (p == Phase::transient) sim_->set_gravity(gravity_for(spec_.protocol.theta));
  for (auto* o : observers_) o->on_phase(p, *sim_);
}

void Run::record_series() {
  const double mobile = static_cast<double>(sim_->particles().n - sim_->particles().n_frozen);
  SeriesPoint pt{sim_->time(), sim_->kinetic_energy() / mobile, sim_->outflow_mass(),
                 2.0 * static_cast<double>(sim_->contacts()) / static_cast<double>(sim_->particles().n)};
  series_.push_back(pt);
  for (auto* o : observers_) o->on_series(pt);
}

// Steady: over the last two windows of length w, the mean kinetic energy and the
// outflowing mass each change by less than steady_tol (the outflow with a floor of
// two grain masses, the resolution of the crossing count). Jammed: kinetic energy
// per grain below jam_ke.
bool Run::transient_decision() {
  const auto& pr = spec_.protocol;
  const SeriesPoint& last = series_.back();
  const double t_in = sim_->time() - phase_start_step_ * dt_;
  if (last.ke_per_grain < pr.jam_ke) {
    status_ = Status::jammed;
    return true;
  }
  const std::size_t per_window = static_cast<std::size_t>(std::llround(pr.steady_window / diag_interval()));
  const std::uint64_t steps_in = sim_->step_count() - phase_start_step_;
  const std::size_t points_in = static_cast<std::size_t>(steps_in / diag_steps_);
  if (per_window >= 1 && points_in >= 2 * per_window && series_.size() > 2 * per_window) {
    const std::size_t end = series_.size();
    double m1 = 0, m2 = 0;
    for (std::size_t k = end - 2 * per_window; k < end - per_window; ++k) m1 += series_[k].ke_per_grain;
    for (std::size_t k = end - per_window; k < end; ++k) m2 += series_[k].ke_per_grain;
    m1 /= per_window;
    m2 /= per_window;
    const double q1 = series_[end - per_window - 1].outflow - series_[end - 2 * per_window - 1].outflow;
    const double q2 = series_[end - 1].outflow - series_[end - per_window - 1].outflow;
    if (within_tolerance(m1, m2, pr.steady_tol, 0.0) && within_tolerance(q1, q2, pr.steady_tol, 2.0)) {
      steady_time_ = sim_->time();
      return true;
    }
  }
  if (t_in >= pr.t_transient_max - 0.5 * dt_) {
    status_ = Status::not_steady;
    return true;
  }
  return false;
}

// The sampling period put to the test the transient passed, on its two halves: the
// mean kinetic energy per grain and the outflow rate must each change by less than
// steady_tol (with floors of jam_ke and of two grain masses over a half). A flow declared
// steady while it still drifts slowly fails it, and its block uncertainties, which measure
// the scatter about the period's mean, do not include the drift.
std::string Run::sampling_drift() const {
  if (steady_time_ < 0) return {};
  const auto& pr = spec_.protocol;
  std::size_t first = 0;
  while (first < series_.size() && series_[first].t < steady_time_ - 0.5 * dt_) ++first;
  const std::size_t end = series_.size();
  if (end < first + 5) return {};  // too short to split into halves of two points or more
  const std::size_t mid = first + (end - first) / 2;
  double m1 = 0, m2 = 0;
  for (std::size_t k = first; k < mid; ++k) m1 += series_[k].ke_per_grain;
  for (std::size_t k = mid; k < end; ++k) m2 += series_[k].ke_per_grain;
  m1 /= static_cast<double>(mid - first);
  m2 /= static_cast<double>(end - mid);
  const double t1 = series_[mid].t - series_[first].t, t2 = series_[end - 1].t - series_[mid].t;
  const double q1 = (series_[mid].outflow - series_[first].outflow) / t1;
  const double q2 = (series_[end - 1].outflow - series_[mid].outflow) / t2;
  if (within_tolerance(m1, m2, pr.steady_tol, pr.jam_ke) &&
      within_tolerance(q1, q2, pr.steady_tol, 2.0 / std::min(t1, t2))) {
    return {};
  }
  char w[400];
  std::snprintf(w, sizeof w,
                "the flow drifted during sampling: between the halves of the period from t = %.4g the kinetic "
                "energy per grain went from %.4g to %.4g mgd and the outflow rate from %.4g to %.4g grain masses "
                "per unit time, more than steady_tol = %.3g; the uncertainties do not include this drift (a longer "
                "steady_window or a smaller steady_tol waits for a steadier flow)",
                series_[first].t, m1, m2, q1, q2, pr.steady_tol);
  return w;
}

std::vector<std::string> Run::warnings() const { return warnings_for(sim_->overlaps()); }

std::vector<std::string> Run::warnings_for(const Simulation::OverlapStats& ov) const {
  std::vector<std::string> out;
  if (ov.mean > kSoftOverlap) {
    char w[256];
    std::snprintf(w, sizeof w,
                  "mean overlap %.3g d exceeds %.2g d: k_n = %.3g is too soft for this confining pressure, so volume "
                  "fractions are biased high",
                  ov.mean, kSoftOverlap, spec_.material.kn);
    out.push_back(w);
  }
  if (std::string drift = sampling_drift(); !drift.empty()) out.push_back(std::move(drift));
  return out;
}

Progress Run::progress(double steps_per_s) const {
  const auto& pr = spec_.protocol;
  Progress p{};
  p.phase = phase_;
  p.t = sim_->time();
  p.step = sim_->step_count();
  const double t_phase0 = phase_start_step_ * dt_;
  switch (phase_) {
    case Phase::spinup: p.t_target = pr.t_start + pr.t_transient_max + pr.t_sample; break;
    case Phase::transient: p.t_target = t_phase0 + pr.t_transient_max + pr.t_sample; break;
    case Phase::sampling: p.t_target = t_phase0 + pr.t_sample; break;
    case Phase::done: p.t_target = p.t; break;
  }
  if (spec_.numerics.max_steps) {
    p.t_target = std::min(p.t_target, static_cast<double>(*spec_.numerics.max_steps) * dt_);
  }
  p.fraction = p.t_target > 0 ? std::clamp(p.t / p.t_target, 0.0, 1.0) : 1.0;
  p.steps_per_s = steps_per_s;
  p.eta_s = steps_per_s > 0 ? (p.t_target - p.t) / dt_ / steps_per_s : -1;
  if (!series_.empty()) {
    p.ke_per_grain = series_.back().ke_per_grain;
    const std::size_t back = std::min<std::size_t>(series_.size() - 1, 20);
    const auto& a = series_[series_.size() - 1 - back];
    const auto& b = series_.back();
    const double span = b.t - a.t;
    p.q_star = span > 0 ? (b.outflow - a.outflow) / (span * spec_.geometry.W * kGrainDensity) : 0.0;
  }
  return p;
}

// Steps from now up to the next boundary at which something may happen: a guard check, a
// diagnostic point, a sample, the end of the spin-up or of sampling, the cap, a boundary an
// observer asked for, and at most 64 steps (the stop flag and the wall clock are looked at
// in between); one step at a time while the stiffness ramps. The stretch runs in one call
// (one team of threads); how the steps are cut never changes their bits.
std::uint64_t Run::stretch(std::uint64_t cap, std::uint64_t every) const {
  const auto& pr = spec_.protocol;
  auto steps_for = [&](double t) { return static_cast<std::uint64_t>(std::llround(t / dt_)); };
  const std::uint64_t now = sim_->step_count();
  std::uint64_t chunk = ramp_time_ > 0 ? 1 : 64 - (steps_run_ & 63);
  chunk = std::min({chunk, guard_steps_ - now % guard_steps_, diag_steps_ - now % diag_steps_, cap - now});
  if (phase_ == Phase::spinup) chunk = std::min(chunk, phase_start_step_ + steps_for(pr.t_start) - now);
  if (phase_ == Phase::sampling) {
    chunk = std::min({chunk, every - (now - phase_start_step_) % every, phase_start_step_ + steps_for(pr.t_sample) - now});
  }
  for (const auto* o : observers_) {
    const std::uint64_t at = o->next_boundary(now);
    if (at > now) chunk = std::min(chunk, at - now);
  }
  return chunk;
}

// What the protocol does at the end of a stretch: the energy guard, the diagnostic point
// with the health check and the transient's decision, the sample. False: the run ends here
// (status_ says why).
bool Run::after_steps(std::uint64_t every) {
  const std::uint64_t in_phase = sim_->step_count() - phase_start_step_;
  if (sim_->step_count() % guard_steps_ == 0 && !energy_guard()) {
    record_series();
    status_ = Status::failed;
    return false;
  }
  if (sim_->step_count() % diag_steps_ == 0) {
    record_series();
    if (!health_check()) {
      status_ = Status::failed;
      return false;
    }
    if (phase_ == Phase::transient && transient_decision()) {
      if (status_ != Status::running) {
        enter(Phase::done);
        return false;
      }
      enter(Phase::sampling);
    }
  }
  if (phase_ == Phase::sampling && in_phase % every == 0) {
    for (auto* o : observers_) o->on_sample(*sim_);
  }
  return true;
}

// The phases, one stretch of steps at a time. Each pass of the loop begins at a step
// boundary where the state is whole: the phase changes due there are made, then the
// observers' on_boundary is called (a checkpoint taken there continues bit for bit), then
// the stop flag is looked at.
Status Run::execute(const std::atomic<bool>* stop) {
  using clock = std::chrono::steady_clock;
  const auto& pr = spec_.protocol;
  const auto t0 = clock::now();
  auto last_report = t0;
  std::uint64_t steps_at_report = sim_->step_count();
  const std::uint64_t cap = spec_.numerics.max_steps.value_or(UINT64_MAX);
  auto steps_for = [&](double t) { return static_cast<std::uint64_t>(std::llround(t / dt_)); };
  const std::uint64_t every = static_cast<std::uint64_t>(spec_.sampling.every);

  if (status_ == Status::interrupted) status_ = Status::running;
  if (sim_->step_count() == 0 && series_.empty()) {
    record_series();
    enter(Phase::spinup);
  }
  while (phase_ != Phase::done) {
    if (phase_ == Phase::spinup && sim_->step_count() - phase_start_step_ >= steps_for(pr.t_start)) {
      enter(Phase::transient);
      continue;
    }
    if (phase_ == Phase::sampling && sim_->step_count() - phase_start_step_ >= steps_for(pr.t_sample)) {
      status_ = Status::steady;
      enter(Phase::done);
      break;
    }
    if (sim_->step_count() >= cap) {
      status_ = Status::capped;
      break;
    }
    for (auto* o : observers_) o->on_boundary(*sim_);
    if (stop && stop->load(std::memory_order_relaxed)) {
      status_ = Status::interrupted;
      break;
    }
    if (ramp_time_ > 0) {
      const double s = sim_->time() / ramp_time_;
      if (s < 1.0) {
        sim_->set_stiffness(ramp_kn0_ * std::pow(spec_.material.kn / ramp_kn0_, s));
      } else {
        sim_->set_stiffness(spec_.material.kn);
        ramp_time_ = 0;
      }
    }
    const std::uint64_t chunk = stretch(cap, every);
    sim_->run(chunk);
    steps_run_ += chunk;
    if (!after_steps(every)) break;
    if ((steps_run_ & 63) == 0) {
      const auto now = clock::now();
      const double since = std::chrono::duration<double>(now - last_report).count();
      if (since >= progress_interval_s_) {
        const double rate = (sim_->step_count() - steps_at_report) / since;
        const Progress pg = progress(rate);
        for (auto* o : observers_) o->on_progress(pg);
        last_report = now;
        steps_at_report = sim_->step_count();
      }
    }
  }
  wall_s_ += std::chrono::duration<double>(clock::now() - t0).count();
  for (auto* o : observers_) o->on_end(status_, *sim_);
  return status_;
}

nlohmann::json Run::result() const {
  using nlohmann::json;
  json j;
  j["spec"] = to_json_value(spec_);
  j["status"] = to_string(status_);
  j["phase"] = to_string(phase_);
  const Particles& p = sim_->particles();
  j["scene"] = {{"n_mobile", p.n - p.n_frozen}, {"n_base", p.n_frozen},
                {"dt", dt_}, {"t_c", smallest_contact_duration(spec_)}};
  j["time"] = sim_->time();
  j["steps"] = sim_->step_count();
  j["steady_at"] = steady_time_ >= 0 ? json(steady_time_) : json(nullptr);
  j["diagnostic"] = diagnostic_.empty() ? json(nullptr) : json(diagnostic_);
  const Simulation::OverlapStats ov = sim_->overlaps();
  j["overlap"] = {{"mean", ov.mean}, {"max", ov.max}, {"contacts", ov.contacts}};
  j["warnings"] = warnings_for(ov);
  json t = json::array(), ke = json::array(), out = json::array(), nc = json::array();
  for (const auto& s : series_) {
    t.push_back(s.t);
    ke.push_back(s.ke_per_grain);
    out.push_back(s.outflow);
    nc.push_back(s.contacts_per_grain);
  }
  j["series"] = {{"t", t}, {"ke_per_grain", ke}, {"outflow_mass", out}, {"contacts_per_grain", nc}};
  const double particle_steps = static_cast<double>(steps_run_) * static_cast<double>(p.n);
  j["performance"] = {{"steps", steps_run_},
                      {"wall_s", wall_s_},
                      {"particle_steps_per_s", wall_s_ > 0 ? particle_steps / wall_s_ : 0.0},
                      {"threads", sim_->params().threads},
                      {"lanes", sim_->lanes()},
                      {"neighbour_builds", sim_->neighbours().builds}};
  const bool provisional = status_ != Status::steady;
  j.update(measure::profiles_json_value(*sampler_, spec_, provisional));
  return j;
}

}  // namespace chute
