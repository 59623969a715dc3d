#pragma once
// The paper's chute scene: a bumpy base of frozen grains on z = 0, and the
// mobile grains in a slightly dilute hexagonal packing above it, with random
// velocities uniform in +-sqrt(2 g R) per component.
//
// Bases (geometry.base):
//  - "poured", the paper's: grains rained onto the floor z = 0 and glued where they touch it.
//    Each grain (diameter from the spec's distribution) falls vertically at a random (x, y);
//    one that meets a grain already on the floor rolls off it down to the floor, touching it,
//    and, if a second floor grain is in the way there, on into the pocket touching both; it
//    stays if nothing is in the way (else it is one of the grains that end up on top, which
//    are not glued and are dropped: the mobile grains come from the protocol's packing). Rain
//    stops after 2000 grains in a row found no place on the floor. The engine has no floor
//    plane, so a random monolayer still has holes a small grain could sink through; every
//    point where one could (the test below) gets a gap filler: a grain of the smallest
//    diameter on the floor there (fillers may overlap their glued neighbours, which never
//    interact). Deterministic from the seed (drawn from a stream of its own), and cached
//    per (W, Lx, polydispersity, seed) in the process.
//  - "lattice": a jittered triangular lattice of spacing d in x whose rows span the gap.
// Either leaves no hole: at every (x, y) at least r from the walls, a grain of the smallest
// radius r with its centre at z = 1/2 (the level of the base grains' centres, which a grain
// falling through must cross) overlaps a base grain.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "chute/engine/box.hpp"
#include "chute/engine/particles.hpp"
#include "chute/engine/simulation.hpp"
#include "chute/engine/vec3.hpp"
#include "chute/spec/spec.hpp"

namespace chute {

struct ChuteScene {
  Particles particles;
  Box box;
  std::array<std::uint64_t, 4> rng_state{};  ///< generator state after building
};

/// Builds the initial state of a validated spec, deterministically from its seed.
ChuteScene build_chute(const Spec& spec);

/// One grain of a poured base, resting on z = 0 (its centre at z = r).
struct BaseGrain {
  double x, y, r;  ///< [d]
};
struct PouredBase {
  std::vector<BaseGrain> grains;  ///< rained grains first, then the gap fillers
  std::int64_t rained = 0;        ///< grains that found a place on the floor
  std::int64_t fillers = 0;       ///< gap fillers added afterwards
  std::int64_t drops = 0;         ///< grains rained in all
};
/// The poured base of a geometry and seed (computed once per process, then cached).
std::shared_ptr<const PouredBase> poured_base(const GeometrySpec& g, std::uint64_t seed);
/// Pours a base without the cache (for measuring its cost).
PouredBase pour_base(const GeometrySpec& g, std::uint64_t seed);

/// Frozen grains of the base a validated spec builds (the lattice count, or the poured one).
std::int64_t base_grain_count(const Spec& spec);

/// Gravity for an inclination theta [deg]: g = (sin theta, 0, -cos theta).
Vec3 gravity_for(double theta_deg);

/// The engine's parameters for a validated spec in `box`: its material, time step, skin and
/// (resolved) thread count, gravity at the spin-up angle theta_start.
EngineParams engine_params(const Spec& spec, const Box& box);

}  // namespace chute
