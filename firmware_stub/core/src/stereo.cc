#include "stereohil/core/stereo.h"

#if defined(__ARM_FEATURE_SIMD32)
#include <arm_acle.h>
#endif

namespace stereohil::core {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the lane layout below assumes little-endian word loads (x86, Cortex-M4)");
static_assert(kLanes % 4 == 0, "lanes come in words of four");
// A column sum of 5 byte differences and a window sum of 5 column sums stay below 2^16, so the
// halfword lanes never carry into each other and plain 32-bit adds of packed words are exact.
static_assert(kWindowRows * kWindowRows * 255 < 65536, "window cost must fit a halfword lane");

constexpr int kNoCost = 0x7fffffff;
constexpr std::uint32_t kEvenBytes = 0x00FF00FFu;

inline int absdiff(int a, int b) { return a > b ? a - b : b - a; }

inline std::uint32_t load_u32(const std::uint8_t* p) {
  std::uint32_t v;
  __builtin_memcpy(&v, p, 4);  // one (unaligned) LDR on the M4
  return v;
}

// |a - b| in each of the four byte lanes.
inline std::uint32_t absdiff_u8x4(std::uint32_t a, std::uint32_t b) {
#if defined(__ARM_FEATURE_SIMD32)
  return __uqsub8(a, b) | __uqsub8(b, a);  // one of the two saturated differences is 0
#else
  std::uint32_t r = 0;
  for (unsigned s = 0; s < 32; s += 8) {
    const int d = absdiff(static_cast<int>((a >> s) & 0xFFu), static_cast<int>((b >> s) & 0xFFu));
    r |= static_cast<std::uint32_t>(d) << s;
  }
  return r;
#endif
}

// Two halfword lanes: acc + bytes 0 and 2 (even) or 1 and 3 (odd) of add, minus the same bytes of
// sub. Every lane's true result is a column sum in 0..1275, so no lane carries or borrows and the
// SIMD and plain versions agree bit for bit.
inline std::uint32_t add_sub_even_bytes(std::uint32_t acc, std::uint32_t add, std::uint32_t sub) {
#if defined(__ARM_FEATURE_SIMD32)
  return __usub16(__uxtab16(acc, add), __uxtb16(sub));
#else
  return acc + (add & kEvenBytes) - (sub & kEvenBytes);
#endif
}
inline std::uint32_t add_sub_odd_bytes(std::uint32_t acc, std::uint32_t add, std::uint32_t sub) {
#if defined(__ARM_FEATURE_SIMD32)
  // The extend instructions' own rotate (GCC does not fold a separate ror into them).
  std::uint32_t sum;
  std::uint32_t part;
  __asm__("uxtab16 %0, %1, %2, ror #8" : "=r"(sum) : "r"(acc), "r"(add));
  __asm__("uxtb16 %0, %1, ror #8" : "=r"(part) : "r"(sub));
  return __usub16(sum, part);
#else
  return acc + ((add >> 8) & kEvenBytes) - ((sub >> 8) & kEvenBytes);
#endif
}

// Lane layout. Row accumulation loads the right pixels of four consecutive disparities as one
// word, so byte j of group g's word holds lane k = 4g + 3 - j (d = min_disparity + k); even bytes
// are summed into column word 2g, odd bytes into word 2g + 1 (byte 0/1 in the low halfword,
// byte 2/3 in the high one). A column, or the sum of several columns, is a group of such words;
// these give lane k's word and halfword in it (with k a constant, `lane` is one halfword load or
// extract).
constexpr int lane_word(int k) { return 2 * (k >> 2) + ((3 - (k & 3)) & 1); }
constexpr bool lane_high(int k) { return ((3 - (k & 3)) & 2) != 0; }
constexpr std::uint32_t lane_bits(int k) { return lane_high(k) ? 0xFFFF0000u : 0x0000FFFFu; }
inline int lane(const std::uint32_t* w, int k) {
  const std::uint32_t v = w[lane_word(k)];
  return static_cast<int>(lane_high(k) ? v >> 16 : v & 0xFFFFu);
}

// Per halfword: min(a, b); and 0xFFFF where v <= t, else 0. On the M4, USUB16 sets the GE flags
// that SEL reads; both sit in one asm statement so that nothing can be scheduled between them.
inline std::uint32_t min_u16x2(std::uint32_t a, std::uint32_t b) {
#if defined(__ARM_FEATURE_SIMD32)
  std::uint32_t r;
  __asm__("usub16 %0, %1, %2\n\tsel %0, %2, %1" : "=&r"(r) : "r"(a), "r"(b) : "cc");
  return r;
#else
  const std::uint32_t lo = (a & 0xFFFFu) < (b & 0xFFFFu) ? (a & 0xFFFFu) : (b & 0xFFFFu);
  const std::uint32_t hi = (a >> 16) < (b >> 16) ? (a >> 16) : (b >> 16);
  return lo | (hi << 16);
#endif
}
inline std::uint32_t le_mask_u16x2(std::uint32_t v, std::uint32_t t) {
#if defined(__ARM_FEATURE_SIMD32)
  std::uint32_t r;
  __asm__("usub16 %0, %1, %2\n\tsel %0, %3, %4"
          : "=&r"(r)
          : "r"(t), "r"(v), "r"(0xFFFFFFFFu), "r"(0u)
          : "cc");
  return r;
#else
  return ((v & 0xFFFFu) <= (t & 0xFFFFu) ? 0x0000FFFFu : 0u) | ((v >> 16) <= (t >> 16) ? 0xFFFF0000u : 0u);
#endif
}

// Word of group 0's four right pixels for the pixel at index `off` (+ 3) of the right image, with
// zeros for bytes before the image (only in row 0).
inline std::uint32_t load_right_guarded(const std::uint8_t* right, int off) {
  if (off >= 0) return load_u32(right + off);
  std::uint32_t r = 0;
  for (int j = 0; j < 4; ++j)
    if (off + j >= 0) r |= static_cast<std::uint32_t>(right[off + j]) << (8 * j);
  return r;
}

// Adds image row y to the column sums (every pixel, every lane), replacing row y - 5, whose
// differences are in the same ring slot. Lanes whose right pixel x - d lies left of the image get
// bytes of the previous row (zeros in row 0): they are never read, because the forward search
// stops at d <= x - 2 and the back-match's right window starts at x - d - 2 >= 0. From row 1 on,
// every word load stays inside the right image (y * 128 - 39 >= 0), so only row 0 needs guards.
// kFresh: one of the first five rows, whose ring slot holds nothing yet (so neither the ring nor
// anything but the column sums needs clearing per frame).
template <bool kRowZero, bool kFresh>
inline void accumulate_group(const std::uint8_t* right, int off, std::uint32_t l4, std::uint32_t* ad,
                             std::uint32_t* col) {
  const std::uint32_t r = kRowZero ? load_right_guarded(right, off) : load_u32(right + off);
  const std::uint32_t a = absdiff_u8x4(l4, r);
  const std::uint32_t old = kFresh ? 0u : *ad;
  *ad = a;
  col[0] = add_sub_even_bytes(col[0], a, old);
  col[1] = add_sub_odd_bytes(col[1], a, old);
}

// Near the left border a group whose four disparities all exceed x is skipped (it would only
// hold unread lanes), which saves work on the ~16 leftmost columns.
template <bool kRowZero, bool kFresh>
void accumulate_row(const std::uint8_t* left, const std::uint8_t* right, int y, int dmin,
                    StereoWorkspace* ws) {
  constexpr int kGroups = kLanes / 4;
  const std::uint8_t* lrow = left + y * kWidth;
  std::uint32_t* ad = ws->ad[y % kWindowRows][0];
  std::uint32_t* col = ws->col[0];
  const int base = y * kWidth - dmin - 3;  // right pixel of group 0's lane 3 at x = 0
  const int x_all = dmin + 4 * (kGroups - 1);  // from here on every group has a readable lane
  int x = 0;
  for (; x < x_all && x < kWidth; ++x, ad += kGroups, col += kLanes / 2) {
    const std::uint32_t l4 = static_cast<std::uint32_t>(lrow[x]) * 0x01010101u;
    for (int g = 0; g < kGroups && dmin + 4 * g <= x; ++g) {
      accumulate_group<true, kFresh>(right, base + x - 4 * g, l4, ad + g, col + 2 * g);
    }
  }
  for (; x < kWidth; ++x, ad += kGroups, col += kLanes / 2) {
    const std::uint32_t l4 = static_cast<std::uint32_t>(lrow[x]) * 0x01010101u;
#pragma GCC unroll 5
    for (int g = 0; g < kGroups; ++g) {
      accumulate_group<kRowZero, kFresh>(right, base + x - 4 * g, l4, ad + g, col + 2 * g);
    }
  }
}

// Sub-pixel offset of the cost minimum in 1/kDisparityScale px, from the best cost c0 and its
// neighbours. SAD costs are V-shaped around the minimum rather than quadratic, so the
// equiangular (V-shaped) fit is less biased than a parabola: on the Aloe pair it lowers both MAE
// and bad-2px. Result is within [-scale/2, +scale/2].
inline int subpixel_offset(int cm, int c0, int cp) {
  const int worse = cm > cp ? cm : cp;
  const int den = 2 * (worse - c0);
  if (den <= 0) return 0;  // flat bottom: no information, keep the integer disparity
  const int num = (cm - cp) * kDisparityScale;
  return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

}  // namespace

// Costs: the 5 x 5 SAD of every (x, y, d) is the sum of five column sums, each the sum of five
// absolute differences down the window's rows. The column sums are kept for the current window
// rows of the whole image width and all 20 disparities at once (four per 32-bit word, so the M4
// handles a word of four disparities with a few SIMD instructions), updated by one row per image
// row; a sparse point then costs five packed column reads per disparity group. That makes the
// matcher's work almost independent of how many points are textured (an image-wide pass of about
// 1 M instructions, plus a few hundred per point) instead of ~2,500 instructions per point for
// separate window sums.
//
// Method, in order of the checks (each one is why a peak may end up without a match):
//  1. candidates: x is a local maximum of g(x) = |I(x+1) - I(x-1)| along the row (g(x) >= g(x-1),
//     g(x) > g(x+1), so a plateau yields one peak) with g(x) > gradient_threshold;
//  2. SAD over d = min .. min+range-1, clipped where the right window would leave the image
//     (near the left border the true disparity is then often outside the clipped range; the
//     checks below catch most of those). At least 4 candidates are required so that a second
//     best outside best±1 always exists. Ties go to the smallest d;
//  3. distinctness: second best (excluding best±1) * 256 > distinct_ratio_q8 * best, pure integer,
//     so best = 0 needs no division (any positive second best then passes);
//  4. a best at the top of the (possibly clipped) range cannot be told from a minimum beyond it:
//     no match (so a true disparity of min+range-1 is never reported; closer points are lost
//     rather than reported too far, which is the safe side for the droplet);
//  5. left-right consistency: the right pixel x - d, matched back against the left image over
//     the same range (ties to the smallest d), must land within ±1 of d. It removes most
//     occlusion and repetitive-texture errors (Aloe: bad-2px 6.0 % -> 4.4 % for a 4 % density loss).
//  6. optional sub-pixel refinement (above), skipped when best = 0 (an exact integer match).
StereoStats compute_disparity(const std::uint8_t* left, const std::uint8_t* right,
                              const Params& p, StereoWorkspace* ws, DisparityMap* out) {
  __builtin_memset(out->value, 0, sizeof out->value);
  // Column sums start at 0; the ring needs no clearing (rows 0..4 do not read it, see kFresh).
  __builtin_memset(ws->col, 0, sizeof ws->col);

  const int dmin = p.min_disparity;
  const int range = p.disparity_range;
  const int dmax_all = dmin + range - 1;
  const int thr = p.gradient_threshold;
  const int ratio = p.distinct_ratio_q8;
  const bool subpixel = p.subpixel != 0;
  int evaluated = 0;
  int matched = 0;

  for (int y_new = 0; y_new < kHeight; ++y_new) {
    if (y_new == 0) {
      accumulate_row<true, true>(left, right, y_new, dmin, ws);
    } else if (y_new < kWindowRows) {
      accumulate_row<false, true>(left, right, y_new, dmin, ws);
    } else {
      accumulate_row<false, false>(left, right, y_new, dmin, ws);
    }
    if (y_new < 2 * kSadRadius) continue;
    const int y = y_new - kSadRadius;  // the column sums now cover rows y - 2 .. y + 2

    const std::uint8_t* row = left + y * kWidth;
    int g_left = absdiff(row[kSadRadius], row[kSadRadius - 2]);
    int g_mid = absdiff(row[kSadRadius + 1], row[kSadRadius - 1]);
    for (int x = kSadRadius; x < kWidth - kSadRadius; ++x) {
      const int g_right = absdiff(row[x + 2], row[x]);
      const int g = g_mid;
      const int gl = g_left;
      g_left = g_mid;
      g_mid = g_right;
      if (g <= thr || g < gl || g <= g_right) continue;

      const int dmax = x - kSadRadius < dmax_all ? x - kSadRadius : dmax_all;
      if (dmax - dmin < 3) continue;  // 4 candidates: one always lies outside best +- 1
      ++evaluated;

      // Forward: the five columns x - 2 .. x + 2 summed as packed words (exact, see the
      // static_asserts); `lane` reads a disparity's cost out of them.
      const std::uint32_t* c = ws->col[x - kSadRadius];
      constexpr int kStride = kLanes / 2;  // words per column
      const int n = dmax - dmin + 1;
      std::uint32_t sum[kLanes / 2];
#pragma GCC unroll 10
      for (int w = 0; w < kLanes / 2; ++w) {
        sum[w] = c[w] + c[w + kStride] + c[w + 2 * kStride] + c[w + 3 * kStride] + c[w + 4 * kStride];
      }
      int best = kNoCost;
      int bestk = 0;
      bool distinct = false;
      if (n == kLanes) {
        // All lanes are candidates: the minimum, and the distinctness test, on packed halfwords.
        std::uint32_t m = sum[0];
#pragma GCC unroll 9
        for (int w = 1; w < kLanes / 2; ++w) m = min_u16x2(m, sum[w]);
        best = static_cast<int>((m & 0xFFFFu) < (m >> 16) ? (m & 0xFFFFu) : (m >> 16));
#pragma GCC unroll 20
        for (int k = 0; k < kLanes; ++k) {
          if (lane(sum, k) == best) {  // ties go to the smallest d
            bestk = k;
            break;
          }
        }
        // Not distinct iff a lane outside best +- 1 has cost * 256 <= ratio * best, i.e. cost <= t.
        const std::uint32_t prod = static_cast<std::uint32_t>(ratio) * static_cast<std::uint32_t>(best);
        const std::uint32_t t = (prod >> 8) > 0xFFFFu ? 0xFFFFu : (prod >> 8);
        std::uint32_t low[kLanes / 2];
#pragma GCC unroll 10
        for (int w = 0; w < kLanes / 2; ++w) low[w] = le_mask_u16x2(sum[w], t | (t << 16));
        for (int k = bestk - 1; k <= bestk + 1; ++k) {
          if (k >= 0 && k < kLanes) low[lane_word(k)] &= ~lane_bits(k);
        }
        std::uint32_t any = 0;
#pragma GCC unroll 10
        for (int w = 0; w < kLanes / 2; ++w) any |= low[w];
        distinct = any == 0;
      } else {
        int cost[kLanes];
        for (int k = 0; k < n; ++k) {
          cost[k] = lane(sum, k);
          if (cost[k] < best) {
            best = cost[k];
            bestk = k;
          }
        }
        int second = kNoCost;
        for (int k = 0; k < n; ++k) {
          if (k < bestk - 1 || k > bestk + 1) second = cost[k] < second ? cost[k] : second;
        }
        distinct = second != kNoCost && second * 256 > ratio * best;
      }
      if (!distinct) continue;
      const int bestd = dmin + bestk;
      if (bestd == dmax) continue;

      // Back-match: the right window at xr stays; the left window moves to xr + d, i.e. lane k
      // of columns xr + dmin + k - 2 .. + 2 (a diagonal through the column sums).
      const int xr = x - bestd;
      const int kmax_img = kWidth - kSadRadius - xr - dmin;  // k < this keeps the window inside
      const int kmax = range < kmax_img ? range : kmax_img;
      const std::uint32_t* b = ws->col[xr + dmin - kSadRadius];
      int rbest = kNoCost;
      int rbestd = dmin;
      // Fully unrolled, so `lane` with a constant k is one halfword load per column.
#pragma GCC unroll 20
      for (int k = 0; k < kLanes; ++k) {
        if (k >= kmax) break;
        const std::uint32_t* bk = b + k * kStride;
        const int cr = lane(bk, k) + lane(bk + kStride, k) + lane(bk + 2 * kStride, k) +
                       lane(bk + 3 * kStride, k) + lane(bk + 4 * kStride, k);
        if (cr < rbest) {
          rbest = cr;
          rbestd = dmin + k;
        }
      }
      if (absdiff(rbestd, bestd) > 1) continue;

      int v = bestd * kDisparityScale;
      // A zero cost is an exact integer match: the neighbours' costs then only reflect the texture.
      if (subpixel && best > 0 && bestd > dmin && bestd < dmax) {
        v += subpixel_offset(lane(sum, bestk - 1), best, lane(sum, bestk + 1));
      }
      if (v < 1) v = 1;
      out->value[y * kWidth + x] = static_cast<std::uint16_t>(v);
      ++matched;
    }
  }
  StereoStats st;
  st.evaluated = static_cast<std::uint16_t>(evaluated);
  st.matched = static_cast<std::uint16_t>(matched);
  return st;
}

}  // namespace stereohil::core
