#include "chute/engine/particles.hpp"

#include <stdexcept>

#include "chute/engine/material.hpp"

namespace chute {

void Particles::resize(std::size_t count) {
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia}) {
    a->resize(count, 0.0);
  }
  image_x.resize(count, 0);
  n = count;
  if (n_frozen > n) n_frozen = n;
}

void Particles::add(double px, double py, double pz, double r, bool frozen) {
  if (frozen && n_frozen != n) throw std::logic_error("frozen grains must be added first");
  const std::size_t i = n;
  resize(n + 1);
  x[i] = px;
  y[i] = py;
  z[i] = pz;
  radius[i] = r;
  mass[i] = grain_mass(r);
  inv_mass[i] = 1.0 / mass[i];
  inv_inertia[i] = 1.0 / (0.4 * mass[i] * r * r);
  if (frozen) ++n_frozen;
}

}  // namespace chute
