#pragma once
// Engine parameters for grains in free space: no sidewalls, no periodic boundary, no gravity
// (binary collisions in the tests and the speed–accuracy benchmark).
#include "chute/engine/material.hpp"
#include "chute/engine/simulation.hpp"

namespace chute {

inline EngineParams free_space(const Material& material, double dt) {
  EngineParams p;
  p.material = material;
  p.box.periodic_x = false;
  p.box.walls = false;
  p.gravity = {0, 0, 0};
  p.dt = dt;
  return p;
}

}  // namespace chute
