#pragma once
// Small hand-built scenes for the engine tests.
#include <cmath>

#include "chute/engine/free_space.hpp"
#include "chute/engine/material.hpp"
#include "chute/engine/particles.hpp"
#include "chute/engine/simulation.hpp"

namespace chute::testing {

/// A job whose flow is declared steady by a loose test (one-unit windows, 30%) while it still
/// slows down after the spin-up, so that its result carries the drift warning (0.6 s). The
/// test of energy and outflow alone: with the bed watched it would wait.
inline constexpr const char* kDriftingSpec = R"({"geometry": {"W": 5, "Lx": 6, "N": 400}, "material": {"kn": 2e3},
    "protocol": {"t_start": 5, "theta": 30, "t_transient_max": 80, "t_sample": 10, "steady_window": 1,
                 "steady_tol": 0.3, "watch_bed": false},
    "numerics": {"threads": 1}})";

/// Free space (chute::free_space) for a material of one friction coefficient.
inline EngineParams free_space(double kn, double en, double mu, double dt, int threads = 1) {
  EngineParams p = chute::free_space(Material{kn, 2.0 / 7.0, en, mu, mu}, dt);
  p.threads = threads;
  return p;
}

inline double total_momentum(const Particles& p, int axis) {
  const auto& v = axis == 0 ? p.vx : axis == 1 ? p.vy : p.vz;
  double s = 0;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) s += p.mass[i] * v[i];
  return s;
}

/// Angular momentum about the origin, orbital plus spin, one component.
inline double total_angular_momentum(const Particles& p, int axis) {
  double s = 0;
  for (std::size_t i = p.n_frozen; i < p.n; ++i) {
    const Vec3 r{p.x[i], p.y[i], p.z[i]};
    const Vec3 v{p.vx[i], p.vy[i], p.vz[i]};
    const Vec3 l = p.mass[i] * cross(r, v) + (1.0 / p.inv_inertia[i]) * Vec3{p.wx[i], p.wy[i], p.wz[i]};
    s += axis == 0 ? l.x : axis == 1 ? l.y : l.z;
  }
  return s;
}

}  // namespace chute::testing
