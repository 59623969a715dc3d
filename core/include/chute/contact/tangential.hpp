#pragma once
// Tangential spring with history and Coulomb cap: F_t = -k_t xi (gamma_t = 0).
#include "chute/vec3.hpp"

namespace chute::contact {

/// Contact-point slip velocity v_t = v_ij - (v_ij.n) n - (R_i w_i + R_j w_j) x n.
/// `rot` is R_i w_i + R_j w_j (for a wall, R_i w_i).
inline Vec3 slip_velocity(Vec3 vij, Vec3 n, Vec3 rot) {
  return vij - dot(vij, n) * n - cross(rot, n);
}

/// Advances the spring xi [d] over one step of length dt and returns the
/// tangential force on i [mg].
///
/// The stored spring is first turned into the current tangent plane (projected,
/// keeping its length), then stretched by v_t dt; when |k_t xi| exceeds
/// mu |F_n| it is shortened so that |F_t| = mu |F_n| (sliding).
inline Vec3 tangential_force(Vec3& xi, Vec3 n, Vec3 vt, double kt, double mu, double fn_abs,
                             double dt) {
  const double along = dot(xi, n);
  if (along != 0.0) {
    const double before = norm2(xi);
    xi -= along * n;
    const double after = norm2(xi);
    if (after > 1e-300) xi *= std::sqrt(before / after);
  }
  xi += dt * vt;
  Vec3 ft = -kt * xi;
  const double cap = mu * fn_abs;
  const double ft2 = norm2(ft);
  if (ft2 > cap * cap) {
    const double s = cap / std::sqrt(ft2);
    xi *= s;
    ft *= s;
  }
  return ft;
}

}  // namespace chute::contact
