// The camera model's per-pixel stages (sensor_stage.h) for 8 pixels of a row at a time with
// AVX2. Built like render_avx2.cc (-mavx2, no FMA): each lane runs blur_pixel / expose_pixel's
// operations in their order, so the images are bit-identical to the portable loops';
// tests/harness/world/render_kernel_test.cc checks it. Pixels past the last multiple of 8 in a
// row go through the scalar functions themselves.
#include <cstddef>
#include <cstdint>

#include "cpu_features.h"
#include "sensor_stage.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#ifndef __AVX2__
#error "sensor_avx2.cc must be compiled with -mavx2"
#endif
#ifdef __FMA__
#error "sensor_avx2.cc must not be compiled with FMA: contraction would change the images"
#endif
#define STEREOHIL_SENSOR_AVX2 1
#include "avx2_ops.h"
#endif

namespace stereohil::world::detail {

#if STEREOHIL_SENSOR_AVX2
namespace {

using namespace avx2;
inline __m256i select_i(__m256i mask, __m256i yes, __m256i no) {
  return _mm256_blendv_epi8(no, yes, mask);
}
inline __m256i min_i(__m256i a, __m256i b) { return _mm256_min_epi32(a, b); }

// ---- motion blur

void motion_blur_avx2_kernel(const ExposureMotion& mo, const CameraModel& cam, const float* values,
                             const float* depth, float* out) {
  // No copy-through for a camera that did not move (the renderer blurs only moving views): its
  // zero motion fails the depth test below in every lane, which copies the pixel anyway.
  const int w = cam.width, h = cam.height;
  const float f = static_cast<float>(cam.focal_px), cxf = static_cast<float>(cam.cx),
              cyf = static_cast<float>(cam.cy), inv_f = 1.0f / f;
  const __m256 vf = _mm256_set1_ps(f), vinv = _mm256_set1_ps(inv_f);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f);
  const __m256 xmax = _mm256_set1_ps(static_cast<float>(w - 1)), ymax = _mm256_set1_ps(static_cast<float>(h - 1));
  const __m256i xlim = _mm256_set1_epi32(w - 2), ylim = _mm256_set1_epi32(h - 2), vw = _mm256_set1_epi32(w);
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 absmask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFFFFFF));
  for (int y = 0; y < h; ++y) {
    const __m256 fy_px = _mm256_set1_ps(static_cast<float>(y));
    const __m256 yn = _mm256_mul_ps(_mm256_sub_ps(fy_px, _mm256_set1_ps(cyf)), vinv);
    int x = 0;
    for (; x + 8 <= w; x += 8) {
      const std::size_t i = static_cast<std::size_t>(y * w + x);
      const __m256 fx_px = _mm256_add_ps(_mm256_set1_ps(static_cast<float>(x)), lane);
      const __m256 xn = _mm256_mul_ps(_mm256_sub_ps(fx_px, _mm256_set1_ps(cxf)), vinv);
      const __m256 z = _mm256_loadu_ps(depth + i);
      const __m256 hit = cmp_gt(z, zero);
      const __m256 px = select(hit, _mm256_mul_ps(z, xn), xn), py = select(hit, _mm256_mul_ps(z, yn), yn);
      const __m256 pz = select(hit, z, one), tw = select(hit, one, zero);
      __m256 ex[2], ey[2];
      __m256 ok = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
      for (int e = 0; e < 2; ++e) {
        const float* m = mo.m[e];
        auto row = [&](int r, float t) {
          return _mm256_add_ps(
              _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(m[3 * r]), px),
                                          _mm256_mul_ps(_mm256_set1_ps(m[3 * r + 1]), py)),
                            _mm256_mul_ps(_mm256_set1_ps(m[3 * r + 2]), pz)),
              _mm256_mul_ps(tw, _mm256_set1_ps(t)));
        };
        const __m256 qx = row(0, mo.t[e][0]), qy = row(1, mo.t[e][1]), qz = row(2, mo.t[e][2]);
        ok = _mm256_andnot_ps(cmp_le(qz, _mm256_set1_ps(1e-3f)), ok);
        ex[e] = _mm256_div_ps(_mm256_mul_ps(vf, qx), qz);
        ey[e] = _mm256_div_ps(_mm256_mul_ps(vf, qy), qz);
      }
      const __m256 dx = select(ok, _mm256_sub_ps(ex[1], ex[0]), zero);
      const __m256 dy = select(ok, _mm256_sub_ps(ey[1], ey[0]), zero);
      const __m256 adx = _mm256_and_ps(dx, absmask), ady = _mm256_and_ps(dy, absmask);
      const __m256 len = select(cmp_lt(adx, ady), ady, adx);  // std::max(adx, ady)
      const __m256 still = cmp_lt(len, _mm256_set1_ps(0.05f));
      const __m256 v0 = _mm256_loadu_ps(values + i);
      if (_mm256_movemask_ps(still) == 0xFF) {
        _mm256_storeu_ps(out + i, v0);
        continue;
      }
      const __m256i taps = min_i(_mm256_set1_epi32(32),
                                 _mm256_add_epi32(_mm256_cvttps_epi32(_mm256_round_ps(len, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC)),
                                                  _mm256_set1_epi32(1)));
      const __m256 ftaps = _mm256_cvtepi32_ps(taps);
      const __m256 step = _mm256_div_ps(one, ftaps);
      // Lanes that blur run their taps; the loop runs to the most any lane needs.
      const __m256i moving = _mm256_castps_si256(_mm256_andnot_ps(still, _mm256_castsi256_ps(_mm256_set1_epi32(-1))));
      alignas(32) int tl[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(tl), select_i(moving, taps, _mm256_setzero_si256()));
      int most = 0;
      for (const int t : tl) most = t > most ? t : most;
      __m256 acc = zero;
      for (int k = 0; k < most; ++k) {
        const __m256i kv = _mm256_set1_epi32(k);
        const __m256 active = _mm256_castsi256_ps(_mm256_and_si256(moving, _mm256_cmpgt_epi32(taps, kv)));
        const __m256 s = _mm256_sub_ps(_mm256_mul_ps(_mm256_add_ps(_mm256_set1_ps(static_cast<float>(k)), half), step), half);
        const __m256 sx = std_clamp(_mm256_sub_ps(fx_px, _mm256_mul_ps(s, dx)), zero, xmax);
        const __m256 sy = std_clamp(_mm256_sub_ps(fy_px, _mm256_mul_ps(s, dy)), zero, ymax);
        const __m256i x0 = min_i(_mm256_cvttps_epi32(sx), xlim), y0 = min_i(_mm256_cvttps_epi32(sy), ylim);
        const __m256 fx = _mm256_sub_ps(sx, _mm256_cvtepi32_ps(x0)), fy = _mm256_sub_ps(sy, _mm256_cvtepi32_ps(y0));
        const __m256i at = _mm256_add_epi32(_mm256_mullo_epi32(y0, vw), x0);
        // Inactive lanes read pixel 0: in bounds, and discarded below.
        const __m256i idx = _mm256_castps_si256(_mm256_and_ps(active, _mm256_castsi256_ps(at)));
        const __m256 r00 = _mm256_i32gather_ps(values, idx, 4), r01 = _mm256_i32gather_ps(values + 1, idx, 4);
        const __m256 r10 = _mm256_i32gather_ps(values + w, idx, 4), r11 = _mm256_i32gather_ps(values + w + 1, idx, 4);
        const __m256 gx = _mm256_sub_ps(one, fx);
        const __m256 top = _mm256_add_ps(_mm256_mul_ps(gx, r00), _mm256_mul_ps(fx, r01));
        const __m256 bot = _mm256_add_ps(_mm256_mul_ps(gx, r10), _mm256_mul_ps(fx, r11));
        const __m256 v = _mm256_add_ps(_mm256_mul_ps(_mm256_sub_ps(one, fy), top), _mm256_mul_ps(fy, bot));
        acc = select(active, _mm256_add_ps(acc, v), acc);
      }
      _mm256_storeu_ps(out + i, select(still, v0, _mm256_div_ps(acc, ftaps)));
    }
    for (; x < w; ++x) out[static_cast<std::size_t>(y * w + x)] = blur_pixel(mo, cam, values, depth, x, y);
  }
}

