#pragma once
// Everything a Run holds that decides how it continues: the engine's state (EngineState,
// chute/engine/simulation.hpp) and the protocol driver's. Run::export_state and Run::import_state
// copy it out and in; chute/io/checkpoint.hpp writes it to a file and reads it back.
// Not state: the wall-clock progress cadence.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "chute/engine/particles.hpp"
#include "chute/engine/simulation.hpp"
#include "chute/engine/vec3.hpp"
#include "chute/run/run.hpp"

namespace chute {

/// The engine's state (Simulation::export_state) and the protocol driver's.
struct RunState : EngineState {
  // protocol driver
  double dt = 0;             ///< the driver's time step, derived from the spec [sqrt(d/g)]
  Phase phase = Phase::spinup;
  Status status = Status::running;
  std::uint64_t phase_start_step = 0;
  std::uint64_t steps_run = 0;
  double wall_s = 0;         ///< wall-clock time spent executing so far [s]
  std::array<std::uint64_t, 4> rng{};  ///< random generator state after building the scene
  ObserverState sampler;     ///< the Run's profile sampler, named "profiles"
  ObserverState series;      ///< the diagnostic series, named "series" (DiagnosticSeries)
  ObserverState steady;      ///< the steady-state detector, named "steady"
};

}  // namespace chute
