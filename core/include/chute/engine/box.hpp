#pragma once
// Simulation domain: periodic in x (optional), flat sidewalls at y = +-W/2 (optional),
// open in z.

namespace chute {

struct Box {
  bool periodic_x = true;
  double lx = 25.3;      ///< periodic length [d], > 2 (2 R_max + skin) when periodic
  bool walls = true;
  double half_w = 5.0;   ///< sidewalls at y = -half_w and y = +half_w [d]

  /// Minimal-image x separation.
  double wrap_dx(double dx) const {
    if (!periodic_x) return dx;
    const double h = 0.5 * lx;
    if (dx > h) return dx - lx;
    if (dx < -h) return dx + lx;
    return dx;
  }
};

}  // namespace chute