// ---- exposure

// a * b mod 2^64 in each 64-bit lane, b a constant.
inline __m256i mul64(__m256i a, std::uint64_t b) {
  const __m256i bl = _mm256_set1_epi64x(static_cast<long long>(b & 0xFFFFFFFFull));
  const __m256i bh = _mm256_set1_epi64x(static_cast<long long>(b >> 32));
  const __m256i lo = _mm256_mul_epu32(a, bl);
  const __m256i cross = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), bl), _mm256_mul_epu32(a, bh));
  return _mm256_add_epi64(lo, _mm256_slli_epi64(cross, 32));
}

inline __m256i splitmix(__m256i r) {
  r = mul64(_mm256_xor_si256(r, _mm256_srli_epi64(r, 30)), 0xBF58476D1CE4E5B9ull);
  r = mul64(_mm256_xor_si256(r, _mm256_srli_epi64(r, 27)), 0x94D049BB133111EBull);
  return _mm256_xor_si256(r, _mm256_srli_epi64(r, 31));
}

// sum4_of for 8 keys: a = keys of lanes 0-3, b = keys of lanes 4-7.
inline __m256 sum4_8(__m256i a, __m256i b) {
  const __m256i ra = splitmix(a), rb = splitmix(b);
  // Low and high 32 bits of the 8 hashes, in lane order.
  const __m256i even_odd = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
  const __m256i pa = _mm256_permutevar8x32_epi32(ra, even_odd), pb = _mm256_permutevar8x32_epi32(rb, even_odd);
  const __m256i lo = _mm256_permute2x128_si256(pa, pb, 0x20), hi = _mm256_permute2x128_si256(pa, pb, 0x31);
  const __m256i m16 = _mm256_set1_epi32(0xFFFF);
  const __m256 s4 = _mm256_add_ps(
      _mm256_add_ps(_mm256_add_ps(_mm256_cvtepi32_ps(_mm256_and_si256(lo, m16)), _mm256_cvtepi32_ps(_mm256_srli_epi32(lo, 16))),
                    _mm256_cvtepi32_ps(_mm256_and_si256(hi, m16))),
      _mm256_cvtepi32_ps(_mm256_srli_epi32(hi, 16)));
  return _mm256_sub_ps(_mm256_div_ps(s4, _mm256_set1_ps(65536.0f)), _mm256_set1_ps(2.0f));
}

