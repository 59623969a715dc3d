#pragma once
// Internal to chute_core: the step's arithmetic in lane form (the opening kick and drift;
// the contact law is chute/contact/law.hpp), shared by simulation.cpp (one and two lanes)
// and pair_lanes_avx2.cpp (four lanes, compiled for AVX2 and chosen at run time), with the
// four-lane kernels' interface. Everything with code is in an unnamed namespace, so that each
// translation unit keeps its own copy compiled for its own instruction set.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "chute/contact/law.hpp"

namespace chute::detail {

using contact::PairLaw;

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
/// b.out. Lane for lane the arithmetic of contact::grain_contact, so the bits are the same.
void contact_law_avx2(const PairLaw& law, Batch& b, std::size_t m, const double* motion, std::size_t nf,
                      double* sx, double* sy, double* sz);
#endif

namespace {

using namespace chute::contact;  // the lane types and the law (chute/contact/law.hpp)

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
