#pragma once
// Lane types for the contact law and the step's arithmetic: one grain or contact per lane.
//
//   double   one lane (every build; the only one with -DCHUTE_SCALAR_PAIRS)
//   Lane2    two lanes, SSE2 (every x86-64)
//   Lane4    four lanes, AVX2 (the translation unit compiled with -mavx2, chosen at run time)
//
// Each operation rounds every lane as the one-lane operation does, so a law written once
// over V gives the same bits on every lane type. Everything here lives in an inline
// namespace named after the instruction set the including file is compiled for, so that a
// file compiled for AVX2 and one compiled for SSE2 never share (and never swap) a copy.
#include <cmath>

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
#if defined(__AVX2__)
#define CHUTE_LANES_ISA isa_avx2
#elif CHUTE_PAIR_LANES
#define CHUTE_LANES_ISA isa_sse2
#else
#define CHUTE_LANES_ISA isa_scalar
#endif

namespace chute::contact {
inline namespace CHUTE_LANES_ISA {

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

}  // namespace CHUTE_LANES_ISA
}  // namespace chute::contact
