// Run::export_state / import_state: the checkpoint boundary of the protocol driver.
#include "chute/run_state.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "chute/measure/profiles.hpp"

namespace chute {

RunState Run::export_state() const {
  RunState s;
  const Simulation& sim = *sim_;
  s.particles = sim.particles();
  const NeighbourList& nl = sim.neighbours();
  s.contacts.offset = nl.offset;
  s.contacts.partner = nl.partner;
  s.contacts.xi_x = nl.xi_x;
  s.contacts.xi_y = nl.xi_y;
  s.contacts.xi_z = nl.xi_z;
  s.contacts.ref_x = nl.ref_x;
  s.contacts.ref_y = nl.ref_y;
  s.contacts.ref_z = nl.ref_z;
  s.contacts.part_begin = nl.part_begin;
  s.contacts.skin = nl.skin;
  s.contacts.builds = nl.builds;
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
  NeighbourList& nl = sim.neighbours();
  nl.offset = s.contacts.offset;
  nl.partner = s.contacts.partner;
  nl.xi_x = s.contacts.xi_x;
  nl.xi_y = s.contacts.xi_y;
  nl.xi_z = s.contacts.xi_z;
  nl.ref_x = s.contacts.ref_x;
  nl.ref_y = s.contacts.ref_y;
  nl.ref_z = s.contacts.ref_z;
  nl.part_begin = s.contacts.part_begin;
  nl.skin = s.contacts.skin;
  nl.builds = s.contacts.builds;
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

void Run::clear_interrupt() {
  if (status_ == Status::interrupted) status_ = Status::running;
}

}  // namespace chute
