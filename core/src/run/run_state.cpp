// Run::export_state / import_state: the checkpoint boundary of the protocol driver.
#include "chute/run/run_state.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "chute/engine/material.hpp"
#include "chute/engine/simulation.hpp"
#include "chute/measure/profiles.hpp"

namespace chute {

ObserverState save_state(std::string name, Checkpointable& observer) {
  ObserverState s;
  s.name = std::move(name);
  for (const StateArray& a : observer.state_arrays()) s.arrays.emplace_back(a.name, *a.data);
  for (const StateInt& c : observer.state_counters()) s.counters.emplace_back(c.name, *c.value);
  // in name order, the order a reader of the file lists them in
  std::sort(s.arrays.begin(), s.arrays.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::sort(s.counters.begin(), s.counters.end());
  return s;
}

void load_state(const ObserverState& s, Checkpointable& observer) {
  const std::string where = "observer state '" + s.name + "': ";
  const auto arrays = observer.state_arrays();
  const auto counters = observer.state_counters();
  if (s.arrays.size() != arrays.size() || s.counters.size() != counters.size()) {
    throw std::invalid_argument(where + "holds " + std::to_string(s.arrays.size()) + " arrays and " +
                                std::to_string(s.counters.size()) + " counters, the observer " +
                                std::to_string(arrays.size()) + " and " + std::to_string(counters.size()));
  }
  for (const StateArray& a : arrays) {
    const auto it = std::find_if(s.arrays.begin(), s.arrays.end(), [&](const auto& e) { return e.first == a.name; });
    if (it == s.arrays.end()) throw std::invalid_argument(where + "no array " + a.name);
    *a.data = it->second;
  }
  for (const StateInt& c : counters) {
    const auto it = std::find_if(s.counters.begin(), s.counters.end(), [&](const auto& e) { return e.first == c.name; });
    if (it == s.counters.end()) throw std::invalid_argument(where + "no counter " + c.name);
    *c.value = it->second;
  }
  try {
    observer.restored();
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(where + e.what());
  }
}

RunState Run::export_state() const {
  if (ramping()) {
    throw std::logic_error("export_state: the run is inside the stiffness ramp begun by start_from");
  }
  RunState s;
  static_cast<EngineState&>(s) = sim_->export_state();
  s.dt = dt_;
  s.phase = phase_;
  s.status = status_;
  s.phase_start_step = phase_start_step_;
  s.steps_run = steps_run_;
  s.wall_s = wall_s_;
  s.rng = rng_state_;
  s.sampler = save_state("profiles", *sampler_);
  s.series = save_state("series", *series_);
  s.steady = save_state("steady", *steady_);
  return s;
}

void Run::import_state(const RunState& s) {
  if (s.dt != dt_) {
    throw std::invalid_argument("import_state: the state's time step differs from the one this run's spec gives");
  }
  try {
    sim_->restore(s);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("import_state: ") + e.what());
  }

  phase_ = s.phase;
  status_ = s.status;
  phase_start_step_ = s.phase_start_step;
  guard_.rearm();
  steps_run_ = s.steps_run;
  wall_s_ = s.wall_s;
  rng_state_ = s.rng;

  try {
    load_state(s.series, *series_);
    load_state(s.steady, *steady_);
    load_state(s.sampler, *sampler_);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("import_state: ") + e.what());
  }
}

void Run::start_from(const RunState& s, double ramp_time) {
  Simulation& sim = *sim_;
  const Particles& mine = sim.particles();
  auto refuse = [](const std::string& why) { throw std::invalid_argument("start_from: " + why); };
  if (sim.step_count() != 0 || !series_->points().empty()) refuse("this run has already started");
  if (s.particles.n != mine.n || s.particles.n_frozen != mine.n_frozen) {
    refuse("the state holds " + std::to_string(s.particles.n) + " grains (" + std::to_string(s.particles.n_frozen) +
           " in the base), this run's spec " + std::to_string(mine.n) + " (" + std::to_string(mine.n_frozen) + ")");
  }
  if (s.particles.radius != mine.radius) refuse("the grains' radii differ from this run's (another seed or polydispersity)");
  if (s.threads != sim.params().threads) refuse("the state was run with another thread count (partitions differ)");
  if (s.contacts.part_begin.size() != static_cast<std::size_t>(s.threads) + 1) refuse("partitions do not match the thread count");
  if (!(s.kn > 0)) refuse("the state's stiffness is not positive");
  if (!(ramp_time >= 0)) refuse("ramp_time must be >= 0");
  // the spec's time step must also be stable at the starting stiffness
  Spec at_start = spec_;
  at_start.material.kn = s.kn;
  const double ratio = dt_ / smallest_contact_duration(at_start);
  const double limit = 0.5 * verlet_stability_limit(spec_.material.en);
  if (ratio > limit) {
    refuse("this spec's time step is " + std::to_string(ratio) + " t_c at the state's k_n, above the safe " +
           std::to_string(limit) + ": ramp in two stages");
  }
  // sidewall gap and periodic length: positions mean nothing in another box
  const double extent_tol = 1e-12;
  bool box_ok = true;
  const double hw = sim.params().box.half_w, lx = sim.params().box.lx;
  for (std::size_t i = 0; i < s.particles.n && box_ok; ++i) {
    box_ok = s.particles.x[i] >= -extent_tol && s.particles.x[i] < lx + extent_tol &&
             std::fabs(s.particles.y[i]) <= hw + extent_tol;
  }
  if (!box_ok) refuse("the state's grains lie outside this spec's box (another W or Lx)");

  // the state's gravity, time step and stiffness give way to this spec's; a list built with
  // another skin is rebuilt at the first step (the springs carry over as always)
  EngineState start = s;
  start.gravity = sim.params().gravity;
  start.engine_dt = sim.params().dt;
  sim.restore(start);
  sim.restart_clock();  // the outflow, too, counts from t = 0
  ramp_kn0_ = s.kn;
  ramp_time_ = (s.kn != spec_.material.kn) ? ramp_time : 0.0;
  if (ramp_time_ == 0) sim.set_stiffness(spec_.material.kn);

  record_series();
  enter(Phase::transient);
}

}  // namespace chute
