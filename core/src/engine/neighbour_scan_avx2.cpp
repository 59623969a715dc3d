// Four candidates at a time for the neighbour build. Compiled with -mavx2 (no FMA, no
// contraction), so every lane rounds as the scalar search in neighbours.cpp does; like
// pair_lanes_avx2.cpp it uses no inline code from other headers.
#include "neighbour_scan.hpp"

#if defined(__x86_64__)

#if !defined(__AVX2__) || defined(__FMA__)
#error "neighbour_scan_avx2.cpp must be compiled with -mavx2 -mno-fma"
#endif

#include <immintrin.h>

namespace chute::detail {

namespace {

// For each 4-bit mask of kept lanes, the lanes to move to the front, in order.
struct Compress {
  alignas(16) int index[16][4];
  constexpr Compress() : index{} {
    for (int mask = 0; mask < 16; ++mask) {
      int m = 0;
      for (int lane = 0; lane < 4; ++lane) {
        if (mask & (1 << lane)) index[mask][m++] = lane;
      }
      for (; m < 4; ++m) index[mask][m] = 0;
    }
  }
};
constexpr Compress kCompress;

}  // namespace

std::size_t scan_slots_avx2(const double* slots, const std::uint32_t* ids, std::size_t begin, std::size_t end,
                            const ScanQuery& q, std::uint32_t* out) {
  const __m256d xi = _mm256_set1_pd(q.x), yi = _mm256_set1_pd(q.y), zi = _mm256_set1_pd(q.z);
  const __m256d ri = _mm256_set1_pd(q.r), extra = _mm256_set1_pd(q.cut_extra);
  const __m256d lx = _mm256_set1_pd(q.lx), h = _mm256_set1_pd(0.5 * q.lx), mh = _mm256_set1_pd(-(0.5 * q.lx));
  // ids compared as signed after flipping the top bit: the unsigned order
  const __m128i flip = _mm_set1_epi32(static_cast<int>(0x80000000u));
  const __m128i lowest = _mm_xor_si128(_mm_set1_epi32(static_cast<int>(q.lowest)), flip);
  std::size_t m = 0;
  std::size_t k = begin;
  for (; k < end; k += 4) {  // the last group may reach past `end`: its extra lanes are dropped
    const double* s = slots + 4 * k;
    const __m256d a0 = _mm256_load_pd(s), a1 = _mm256_load_pd(s + 4), a2 = _mm256_load_pd(s + 8),
                  a3 = _mm256_load_pd(s + 12);
    const __m256d t0 = _mm256_unpacklo_pd(a0, a1), t1 = _mm256_unpackhi_pd(a0, a1);
    const __m256d t2 = _mm256_unpacklo_pd(a2, a3), t3 = _mm256_unpackhi_pd(a2, a3);
    const __m256d x = _mm256_permute2f128_pd(t0, t2, 0x20), y = _mm256_permute2f128_pd(t1, t3, 0x20);
    const __m256d z = _mm256_permute2f128_pd(t0, t2, 0x31), r = _mm256_permute2f128_pd(t1, t3, 0x31);
    __m256d ddx = _mm256_sub_pd(xi, x);
    if (q.periodic_x) {
      const __m256d above = _mm256_cmp_pd(ddx, h, _CMP_GT_OQ);
      const __m256d below = _mm256_cmp_pd(ddx, mh, _CMP_LT_OQ);
      const __m256d wrapped = _mm256_blendv_pd(ddx, _mm256_add_pd(ddx, lx), below);
      ddx = _mm256_blendv_pd(wrapped, _mm256_sub_pd(ddx, lx), above);
    }
    const __m256d ddy = _mm256_sub_pd(yi, y);
    const __m256d ddz = _mm256_sub_pd(zi, z);
    const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(ddx, ddx), _mm256_mul_pd(ddy, ddy)),
                                     _mm256_mul_pd(ddz, ddz));
    const __m256d cut = _mm256_add_pd(_mm256_add_pd(ri, r), extra);
    const int near = _mm256_movemask_pd(_mm256_cmp_pd(d2, _mm256_mul_pd(cut, cut), _CMP_LT_OQ));
    const __m128i id = _mm_loadu_si128(reinterpret_cast<const __m128i*>(ids + k));
    const __m128i below_lowest = _mm_cmpgt_epi32(lowest, _mm_xor_si128(id, flip));
    const int valid = end - k >= 4 ? 0xf : (1 << (end - k)) - 1;
    const int keep = near & ~_mm_movemask_ps(_mm_castsi128_ps(below_lowest)) & valid;
    const __m128i order = _mm_load_si128(reinterpret_cast<const __m128i*>(kCompress.index[keep]));
    const __m128 packed = _mm_permutevar_ps(_mm_castsi128_ps(id), order);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + m), _mm_castps_si128(packed));
    m += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(keep)));
  }
  return m;
}

}  // namespace chute::detail

#endif
