#pragma once
// The contact law, written once over the lane type V (double, Lane2, Lane4: see lanes.hpp).
// The grain–grain pair loop (one, two or four contacts at a time), the sidewalls (one grain
// at a time) and the tests all call these functions.
//
// Normal: linear spring–dashpot, F_n = k_n delta - gamma_n v_n along n, where
//   delta = overlap [d], > 0 in contact; v_n = v_ij . n, n pointing from j (or the wall) to i;
//   the signed result can be slightly attractive at the end of a contact, as the model says.
// Tangential: spring with history and a Coulomb cap, F_t = -k_t xi (gamma_t = 0). The stored
//   spring is first turned into the current tangent plane (keeping its length), then
//   stretched by v_t dt; when |k_t xi| exceeds mu |F_n| it is shortened so that
//   |F_t| = mu |F_n| (sliding).
// Slip velocity at the contact point: v_t = v_ij - (v_ij . n) n - rot x n, where rot is
//   l_i w_i + l_j w_j with the lever arms from each centre to the contact point:
//   l = R - delta/2 between grains, l = R - delta for a grain on a wall (whose l_j w_j is 0).
//
// Branches are selects, every operation in one fixed order, so each lane gives the bits
// of the one-lane law.
#include "chute/contact/lanes.hpp"
#include "chute/engine/vec3.hpp"

namespace chute::contact {

/// The constants of the grain–grain law for one step.
struct PairLaw {
  double kn, kt, mu, two_zeta_sqrt_kn, dt;
};

inline namespace CHUTE_LANES_ISA {

template <class V>
struct Lanes3 {
  V x, y, z;
};

template <class V>
inline V normal_force(V kn, V gamma_n, V delta, V vn) {
  return kn * delta - gamma_n * vn;
}

/// v_ij - (v_ij . n) n - rot x n, with vn = v_ij . n.
template <class V>
inline Lanes3<V> slip_velocity(Lanes3<V> vij, Lanes3<V> n, V vn, Lanes3<V> rot) {
  return {(vij.x - vn * n.x) - (rot.y * n.z - rot.z * n.y), (vij.y - vn * n.y) - (rot.z * n.x - rot.x * n.z),
          (vij.z - vn * n.z) - (rot.x * n.y - rot.y * n.x)};
}

/// Advances the spring xi [d] over one step of length dt; returns the tangential force on i [mg].
template <class V>
inline Lanes3<V> tangential_force(Lanes3<V>& xi, Lanes3<V> n, Lanes3<V> vt, V kt, V mu, V fn_abs, V dt) {
  const V one = splat<V>(1.0), zero = splat<V>(0.0);
  V sx = xi.x, sy = xi.y, sz = xi.z;
  // turned into the tangent plane, keeping its length (x * 1 is x: a lane that keeps its
  // spring multiplies by one)
  const V along = sx * n.x + sy * n.y + sz * n.z;
  const V before = sx * sx + sy * sy + sz * sz;
  const V px = sx - along * n.x, py = sy - along * n.y, pz = sz - along * n.z;
  const V after = px * px + py * py + pz * pz;
  const V keep = lane_select(after > splat<V>(1e-300), lane_sqrt(before / after), one);
  const auto turned = along != zero;
  sx = lane_select(turned, px * keep, sx);
  sy = lane_select(turned, py * keep, sy);
  sz = lane_select(turned, pz * keep, sz);
  // stretch, then the Coulomb cap
  sx = sx + dt * vt.x;
  sy = sy + dt * vt.y;
  sz = sz + dt * vt.z;
  const V mkt = -kt;
  V ftx = mkt * sx, fty = mkt * sy, ftz = mkt * sz;
  const V cap = mu * fn_abs;
  const V ft2 = ftx * ftx + fty * fty + ftz * ftz;
  const V shrink = lane_select(ft2 > cap * cap, cap / lane_sqrt(ft2), one);
  xi = {sx * shrink, sy * shrink, sz * shrink};
  return {ftx * shrink, fty * shrink, ftz * shrink};
}

/// One grain–grain contact: separation d = r_i - r_j with |d|^2 = r2 < (ri + rj)^2, effective
/// mass, velocities, spring (advanced in place). Out: force on i (f), torques -ti on i and
/// -tj on j (l_i n x F_t and l_j n x F_t).
template <class V>
struct GrainContact {
  V dx, dy, dz, r2, ri, rj, meff;
  V vix, viy, viz, wix, wiy, wiz, vjx, vjy, vjz, wjx, wjy, wjz;
  V sx, sy, sz;
  V fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz;
};

template <class V>
inline void grain_contact(const PairLaw& law, GrainContact<V>& c) {
  const V one = splat<V>(1.0), half = splat<V>(0.5);
  const V r = lane_sqrt(c.r2);
  const V inv = one / r;
  const Lanes3<V> n{inv * c.dx, inv * c.dy, inv * c.dz};
  const V delta = (c.ri + c.rj) - r;
  const Lanes3<V> vij{c.vix - c.vjx, c.viy - c.vjy, c.viz - c.vjz};
  const V vn = vij.x * n.x + vij.y * n.y + vij.z * n.z;
  const V fn = normal_force(splat<V>(law.kn), splat<V>(law.two_zeta_sqrt_kn) * lane_sqrt(c.meff), delta, vn);
  const V li = c.ri - half * delta;
  const V lj = c.rj - half * delta;
  const Lanes3<V> rot{li * c.wix + lj * c.wjx, li * c.wiy + lj * c.wjy, li * c.wiz + lj * c.wjz};
  const Lanes3<V> vt = slip_velocity(vij, n, vn, rot);
  Lanes3<V> xi{c.sx, c.sy, c.sz};
  const Lanes3<V> ft = tangential_force(xi, n, vt, splat<V>(law.kt), splat<V>(law.mu), lane_abs(fn), splat<V>(law.dt));
  c.sx = xi.x; c.sy = xi.y; c.sz = xi.z;
  c.fx = fn * n.x + ft.x;
  c.fy = fn * n.y + ft.y;
  c.fz = fn * n.z + ft.z;
  const V cx = n.y * ft.z - n.z * ft.y, cy = n.z * ft.x - n.x * ft.z, cz = n.x * ft.y - n.y * ft.x;
  c.tix = li * cx; c.tiy = li * cy; c.tiz = li * cz;
  c.tjx = lj * cx; c.tjy = lj * cy; c.tjz = lj * cz;
}

// ---- one lane in Vec3 form (sidewalls, tests) ----

inline double normal_force(double kn, double gamma_n, double delta, double vn) {
  return normal_force<double>(kn, gamma_n, delta, vn);
}

/// rot = l_i w_i + l_j w_j (for a wall, l_i w_i).
inline Vec3 slip_velocity(Vec3 vij, Vec3 n, Vec3 rot) {
  const double vn = dot(vij, n);
  const Lanes3<double> v = slip_velocity<double>({vij.x, vij.y, vij.z}, {n.x, n.y, n.z}, vn, {rot.x, rot.y, rot.z});
  return {v.x, v.y, v.z};
}

inline Vec3 tangential_force(Vec3& xi, Vec3 n, Vec3 vt, double kt, double mu, double fn_abs, double dt) {
  Lanes3<double> s{xi.x, xi.y, xi.z};
  const Lanes3<double> f = tangential_force<double>(s, {n.x, n.y, n.z}, {vt.x, vt.y, vt.z}, kt, mu, fn_abs, dt);
  xi = {s.x, s.y, s.z};
  return {f.x, f.y, f.z};
}

}  // namespace CHUTE_LANES_ISA
}  // namespace chute::contact
