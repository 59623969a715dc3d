#pragma once
// Everything a Run holds that decides how it continues: the engine's state and the
// protocol driver's. Run::export_state and Run::import_state copy it out and in;
// chute/io/checkpoint.hpp writes it to a file and reads it back.
//
// Not state (rebuilt or recomputed before use): the neighbour list's cell grid and
// scratch, the per-partition force buffers, the largest displacement since the last
// build (recomputed by the next drift), the wall-clock progress cadence.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "chute/particles.hpp"
#include "chute/run.hpp"
#include "chute/simulation.hpp"
#include "chute/vec3.hpp"

namespace chute {

/// The grain–grain contact history and the neighbour list that orders it
/// (field meanings as in NeighbourList).
struct ContactState {
  std::vector<std::uint32_t> offset;         ///< n + 1 entries
  std::vector<std::uint32_t> partner;        ///< one per pair slot
  std::vector<double> xi_x, xi_y, xi_z;      ///< tangential spring per pair slot [d]
  GrainVector<double> ref_x, ref_y, ref_z;   ///< positions at the last build [d]
  std::vector<std::size_t> part_begin;       ///< threads + 1 entries
  double skin = 0;                           ///< [d]
  std::uint64_t builds = 0;                  ///< rebuilds since the start
};

/// An observer's state as plain copies: named arrays and named integer counters, each
/// in name order.
struct ObserverState {
  std::string name;
  std::vector<std::pair<std::string, std::vector<double>>> arrays;
  std::vector<std::pair<std::string, std::int64_t>> counters;
};

struct RunState {
  // engine
  Particles particles;       ///< including forces and torques (the next half kick uses them)
  ContactState contacts;
  WallHistory walls;         ///< per-grain springs with the two sidewalls [d]
  double time = 0;           ///< [sqrt(d/g)]
  std::uint64_t step = 0;
  Vec3 gravity{0, 0, -1};    ///< [g]
  double engine_dt = 0;      ///< the engine's time step [sqrt(d/g)]
  double kn = 0;             ///< the engine's normal stiffness [mg/d]
  int threads = 1;           ///< partitions (bit-identity needs the same count)
  std::size_t touching = 0;  ///< grain–grain contacts at the last force evaluation

  // protocol driver
  double dt = 0;             ///< the driver's time step, derived from the spec [sqrt(d/g)]
  Phase phase = Phase::spinup;
  Status status = Status::running;
  std::uint64_t phase_start_step = 0;
  std::vector<SeriesPoint> series;
  double steady_time = -1;   ///< [sqrt(d/g)], -1 while not steady
  std::uint64_t steps_run = 0;
  double wall_s = 0;         ///< wall-clock time spent executing so far [s]
  std::array<std::uint64_t, 4> rng{};  ///< random generator state after building the scene
  ObserverState sampler;     ///< the Run's profile sampler, named "profiles"
};

}  // namespace chute
