// The four-lane kernels: contact law, opening kick and drift, finishing of grains. This file
// alone is compiled with -mavx2 (no FMA, no contraction: every lane rounds as the scalar code
// does); simulation.cpp calls it only where have_avx2() says the CPU can. Nothing here may use inline code from other headers
// (the standard library included): a copy compiled for AVX2 could be picked by the linker
// for the rest of the library.
#include "pair_lanes.hpp"

#if CHUTE_PAIR_LANES_AVX2

#if !defined(__AVX2__) || defined(__FMA__)
#error "pair_lanes_avx2.cpp must be compiled with -mavx2 -mno-fma"
#endif

namespace chute::detail {

bool have_avx2() {
  __builtin_cpu_init();  // in case this runs before the library's own initialisation (a static Simulation)
  return __builtin_cpu_supports("avx2");
}

namespace {

// v, w and mass of four grains, one lane each, from their 8-double motion records
struct Motion4 {
  Lane4 vx, vy, vz, wx, wy, wz, m;
};

inline Motion4 gather(const double* motion, std::uint32_t g0, std::uint32_t g1, std::uint32_t g2,
                      std::uint32_t g3) {
  const double* p0 = motion + 8 * static_cast<std::size_t>(g0);
  const double* p1 = motion + 8 * static_cast<std::size_t>(g1);
  const double* p2 = motion + 8 * static_cast<std::size_t>(g2);
  const double* p3 = motion + 8 * static_cast<std::size_t>(g3);
  // two 4 x 4 transposes: (vx vy vz wx) and (wy wz m -) of each grain
  const Lane4 a0 = _mm256_load_pd(p0), a1 = _mm256_load_pd(p1), a2 = _mm256_load_pd(p2), a3 = _mm256_load_pd(p3);
  const Lane4 b0 = _mm256_load_pd(p0 + 4), b1 = _mm256_load_pd(p1 + 4), b2 = _mm256_load_pd(p2 + 4),
              b3 = _mm256_load_pd(p3 + 4);
  const Lane4 t0 = _mm256_unpacklo_pd(a0, a1), t1 = _mm256_unpackhi_pd(a0, a1);
  const Lane4 t2 = _mm256_unpacklo_pd(a2, a3), t3 = _mm256_unpackhi_pd(a2, a3);
  const Lane4 u0 = _mm256_unpacklo_pd(b0, b1), u1 = _mm256_unpackhi_pd(b0, b1);
  const Lane4 u2 = _mm256_unpacklo_pd(b2, b3);
  const Lane4 u3 = _mm256_unpackhi_pd(b2, b3);
  Motion4 r;
  r.vx = _mm256_permute2f128_pd(t0, t2, 0x20);
  r.vz = _mm256_permute2f128_pd(t0, t2, 0x31);
  r.vy = _mm256_permute2f128_pd(t1, t3, 0x20);
  r.wx = _mm256_permute2f128_pd(t1, t3, 0x31);
  r.wy = _mm256_permute2f128_pd(u0, u2, 0x20);
  r.m = _mm256_permute2f128_pd(u0, u2, 0x31);
  r.wz = _mm256_permute2f128_pd(u1, u3, 0x20);
  return r;
}

inline Lane4 pick(const double* a, const std::uint32_t* k) { return _mm256_set_pd(a[k[3]], a[k[2]], a[k[1]], a[k[0]]); }

inline void put(double* a, const std::uint32_t* k, Lane4 v) {
  const __m128d lo = _mm256_castpd256_pd128(v), hi = _mm256_extractf128_pd(v, 1);
  _mm_storel_pd(a + k[0], lo);
  _mm_storeh_pd(a + k[1], lo);
  _mm_storel_pd(a + k[2], hi);
  _mm_storeh_pd(a + k[3], hi);
}

}  // namespace

void contact_law_avx2(const PairLaw& law, Batch& b, std::size_t m, const double* motion, std::size_t nf,
                      double* sx, double* sy, double* sz) {
  if (m == 0) return;
  for (std::size_t c = m; c % 4 != 0; ++c) {
    b.dx[c] = b.dx[m - 1]; b.dy[c] = b.dy[m - 1]; b.dz[c] = b.dz[m - 1]; b.r2[c] = b.r2[m - 1];
    b.ri[c] = b.ri[m - 1]; b.rj[c] = b.rj[m - 1];
    b.k[c] = b.k[m - 1]; b.i[c] = b.i[m - 1]; b.j[c] = b.j[m - 1];
  }
  for (std::size_t c = 0; c < m; c += 4) {
    const std::uint32_t* k = b.k + c;
    const std::uint32_t* gi = b.i + c;
    const std::uint32_t* gj = b.j + c;
    const Motion4 mi = gather(motion, gi[0], gi[1], gi[2], gi[3]);
    const Motion4 mj = gather(motion, gj[0], gj[1], gj[2], gj[3]);
    GrainContact<Lane4> cl;
    cl.dx = _mm256_load_pd(b.dx + c); cl.dy = _mm256_load_pd(b.dy + c); cl.dz = _mm256_load_pd(b.dz + c);
    cl.r2 = _mm256_load_pd(b.r2 + c); cl.ri = _mm256_load_pd(b.ri + c); cl.rj = _mm256_load_pd(b.rj + c);
    const auto i_frozen = _mm256_castsi256_pd(_mm256_set_epi64x(gi[3] < nf ? -1 : 0, gi[2] < nf ? -1 : 0,
                                                                gi[1] < nf ? -1 : 0, gi[0] < nf ? -1 : 0));
    cl.meff = lane_select(i_frozen, mj.m, (mi.m * mj.m) / (mi.m + mj.m));
    cl.vix = mi.vx; cl.viy = mi.vy; cl.viz = mi.vz; cl.wix = mi.wx; cl.wiy = mi.wy; cl.wiz = mi.wz;
    cl.vjx = mj.vx; cl.vjy = mj.vy; cl.vjz = mj.vz; cl.wjx = mj.wx; cl.wjy = mj.wy; cl.wjz = mj.wz;
    cl.sx = pick(sx, k); cl.sy = pick(sy, k); cl.sz = pick(sz, k);
    grain_contact(law, cl);
    put(sx, k, cl.sx); put(sy, k, cl.sy); put(sz, k, cl.sz);
    _mm256_store_pd(b.out[0] + c, cl.fx); _mm256_store_pd(b.out[1] + c, cl.fy); _mm256_store_pd(b.out[2] + c, cl.fz);
    _mm256_store_pd(b.out[3] + c, cl.tix); _mm256_store_pd(b.out[4] + c, cl.tiy); _mm256_store_pd(b.out[5] + c, cl.tiz);
    _mm256_store_pd(b.out[6] + c, cl.tjx); _mm256_store_pd(b.out[7] + c, cl.tjy); _mm256_store_pd(b.out[8] + c, cl.tjz);
  }
}

std::size_t kick_drift_avx2(const GrainArrays& a, const DriftStep& step, std::size_t begin, std::size_t groups,
                            std::uint32_t* skipped, double& worst) {
  const DriftLanes<Lane4> s(step);
  const Lane4 zero = _mm256_setzero_pd();
  Lane4 w = zero;
  std::size_t n_skipped = 0;
  // packed copies: 4 x 4 transposes of (x y z r), (vx vy vz wx) and (wy wz m 0)
  auto transpose_store = [](double* out, std::size_t stride, Lane4 c0, Lane4 c1, Lane4 c2, Lane4 c3) {
    const Lane4 t0 = _mm256_unpacklo_pd(c0, c1), t1 = _mm256_unpackhi_pd(c0, c1);
    const Lane4 t2 = _mm256_unpacklo_pd(c2, c3), t3 = _mm256_unpackhi_pd(c2, c3);
    _mm256_store_pd(out, _mm256_permute2f128_pd(t0, t2, 0x20));
    _mm256_store_pd(out + stride, _mm256_permute2f128_pd(t1, t3, 0x20));
    _mm256_store_pd(out + 2 * stride, _mm256_permute2f128_pd(t0, t2, 0x31));
    _mm256_store_pd(out + 3 * stride, _mm256_permute2f128_pd(t1, t3, 0x31));
  };
  for (std::size_t g = 0; g < groups; ++g) {
    const std::size_t i = begin + 4 * g;
    const Lane4 x = drifted_x(a, s, i);
    if (s.periodic && _mm256_movemask_pd(_mm256_or_pd(x >= s.lx, x < zero)) != 0) {
      skipped[n_skipped++] = static_cast<std::uint32_t>(i);
      continue;
    }
    const Drifted<Lane4> d = kick_drift_lanes(a, s, i, x);
    transpose_store(a.pos + 4 * i, 4, d.x, d.y, d.z, d.r);
    transpose_store(a.motion + 8 * i, 8, d.vx, d.vy, d.vz, d.wx);
    transpose_store(a.motion + 8 * i + 4, 8, d.wy, d.wz, d.m, zero);
    w = _mm256_max_pd(d.disp2, w);
  }
  for (int q = 0; q < 4; ++q) worst = worst < w[q] ? w[q] : worst;
  return n_skipped;
}

std::size_t finish_groups_avx2(const FinishArrays& a, std::size_t from, std::size_t groups, std::uint32_t* fallback) {
  const Lane4 h = _mm256_set1_pd(a.h), hw = _mm256_set1_pd(a.hw);
  const Lane4 gx = _mm256_set1_pd(a.gx), gy = _mm256_set1_pd(a.gy), gz = _mm256_set1_pd(a.gz);
  const Lane4 zero = _mm256_setzero_pd();
  std::size_t n_fallback = 0;
  for (std::size_t g = 0; g < groups; ++g) {
    const std::size_t i = from + 4 * g;
    auto ld = [i](const double* p) { return Lane4(_mm256_loadu_pd(p + i)); };
    auto st = [i](double* p, Lane4 v) { _mm256_storeu_pd(p + i, v); };
    bool plain = i >= a.nf;
    if (plain && a.shared) {
      std::uint32_t four;
      __builtin_memcpy(&four, a.shared + i, 4);
      plain = four == 0;
    }
    if (plain && a.walls) {
      const Lane4 y = ld(a.y);
      const Lane4 clear = (hw - _mm256_andnot_pd(_mm256_set1_pd(-0.0), y)) >= ld(a.radius);
      const Lane4 springs = _mm256_or_pd(_mm256_or_pd(_mm256_or_pd(ld(a.lo_x), ld(a.lo_y)), _mm256_or_pd(ld(a.lo_z), ld(a.hi_x))),
                                         _mm256_or_pd(ld(a.hi_y), ld(a.hi_z)));
      plain = _mm256_movemask_pd(clear) == 0xf && _mm256_testz_si256(_mm256_castpd_si256(springs), _mm256_castpd_si256(springs));
    }
    if (!plain) {
      fallback[n_fallback++] = static_cast<std::uint32_t>(i);
      continue;
    }
    // the summed loads of the four grains, transposed to one lane each, and reset
    double* l0 = a.load + 8 * i;
    const Lane4 p0 = _mm256_load_pd(l0), p1 = _mm256_load_pd(l0 + 8), p2 = _mm256_load_pd(l0 + 16),
                p3 = _mm256_load_pd(l0 + 24);
    const Lane4 q0 = _mm256_load_pd(l0 + 4), q1 = _mm256_load_pd(l0 + 12), q2 = _mm256_load_pd(l0 + 20),
                q3 = _mm256_load_pd(l0 + 28);
    for (int k = 0; k < 8; ++k) _mm256_store_pd(l0 + 4 * k, zero);
    const Lane4 t0 = _mm256_unpacklo_pd(p0, p1), t1 = _mm256_unpackhi_pd(p0, p1);
    const Lane4 t2 = _mm256_unpacklo_pd(p2, p3), t3 = _mm256_unpackhi_pd(p2, p3);
    const Lane4 u0 = _mm256_unpacklo_pd(q0, q1), u1 = _mm256_unpackhi_pd(q0, q1);
    const Lane4 u2 = _mm256_unpacklo_pd(q2, q3), u3 = _mm256_unpackhi_pd(q2, q3);
    const Lane4 fx = _mm256_permute2f128_pd(t0, t2, 0x20), fz = _mm256_permute2f128_pd(t0, t2, 0x31);
    const Lane4 fy = _mm256_permute2f128_pd(t1, t3, 0x20), tx = _mm256_permute2f128_pd(t1, t3, 0x31);
    const Lane4 ty = _mm256_permute2f128_pd(u0, u2, 0x20), tz = _mm256_permute2f128_pd(u1, u3, 0x20);
    if (a.kick) {
      const Lane4 im = ld(a.inv_mass), iI = ld(a.inv_inertia);
      st(a.vx, ld(a.vx) + h * (fx * im + gx));
      st(a.vy, ld(a.vy) + h * (fy * im + gy));
      st(a.vz, ld(a.vz) + h * (fz * im + gz));
      st(a.wx, ld(a.wx) + h * tx * iI);
      st(a.wy, ld(a.wy) + h * ty * iI);
      st(a.wz, ld(a.wz) + h * tz * iI);
    }
    st(a.fx, fx); st(a.fy, fy); st(a.fz, fz);
    st(a.tx, tx); st(a.ty, ty); st(a.tz, tz);
  }
  return n_fallback;
}

}  // namespace chute::detail

#endif
