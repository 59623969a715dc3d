#pragma once
// Particle store: structure of arrays, one plain array per property, each starting on a
// cache line.
//
// Units: lengths in mean diameters d, masses in mean-diameter grain masses m,
// time in sqrt(d/g). Indices [0, n_frozen) are the frozen base grains (they
// take part in contacts but are never integrated); [n_frozen, n) are mobile.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "chute/engine/aligned.hpp"

namespace chute {

/// Grain material density: a grain of diameter 1 has mass 1.
inline constexpr double kGrainDensity = 6.0 / 3.14159265358979323846;

struct Particles {
  std::size_t n = 0;
  std::size_t n_frozen = 0;

  GrainVector<double> x, y, z;        // centre [d]; x wrapped into [0, Lx)
  GrainVector<double> vx, vy, vz;     // velocity [sqrt(gd)]
  GrainVector<double> wx, wy, wz;     // angular velocity [sqrt(g/d)]
  GrainVector<double> fx, fy, fz;     // force [mg], without gravity
  GrainVector<double> tx, ty, tz;     // torque [mgd]
  GrainVector<double> radius;         // [d]
  GrainVector<double> mass;           // [m]
  GrainVector<double> inv_mass;       // [1/m]
  GrainVector<double> inv_inertia;    // 1 / (2/5 m R^2)
  std::vector<std::int32_t> image_x;  // net crossings of the periodic boundary (+ downstream)

  std::size_t mobile_begin() const { return n_frozen; }

  void resize(std::size_t count);

  /// Appends a grain of the given radius at rest; frozen grains must all be
  /// added before the first mobile grain.
  void add(double px, double py, double pz, double r, bool frozen);
};

}  // namespace chute