void expose_avx2_kernel(const SensorModel& m, const float* values, const float* vignetting, float output_gain,
                        std::uint64_t noise_key, int width, int height, std::uint8_t* out) {
  const float sigma = static_cast<float>(m.noise_sigma), row_sigma = static_cast<float>(m.row_noise_sigma);
  const std::uint64_t row_key = hash_mix(noise_key, kRowTag);
  const __m256 gain = _mm256_set1_ps(output_gain), vsigma = _mm256_set1_ps(sigma), sqrt3 = _mm256_set1_ps(kSqrt3);
  const __m256 zero = _mm256_setzero_ps(), top = _mm256_set1_ps(255.0f), half = _mm256_set1_ps(0.5f);
  // Keys of pixels i .. i + 7 are noise_key + (i + 1 + j) * kNoiseStep (mod 2^64).
  const __m256i step_a = _mm256_setr_epi64x(0, static_cast<long long>(kNoiseStep), static_cast<long long>(2 * kNoiseStep),
                                            static_cast<long long>(3 * kNoiseStep));
  const __m256i step_b = _mm256_add_epi64(step_a, _mm256_set1_epi64x(static_cast<long long>(4 * kNoiseStep)));
  for (int y = 0; y < height; ++y) {
    const float row = row_noise(row_sigma, row_key, y);
    const __m256 vrow = _mm256_set1_ps(row);
    int x = 0;
    for (; x + 8 <= width; x += 8) {
      const std::size_t i = static_cast<std::size_t>(y * width + x);
      const __m256 scale = vignetting ? _mm256_mul_ps(_mm256_loadu_ps(vignetting + i), gain) : gain;
      __m256 g = _mm256_add_ps(_mm256_mul_ps(_mm256_loadu_ps(values + i), scale), vrow);
      if (sigma > 0) {
        const __m256i key = _mm256_set1_epi64x(static_cast<long long>(noise_key + (i + 1) * kNoiseStep));
        const __m256 noise = sum4_8(_mm256_add_epi64(key, step_a), _mm256_add_epi64(key, step_b));
        g = _mm256_add_ps(g, _mm256_mul_ps(_mm256_mul_ps(vsigma, noise), sqrt3));
      }
      const __m256i q = _mm256_cvttps_epi32(_mm256_add_ps(std_clamp(g, zero, top), half));
      const __m128i w16 = _mm_packus_epi32(_mm256_castsi256_si128(q), _mm256_extracti128_si256(q, 1));
      _mm_storel_epi64(reinterpret_cast<__m128i*>(out + i), _mm_packus_epi16(w16, w16));
    }
    for (; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * width + x);
      out[i] = expose_pixel(values[i], vignetting, output_gain, row, sigma, noise_key, i);
    }
  }
}

}  // namespace

MotionBlurKernel motion_blur_avx2() { return cpu_has_avx2() ? motion_blur_avx2_kernel : nullptr; }
ExposeKernel expose_avx2() { return cpu_has_avx2() ? expose_avx2_kernel : nullptr; }

#else

MotionBlurKernel motion_blur_avx2() { return nullptr; }
ExposeKernel expose_avx2() { return nullptr; }

#endif

}  // namespace stereohil::world::detail
