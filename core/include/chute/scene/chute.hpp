#pragma once
// The paper's chute scene: a bumpy base of frozen grains on z = 0, and the
// mobile grains in a slightly dilute hexagonal packing above it, with random
// velocities uniform in +-sqrt(2 g R) per component.
#include <array>
#include <cstdint>

#include "chute/box.hpp"
#include "chute/particles.hpp"
#include "chute/simulation.hpp"
#include "chute/spec.hpp"
#include "chute/vec3.hpp"

namespace chute {

struct ChuteScene {
  Particles particles;
  Box box;
  std::array<std::uint64_t, 4> rng_state{};  ///< generator state after building
};

/// Builds the initial state of a validated spec, deterministically from its seed.
ChuteScene build_chute(const Spec& spec);

/// Gravity for an inclination theta [deg]: g = (sin theta, 0, -cos theta).
Vec3 gravity_for(double theta_deg);

/// The engine's parameters for a validated spec in `box`: its material, time step, skin and
/// (resolved) thread count, gravity at the spin-up angle theta_start.
EngineParams engine_params(const Spec& spec, const Box& box);

}  // namespace chute
