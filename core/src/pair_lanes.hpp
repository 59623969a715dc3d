#pragma once
// Internal to chute_core: the step's arithmetic in lane form (the grain–grain contact law,
// the opening kick and drift), shared by simulation.cpp (one and two lanes) and
// pair_lanes_avx2.cpp (four lanes, compiled for AVX2 and chosen at run time), with the
// four-lane kernels' interface. Everything with code is in an unnamed namespace, so that each
// translation unit keeps its own copy compiled for its own instruction set.
#include <cmath>
#include <cstddef>
#include <cstdint>

// the pair loop runs two contacts at a time where SSE2 is there (every x86-64), four where
// the CPU has AVX2
#if defined(__SSE2__) && !defined(CHUTE_SCALAR_PAIRS)
#define CHUTE_PAIR_LANES 1
#include <emmintrin.h>
#else
#define CHUTE_PAIR_LANES 0
#endif
#if defined(__AVX2__)
#include <immintrin.h>
#endif
#if CHUTE_PAIR_LANES && defined(__x86_64__)
#define CHUTE_PAIR_LANES_AVX2 1
#else
#define CHUTE_PAIR_LANES_AVX2 0
#endif

namespace chute::detail {

struct PairLaw {
  double kn, kt, mu, two_zeta_sqrt_kn, dt;
};

// Touching pairs of one stretch of the list, gathered before the contact law runs on them
// two or four at a time; spare entries pad the count to a multiple of four.
constexpr std::size_t kBatch = 256;
constexpr std::size_t kBatchRoom = kBatch + 4;  // a multiple of 4: every row of `out` stays 32-byte aligned
struct Batch {
  alignas(32) double dx[kBatchRoom], dy[kBatchRoom], dz[kBatchRoom], r2[kBatchRoom];
  alignas(32) double ri[kBatchRoom], rj[kBatchRoom];
  alignas(32) double out[9][kBatchRoom];
  std::uint32_t k[kBatchRoom], i[kBatchRoom], j[kBatchRoom];
};

// The particle arrays the opening kick and drift read and write, as raw pointers (stores
// through vector types may alias anything), and the packed copies it refreshes: 4 doubles
// per grain (x, y, z, r) and 8 (v, w, mass, unused).
struct GrainArrays {
  double *x, *y, *z, *vx, *vy, *vz, *wx, *wy, *wz;
  const double *fx, *fy, *fz, *tx, *ty, *tz, *inv_mass, *inv_inertia, *radius, *mass, *ref_x, *ref_y, *ref_z;
  double *pos, *motion;
};
struct DriftStep {
  double h, dt, gx, gy, gz, lx;
  bool periodic;
};

// What finishing a grain whose pair loads are summed reads and writes: sidewall springs (to
// see that there are none), closing half kick, stored force and torque.
struct FinishArrays {
  const double *y, *radius, *inv_mass, *inv_inertia;
  double *vx, *vy, *vz, *wx, *wy, *wz, *fx, *fy, *fz, *tx, *ty, *tz;
  const double *lo_x, *lo_y, *lo_z, *hi_x, *hi_y, *hi_z;
  double* load;                 // 8 doubles per grain: force, torque, two unused
  const std::uint8_t* shared;   // grains to leave to the summing after the barrier
  std::size_t nf;
  double hw, h, gx, gy, gz;
  bool walls, kick;
};

#if CHUTE_PAIR_LANES_AVX2
/// Whether this CPU runs contact_law_avx2, kick_drift_avx2 and finish_groups_avx2.
bool have_avx2();
/// Finishes grains [from, from + 4 groups) four at a time: force and torque from `load`
/// (which is reset), closing half kick, stored force and torque, lane for lane the
/// arithmetic of the one-grain finish. A group with a base grain, a shared grain, or a grain
/// that touches a sidewall or still holds a wall spring is left as it is and its first grain
/// written to `fallback`; returns how many were.
std::size_t finish_groups_avx2(const FinishArrays& a, std::size_t from, std::size_t groups, std::uint32_t* fallback);
/// Opening half kick and drift of grains [begin, begin + 4 groups), four at a time, lane for
/// lane the arithmetic of Simulation::kick_drift_one. A group in which a grain crosses the
/// periodic boundary is left as it is and its first grain written to `skipped`; returns how
/// many were. `worst` becomes at least the largest squared displacement since the last build.
std::size_t kick_drift_avx2(const GrainArrays& a, const DriftStep& s, std::size_t begin, std::size_t groups,
                            std::uint32_t* skipped, double& worst);
/// The contact law on the first `m` pairs of the batch, four at a time (m is padded to a
/// multiple of four by repeating the last pair); `motion` holds 8 doubles per grain
/// (v, w, mass, unused); the springs sx, sy, sz are advanced in place; the loads go to
/// b.out. Lane for lane the arithmetic of contact_lanes, so the bits are the same.
void contact_law_avx2(const PairLaw& law, Batch& b, std::size_t m, const double* motion, std::size_t nf,
                      double* sx, double* sy, double* sz);
#endif

namespace {

// ---- the grain–grain contact law, one contact per lane ----
//
// contact::normal_force and contact::tangential_force written with selects instead of
// branches, operation for operation in the same order, so that each lane gives the bits
// the scalar law gives. V is double (one lane) or a pair of doubles (SSE2, which every
// x86-64 has; packed IEEE arithmetic rounds each lane as scalar arithmetic does).

inline double lane_sqrt(double x) { return std::sqrt(x); }
inline double lane_abs(double x) { return std::fabs(x); }
inline double lane_select(bool m, double a, double b) { return m ? a : b; }
template <class V> V splat(double x);
template <> inline double splat<double>(double x) { return x; }

#if CHUTE_PAIR_LANES
using Lane2 = double __attribute__((vector_size(16)));  // + - * / and comparisons work lane-wise
inline Lane2 lane_sqrt(Lane2 x) { return _mm_sqrt_pd(x); }
inline Lane2 lane_abs(Lane2 x) { return _mm_andnot_pd(_mm_set1_pd(-0.0), x); }
template <class M>
inline Lane2 lane_select(M m, Lane2 a, Lane2 b) {
  const Lane2 mask = reinterpret_cast<Lane2>(m);
  return _mm_or_pd(_mm_and_pd(mask, a), _mm_andnot_pd(mask, b));
}
template <> inline Lane2 splat<Lane2>(double x) { return _mm_set1_pd(x); }
inline Lane2 load_lanes(const double* p, Lane2) { return _mm_loadu_pd(p); }
inline void store_lanes(double* p, Lane2 v) { _mm_storeu_pd(p, v); }
#endif

#if defined(__AVX2__)
using Lane4 = double __attribute__((vector_size(32)));
inline Lane4 lane_sqrt(Lane4 x) { return _mm256_sqrt_pd(x); }
inline Lane4 lane_abs(Lane4 x) { return _mm256_andnot_pd(_mm256_set1_pd(-0.0), x); }
template <class M>
inline Lane4 lane_select(M m, Lane4 a, Lane4 b) {
  return _mm256_blendv_pd(b, a, reinterpret_cast<Lane4>(m));
}
template <> inline Lane4 splat<Lane4>(double x) { return _mm256_set1_pd(x); }
inline Lane4 load_lanes(const double* p, Lane4) { return _mm256_loadu_pd(p); }
inline void store_lanes(double* p, Lane4 v) { _mm256_storeu_pd(p, v); }
#endif


// One contact: separation d = r_i - r_j with |d|^2 = r2 < (ri + rj)^2, effective mass,
// velocities, spring (advanced in place). Out: force on i (f), torques -ti_arm on i and
// -tj_arm on j, as in the pair loop (li (n x F_t) and lj (n x F_t)).
template <class V>
struct ContactLanes {
  V dx, dy, dz, r2, ri, rj, meff;
  V vix, viy, viz, wix, wiy, wiz, vjx, vjy, vjz, wjx, wjy, wjz;
  V sx, sy, sz;
  V fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz;
};

template <class V>
inline void contact_lanes(const PairLaw& law, ContactLanes<V>& c) {
  const V one = splat<V>(1.0), half = splat<V>(0.5), zero = splat<V>(0.0);
  // geometry and normal force
  const V r = lane_sqrt(c.r2);
  const V inv = one / r;
  const V nx = inv * c.dx, ny = inv * c.dy, nz = inv * c.dz;
  const V delta = (c.ri + c.rj) - r;
  const V vijx = c.vix - c.vjx, vijy = c.viy - c.vjy, vijz = c.viz - c.vjz;
  const V vn = vijx * nx + vijy * ny + vijz * nz;
  const V fn = splat<V>(law.kn) * delta - (splat<V>(law.two_zeta_sqrt_kn) * lane_sqrt(c.meff)) * vn;
  // slip velocity at the contact point (lever arms R - delta/2)
  const V li = c.ri - half * delta;
  const V lj = c.rj - half * delta;
  const V rotx = li * c.wix + lj * c.wjx, roty = li * c.wiy + lj * c.wjy, rotz = li * c.wiz + lj * c.wjz;
  const V vtx = (vijx - vn * nx) - (roty * nz - rotz * ny);
  const V vty = (vijy - vn * ny) - (rotz * nx - rotx * nz);
  const V vtz = (vijz - vn * nz) - (rotx * ny - roty * nx);
  // spring turned into the tangent plane, keeping its length
  V sx = c.sx, sy = c.sy, sz = c.sz;
  const V along = sx * nx + sy * ny + sz * nz;
  const V before = sx * sx + sy * sy + sz * sz;
  V px = sx - along * nx, py = sy - along * ny, pz = sz - along * nz;
  const V after = px * px + py * py + pz * pz;
  // (x * 1 is x: a lane that keeps its spring multiplies by one)
  const V keep = lane_select(after > splat<V>(1e-300), lane_sqrt(before / after), one);
  const auto turned = along != zero;
  sx = lane_select(turned, px * keep, sx);
  sy = lane_select(turned, py * keep, sy);
  sz = lane_select(turned, pz * keep, sz);
  // stretch, then the Coulomb cap
  sx = sx + splat<V>(law.dt) * vtx;
  sy = sy + splat<V>(law.dt) * vty;
  sz = sz + splat<V>(law.dt) * vtz;
  const V mkt = splat<V>(-law.kt);
  V ftx = mkt * sx, fty = mkt * sy, ftz = mkt * sz;
  const V cap = splat<V>(law.mu) * lane_abs(fn);
  const V ft2 = ftx * ftx + fty * fty + ftz * ftz;
  const V shrink = lane_select(ft2 > cap * cap, cap / lane_sqrt(ft2), one);
  sx = sx * shrink; sy = sy * shrink; sz = sz * shrink;
  ftx = ftx * shrink; fty = fty * shrink; ftz = ftz * shrink;
  c.sx = sx; c.sy = sy; c.sz = sz;
  // force on i and the torque arms n x F_t
  c.fx = fn * nx + ftx;
  c.fy = fn * ny + fty;
  c.fz = fn * nz + ftz;
  const V cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
  c.tix = li * cx; c.tiy = li * cy; c.tiz = li * cz;
  c.tjx = lj * cx; c.tjy = lj * cy; c.tjz = lj * cz;
}


// ---- the opening half kick and drift, one grain per lane ----

template <class V>
struct DriftLanes {
  V h, dt, gx, gy, gz, lx, half_lx;
  bool periodic;
  explicit DriftLanes(const DriftStep& s)
      : h(splat<V>(s.h)), dt(splat<V>(s.dt)), gx(splat<V>(s.gx)), gy(splat<V>(s.gy)), gz(splat<V>(s.gz)),
        lx(splat<V>(s.lx)), half_lx(splat<V>(0.5 * s.lx)), periodic(s.periodic) {}
};

template <class V>
struct Drifted {
  V x, y, z, vx, vy, vz, wx, wy, wz, r, m, disp2;
};

// where the grains from i on would move: the periodic wrap is the caller's to test
template <class V>
inline V drifted_x(const GrainArrays& a, const DriftLanes<V>& s, std::size_t i) {
  auto ld = [i](const double* p) { return load_lanes(p + i, V{}); };
  return ld(a.x) + s.dt * (ld(a.vx) + s.h * (ld(a.fx) * ld(a.inv_mass) + s.gx));
}

// kick and drift of the grains from i on, x from drifted_x (no grain crossing the periodic
// boundary), stored to the particle arrays; the packed copies are the caller's. The
// arithmetic of Simulation::kick_drift_one, lane for lane.
template <class V>
inline Drifted<V> kick_drift_lanes(const GrainArrays& a, const DriftLanes<V>& s, std::size_t i, V x) {
  auto ld = [i](const double* p) { return load_lanes(p + i, V{}); };
  auto st = [i](double* p, V v) { store_lanes(p + i, v); };
  Drifted<V> d;
  const V im = ld(a.inv_mass), iI = ld(a.inv_inertia);
  d.vx = ld(a.vx) + s.h * (ld(a.fx) * im + s.gx);
  d.vy = ld(a.vy) + s.h * (ld(a.fy) * im + s.gy);
  d.vz = ld(a.vz) + s.h * (ld(a.fz) * im + s.gz);
  d.wx = ld(a.wx) + s.h * ld(a.tx) * iI;
  d.wy = ld(a.wy) + s.h * ld(a.ty) * iI;
  d.wz = ld(a.wz) + s.h * ld(a.tz) * iI;
  st(a.vx, d.vx); st(a.vy, d.vy); st(a.vz, d.vz);
  st(a.wx, d.wx); st(a.wy, d.wy); st(a.wz, d.wz);
  d.x = x;
  d.y = ld(a.y) + s.dt * d.vy;
  d.z = ld(a.z) + s.dt * d.vz;
  st(a.x, d.x); st(a.y, d.y); st(a.z, d.z);
  d.r = ld(a.radius);
  d.m = ld(a.mass);
  V dx = d.x - ld(a.ref_x);
  if (s.periodic) dx = lane_select(dx > s.half_lx, dx - s.lx, lane_select(dx < -s.half_lx, dx + s.lx, dx));
  const V dy = d.y - ld(a.ref_y);
  const V dz = d.z - ld(a.ref_z);
  d.disp2 = dx * dx + dy * dy + dz * dz;
  return d;
}

}  // namespace
}  // namespace chute::detail
