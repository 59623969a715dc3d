// Run::export_state / import_state: the checkpoint boundary of the protocol driver.
#include "chute/run_state.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "chute/material.hpp"
#include "chute/measure/profiles.hpp"

namespace chute {

namespace {
// the fields a checkpoint keeps of the list, which NeighbourList and ContactState both name
template <class To, class From>
void copy_contacts(To& to, const From& from) {
  to.offset = from.offset;
  to.partner = from.partner;
  to.xi_x = from.xi_x;
  to.xi_y = from.xi_y;
  to.xi_z = from.xi_z;
  to.ref_x = from.ref_x;
  to.ref_y = from.ref_y;
  to.ref_z = from.ref_z;
  to.part_begin = from.part_begin;
  to.skin = from.skin;
  to.builds = from.builds;
}

void restore_contacts(NeighbourList& nl, const ContactState& c) {
  copy_contacts(nl, c);
  nl.index_partitions();
}
}  // namespace

RunState Run::export_state() const {
  if (ramping()) {
    throw std::logic_error("export_state: the run is inside the stiffness ramp begun by start_from");
  }
  RunState s;
  const Simulation& sim = *sim_;
  s.particles = sim.particles();
  copy_contacts(s.contacts, sim.neighbours());
  s.walls = sim.wall_history();
  s.time = sim.time();
  s.step = sim.step_count();
  s.gravity = sim.params().gravity;
  s.engine_dt = sim.params().dt;
  s.kn = sim.params().material.kn;
  s.threads = sim.params().threads;
  s.touching = sim.contacts();

  s.dt = dt_;
  s.phase = phase_;
  s.status = status_;
  s.phase_start_step = phase_start_step_;
  s.series = series_;
  s.steady_time = steady_time_;
  s.steps_run = steps_run_;
  s.wall_s = wall_s_;
  s.rng = rng_state_;
  s.sampler.name = "profiles";
  for (const auto& a : sampler_->state_arrays()) s.sampler.arrays.emplace_back(a.name, *a.data);
  for (const auto& c : sampler_->state_counters()) s.sampler.counters.emplace_back(c.name, *c.value);
  // in name order, the order a reader of the file lists them in
  std::sort(s.sampler.arrays.begin(), s.sampler.arrays.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  std::sort(s.sampler.counters.begin(), s.sampler.counters.end());
  return s;
}

void Run::import_state(const RunState& s) {
  Simulation& sim = *sim_;
  const std::size_t n = sim.particles().n;
  if (s.particles.n != n || s.particles.n_frozen != sim.particles().n_frozen) {
    throw std::invalid_argument("import_state: the state holds " + std::to_string(s.particles.n) +
                                " grains, this run's spec " + std::to_string(n));
  }
  if (s.contacts.part_begin.size() != static_cast<std::size_t>(s.threads) + 1) {
    throw std::invalid_argument("import_state: partitions do not match the thread count");
  }
  if (s.dt != dt_) {
    throw std::invalid_argument("import_state: the state's time step differs from the one this run's spec gives");
  }
  if (s.threads != sim.params().threads) sim.set_threads(s.threads);
  sim.particles() = s.particles;
  restore_contacts(sim.neighbours(), s.contacts);
  sim.wall_history() = s.walls;
  sim.set_clock(s.step, s.time);
  sim.set_gravity(s.gravity);
  sim.set_dt(s.engine_dt);
  sim.set_stiffness(s.kn);
  sim.set_contact_count(s.touching);

  phase_ = s.phase;
  status_ = s.status;
  phase_start_step_ = s.phase_start_step;
  series_ = s.series;
  steady_time_ = s.steady_time;
  steps_run_ = s.steps_run;
  wall_s_ = s.wall_s;
  rng_state_ = s.rng;

  // the profile sampler: every array and counter by name, then its own consistency check
  const auto& sa = s.sampler.arrays;
  const auto& sc = s.sampler.counters;
  const auto arrays = sampler_->state_arrays();
  const auto counters = sampler_->state_counters();
  if (sa.size() != arrays.size() || sc.size() != counters.size()) {
    throw std::invalid_argument("import_state: the sampler state has other arrays or counters than this sampler");
  }
  for (const auto& a : arrays) {
    const auto it = std::find_if(sa.begin(), sa.end(), [&](const auto& e) { return e.first == a.name; });
    if (it == sa.end()) throw std::invalid_argument("import_state: no sampler array " + a.name);
    *a.data = it->second;
  }
  for (const auto& c : counters) {
    const auto it = std::find_if(sc.begin(), sc.end(), [&](const auto& e) { return e.first == c.name; });
    if (it == sc.end()) throw std::invalid_argument("import_state: no sampler counter " + c.name);
    *c.value = it->second;
  }
  sampler_->restored();
}

void Run::start_from(const RunState& s, double ramp_time) {
  Simulation& sim = *sim_;
  const Particles& mine = sim.particles();
  auto refuse = [](const std::string& why) { throw std::invalid_argument("start_from: " + why); };
  if (sim.step_count() != 0 || series_.size() > 0) refuse("this run has already started");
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

  sim.particles() = s.particles;
  std::fill(sim.particles().image_x.begin(), sim.particles().image_x.end(), 0);  // outflow from t = 0
  NeighbourList& nl = sim.neighbours();
  restore_contacts(nl, s.contacts);
  if (s.contacts.skin != spec_.numerics.skin) {
    // the list covers the state's skin only: moving its reference positions away makes
    // the first step rebuild it with this spec's skin (the springs carry over as always)
    for (double& z : nl.ref_z) z += 1e3;
  }
  sim.wall_history() = s.walls;
  sim.set_clock(0, 0.0);
  sim.set_stiffness(s.kn);
  sim.set_contact_count(s.touching);
  ramp_kn0_ = s.kn;
  ramp_time_ = (s.kn != spec_.material.kn) ? ramp_time : 0.0;
  if (ramp_time_ == 0) sim.set_stiffness(spec_.material.kn);

  record_series();
  enter(Phase::transient);
}

void Run::clear_interrupt() {
  if (status_ == Status::interrupted) status_ = Status::running;
}

}  // namespace chute
