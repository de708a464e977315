// Lane-wise forms of the scalar comparisons and selections the world's AVX2 kernels mirror
// (render_avx2.cc, sensor_avx2.cc). Ordered predicates, so a NaN lane compares false as in C++.
// Include only from files compiled with -mavx2.
#pragma once
#include <immintrin.h>

namespace stereohil::world::detail::avx2 {

inline __m256 cmp_lt(__m256 a, __m256 b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
inline __m256 cmp_le(__m256 a, __m256 b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
inline __m256 cmp_gt(__m256 a, __m256 b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
inline __m256 cmp_ge(__m256 a, __m256 b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
// mask ? yes : no, per lane.
inline __m256 select(__m256 mask, __m256 yes, __m256 no) { return _mm256_blendv_ps(no, yes, mask); }
// std::max(a, b): (a < b) ? b : a.
inline __m256 std_max(__m256 a, __m256 b) { return select(cmp_lt(a, b), b, a); }
// std::clamp(v, lo, hi): v < lo ? lo : (hi < v ? hi : v).
inline __m256 std_clamp(__m256 v, __m256 lo, __m256 hi) {
  return select(cmp_lt(v, lo), lo, select(cmp_lt(hi, v), hi, v));
}

}  // namespace stereohil::world::detail::avx2
