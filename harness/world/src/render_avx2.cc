// The renderer's trace and shade kernels for 8 rays at a time with AVX2 (render_kernel.h).
// Compiled with -mavx2 and without -mfma (harness/world/CMakeLists.txt): every lane runs the
// portable kernel's float operations in its order, without contraction, so the images are bit
// for bit those of trace_portable / shade_portable; tests/harness/world/render_test.cc checks it.
// Comparisons are written as the portable code's conditions (ordered predicates, rejects as
// rejects) so that even NaN lanes decide alike.
#include "render_kernel.h"

#include "cpu_features.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#ifndef __AVX2__
#error "render_avx2.cc must be compiled with -mavx2"
#endif
#ifdef __FMA__
#error "render_avx2.cc must not be compiled with FMA: contraction would change the images"
#endif
#define STEREOHIL_RENDER_AVX2 1
#include "avx2_ops.h"
#endif

namespace stereohil::world::detail {

#if STEREOHIL_RENDER_AVX2
namespace {

using namespace avx2;

// 8 rays: the portable trace's loop over the tile's panels with one lane per ray. A lane stops
// where the portable loop breaks (the next panel starts behind its best hit); the loop ends when
// every lane has.
void trace8(const RenderTables& k, const std::uint16_t* list, std::size_t list_n, const float* pu,
            const float* pv, float* ot, float* os, float* orr, float* ond, std::uint32_t* opanel) {
  const __m256 u = _mm256_loadu_ps(pu), v = _mm256_loadu_ps(pv);
  const __m256 zero = _mm256_setzero_ps();
  __m256 best = _mm256_set1_ps(std::numeric_limits<float>::infinity());
  __m256 bt = zero, bs = zero, br = zero, bnd = zero;
  __m256i bpanel = _mm256_set1_epi32(static_cast<int>(kNoHit));
  for (std::size_t j = 0; j < list_n; ++j) {
    const std::uint16_t pi = list[j];
    const KView& q = k.view[pi];
    __m256 ok = cmp_lt(_mm256_set1_ps(q.zmin), best);
    if (_mm256_movemask_ps(ok) == 0) break;
    const __m256 nd = _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(q.N0), _mm256_mul_ps(_mm256_set1_ps(q.Nu), u)),
                                    _mm256_mul_ps(_mm256_set1_ps(q.Nv), v));
    ok = _mm256_and_ps(ok, cmp_lt(_mm256_mul_ps(_mm256_set1_ps(q.cn), nd), zero));
    if (_mm256_movemask_ps(ok) == 0) continue;
    const __m256 t = _mm256_div_ps(_mm256_set1_ps(-q.cn), nd);
    ok = _mm256_andnot_ps(cmp_ge(t, best), ok);
    if (_mm256_movemask_ps(ok) == 0) continue;
    const KPanel& p = k.panels[pi];
    const __m256 s = _mm256_add_ps(
        _mm256_set1_ps(q.cs),
        _mm256_mul_ps(t, _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(q.A0), _mm256_mul_ps(_mm256_set1_ps(q.Au), u)),
                                       _mm256_mul_ps(_mm256_set1_ps(q.Av), v))));
    ok = _mm256_andnot_ps(_mm256_or_ps(cmp_lt(s, zero), cmp_gt(s, _mm256_set1_ps(p.w))), ok);
    if (_mm256_movemask_ps(ok) == 0) continue;
    const __m256 r = _mm256_add_ps(
        _mm256_set1_ps(q.ct),
        _mm256_mul_ps(t, _mm256_add_ps(_mm256_add_ps(_mm256_set1_ps(q.B0), _mm256_mul_ps(_mm256_set1_ps(q.Bu), u)),
                                       _mm256_mul_ps(_mm256_set1_ps(q.Bv), v))));
    ok = _mm256_andnot_ps(_mm256_or_ps(cmp_lt(r, zero), cmp_gt(r, _mm256_set1_ps(p.h))), ok);
    for (int h = p.hole_begin; h < p.hole_end && _mm256_movemask_ps(ok) != 0; ++h) {
      const KRect& c = k.holes[h];
      const __m256 in = _mm256_and_ps(
          _mm256_and_ps(cmp_ge(s, _mm256_set1_ps(c.s0)), cmp_le(s, _mm256_set1_ps(c.s1))),
          _mm256_and_ps(cmp_ge(r, _mm256_set1_ps(c.t0)), cmp_le(r, _mm256_set1_ps(c.t1))));
      ok = _mm256_andnot_ps(in, ok);
    }
    best = _mm256_blendv_ps(best, t, ok);
    bt = _mm256_blendv_ps(bt, t, ok);
    bs = _mm256_blendv_ps(bs, s, ok);
    br = _mm256_blendv_ps(br, r, ok);
    bnd = _mm256_blendv_ps(bnd, nd, ok);
    bpanel = _mm256_castps_si256(
        _mm256_blendv_ps(_mm256_castsi256_ps(bpanel), _mm256_castsi256_ps(_mm256_set1_epi32(pi)), ok));
  }
  _mm256_storeu_ps(ot, bt);
  _mm256_storeu_ps(os, bs);
  _mm256_storeu_ps(orr, br);
  _mm256_storeu_ps(ond, bnd);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(opanel), bpanel);
}

void trace_avx2_kernel(const RenderTables& k, const std::uint16_t* list, std::size_t list_n,
                       const Rays& rays, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    trace8(k, list, list_n, rays.u + i, rays.v + i, rays.t + i, rays.s + i, rays.r + i, rays.nd + i,
           rays.panel + i);
  }
  if (i == n) return;
  // The tail through 8-lane scratch; the spare lanes trace a harmless ray at (0, 0).
  const std::size_t m = n - i;
  float u[8] = {}, v[8] = {}, t[8], s[8], r[8], nd[8];
  std::uint32_t panel[8];
  std::copy_n(rays.u + i, m, u);
  std::copy_n(rays.v + i, m, v);
  trace8(k, list, list_n, u, v, t, s, r, nd, panel);
  std::copy_n(t, m, rays.t + i);
  std::copy_n(s, m, rays.s + i);
  std::copy_n(r, m, rays.r + i);
  std::copy_n(nd, m, rays.nd + i);
  std::copy_n(panel, m, rays.panel + i);
}

// Per-level constants of TextureTile::bilinear, in its float arithmetic.
struct Levels {
  alignas(32) float inv[TextureTile::kLevels];  // texels per metre x 256
  alignas(32) float off[TextureTile::kLevels];  // (m - 0.5) x 256
  // Level data of both tiles as offsets from tile 0's level 0: [tile * kLevels + level].
  alignas(32) long long base[kTextureTiles * TextureTile::kLevels];
  const std::uint8_t* origin;
};

Levels levels_of(const RenderTables& k) {
  Levels L{};
  L.origin = k.tiles[0]->padded(0);
  for (int l = 0; l < TextureTile::kLevels; ++l) {
    L.inv[l] = k.tiles[0]->inv_texel(l) * 256.0f;
    L.off[l] = (static_cast<float>(TextureTile::kSize >> l) - 0.5f) * 256.0f;
    for (int tile = 0; tile < kTextureTiles; ++tile) {
      L.base[tile * TextureTile::kLevels + l] = static_cast<long long>(
          reinterpret_cast<std::uintptr_t>(k.tiles[tile]->padded(l)) - reinterpret_cast<std::uintptr_t>(L.origin));
    }
  }
  return L;
}

// Four bytes at each lane's texel and at the texel below (the two texels of a row are the low
// two bytes), where lanes read different tiles or levels: 64-bit addresses, 4 lanes a gather.
[[gnu::noinline]] void gather_mixed(const Levels& L, const int* origin, __m256i which, __m256i texel,
                                    __m256i stride, __m256i* top, __m256i* bot) {
  const auto* base = reinterpret_cast<const long long*>(L.base);
  __m128i t[2], b[2];
  for (int h = 0; h < 2; ++h) {
    const __m128i w4 = h ? _mm256_extracti128_si256(which, 1) : _mm256_castsi256_si128(which);
    const __m128i t4 = h ? _mm256_extracti128_si256(texel, 1) : _mm256_castsi256_si128(texel);
    const __m128i s4 = h ? _mm256_extracti128_si256(stride, 1) : _mm256_castsi256_si128(stride);
    const __m256i addr = _mm256_add_epi64(_mm256_i32gather_epi64(base, w4, 8), _mm256_cvtepi32_epi64(t4));
    t[h] = _mm256_i64gather_epi32(origin, addr, 1);
    b[h] = _mm256_i64gather_epi32(origin, _mm256_add_epi64(addr, _mm256_cvtepi32_epi64(s4)), 1);
  }
  *top = _mm256_set_m128i(t[1], t[0]);
  *bot = _mm256_set_m128i(b[1], b[0]);
}

// TextureTile::bilinear for 8 lanes, each with its own tile and level.
[[gnu::always_inline]] inline __m256 bilinear8(const Levels& L, __m256i tile, __m256i level, __m256 s, __m256 t) {
  const __m256 inv = _mm256_permutevar8x32_ps(_mm256_load_ps(L.inv), level);
  const __m256 off = _mm256_permutevar8x32_ps(_mm256_load_ps(L.off), level);
  const __m256i ix = _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(s, inv), off));
  const __m256i iy = _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(t, inv), off));
  const __m256i m = _mm256_srlv_epi32(_mm256_set1_epi32(TextureTile::kSize), level);
  const __m256i mask = _mm256_sub_epi32(m, _mm256_set1_epi32(1));
  const __m256i x0 = _mm256_and_si256(_mm256_srai_epi32(ix, 8), mask);
  const __m256i y0 = _mm256_and_si256(_mm256_srai_epi32(iy, 8), mask);
  const __m256i b255 = _mm256_set1_epi32(255);
  const __m256i wx = _mm256_and_si256(ix, b255), wy = _mm256_and_si256(iy, b255);
  const __m256i stride = _mm256_add_epi32(m, _mm256_set1_epi32(1));
  const __m256i texel = _mm256_add_epi32(_mm256_mullo_epi32(y0, stride), x0);
  const __m256i which = _mm256_add_epi32(_mm256_slli_epi32(tile, 3), level);
  const auto* origin = reinterpret_cast<const int*>(L.origin);
  __m256i tp, bt;
  const int which0 = _mm256_cvtsi256_si32(which);
  if (_mm256_movemask_epi8(_mm256_cmpeq_epi32(which, _mm256_set1_epi32(which0))) == -1) {
    // One tile and level for all lanes (the common case): 32-bit offsets from its data.
    const int* data = reinterpret_cast<const int*>(L.origin + L.base[which0]);
    tp = _mm256_i32gather_epi32(data, texel, 1);
    bt = _mm256_i32gather_epi32(data, _mm256_add_epi32(texel, stride), 1);
  } else {
    tp = bt = _mm256_setzero_si256();
    gather_mixed(L, origin, which, texel, stride, &tp, &bt);
  }

  const __m256i a = _mm256_and_si256(tp, b255), b = _mm256_and_si256(_mm256_srli_epi32(tp, 8), b255);
  const __m256i c = _mm256_and_si256(bt, b255), e = _mm256_and_si256(_mm256_srli_epi32(bt, 8), b255);
  const __m256i top_v = _mm256_add_epi32(_mm256_slli_epi32(a, 8), _mm256_mullo_epi32(_mm256_sub_epi32(b, a), wx));
  const __m256i bot_v = _mm256_add_epi32(_mm256_slli_epi32(c, 8), _mm256_mullo_epi32(_mm256_sub_epi32(e, c), wx));
  const __m256i val = _mm256_add_epi32(_mm256_slli_epi32(top_v, 8), _mm256_mullo_epi32(_mm256_sub_epi32(bot_v, top_v), wy));
  return _mm256_mul_ps(_mm256_cvtepi32_ps(val), _mm256_set1_ps(1.0f / (65536.0f * 255.0f)));
}

// TextureTile::sample for 8 lanes: the level from the footprint, blended in the middle quarter
// of each octave.
inline __m256 sample8(const Levels& L, __m256i tile, __m256 s, __m256 t, __m256 footprint) {
  const __m256 x = std_max(_mm256_mul_ps(footprint, _mm256_set1_ps(1.0f / TextureTile::kTexelM)),
                           _mm256_set1_ps(1e-6f));
  const __m256i bits = _mm256_castps_si256(x);
  const __m256 lod = _mm256_add_ps(
      _mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(127))),
      _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_and_si256(bits, _mm256_set1_epi32(0x7FFFFF))),
                    _mm256_set1_ps(1.0f / 8388608.0f)));
  const __m256 l0 = _mm256_sub_ps(lod, _mm256_set1_ps(0.375f));
  const __m256 lowest = cmp_le(l0, _mm256_setzero_ps());
  const __m256 highest = cmp_ge(l0, _mm256_set1_ps(static_cast<float>(TextureTile::kLevels - 1)));
  const __m256i li = _mm256_cvttps_epi32(l0);
  const __m256 w = _mm256_mul_ps(_mm256_sub_ps(l0, _mm256_cvtepi32_ps(li)), _mm256_set1_ps(4.0f));
  const __m256 upper = cmp_ge(w, _mm256_set1_ps(1.0f));
  const __m256i one = _mm256_set1_epi32(1);
  // The one level a lane reads when it does not blend.
  __m256i level = _mm256_castps_si256(
      _mm256_blendv_ps(_mm256_castsi256_ps(li), _mm256_castsi256_ps(_mm256_add_epi32(li, one)), upper));
  level = _mm256_castps_si256(_mm256_blendv_ps(
      _mm256_castsi256_ps(level), _mm256_castsi256_ps(_mm256_set1_epi32(TextureTile::kLevels - 1)), highest));
  level = _mm256_castps_si256(
      _mm256_blendv_ps(_mm256_castsi256_ps(level), _mm256_castsi256_ps(_mm256_setzero_si256()), lowest));
  // Only lanes without a hit can hold garbage here; the mask keeps their reads inside the tile.
  level = _mm256_and_si256(level, _mm256_set1_epi32(TextureTile::kLevels - 1));
  const __m256 blend = _mm256_andnot_ps(_mm256_or_ps(_mm256_or_ps(lowest, highest), upper),
                                        _mm256_castsi256_ps(_mm256_set1_epi32(-1)));
  const __m256 a = bilinear8(L, tile, level, s, t);
  if (_mm256_movemask_ps(blend) == 0) return a;
  const __m256i next = _mm256_castps_si256(
      _mm256_blendv_ps(_mm256_castsi256_ps(level), _mm256_castsi256_ps(_mm256_add_epi32(li, one)), blend));
  const __m256 b = bilinear8(L, tile, next, s, t);
  return _mm256_blendv_ps(a, _mm256_add_ps(a, _mm256_mul_ps(w, _mm256_sub_ps(b, a))), blend);
}

void shade8(const RenderTables& k, const Levels& L, const float* pu, const float* pv, const float* pt,
            const float* ps, const float* pr, const float* pnd, const std::uint32_t* ppanel,
            const std::int32_t* pmat, float* out) {
  const __m256i panel = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(ppanel));
  const __m256 miss = _mm256_castsi256_ps(_mm256_cmpeq_epi32(panel, _mm256_set1_epi32(static_cast<int>(kNoHit))));
  // Missed lanes read panel 0 and material 0 (resolve() sets it) and are replaced at the end.
  const __m256i pidx = _mm256_andnot_si256(_mm256_castps_si256(miss), panel);
  const __m256i mat = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(pmat));
  static_assert(sizeof(KPanel) % 4 == 0 && sizeof(KMaterial) % 4 == 0);
  __m256 tex_s, tex_t, shade, gain, lo, range, inv_scale;
  __m256i tile;
  const int p0 = _mm256_cvtsi256_si32(pidx), m0 = _mm256_cvtsi256_si32(mat);
  if (_mm256_movemask_epi8(_mm256_and_si256(_mm256_cmpeq_epi32(pidx, _mm256_set1_epi32(p0)),
                                            _mm256_cmpeq_epi32(mat, _mm256_set1_epi32(m0)))) == -1) {
    // One panel and material for all lanes (most of an image): broadcasts, not gathers.
    const KPanel& p = k.panels[p0];
    const KMaterial& mt = k.materials[m0];
    tex_s = _mm256_set1_ps(p.tex_s);
    tex_t = _mm256_set1_ps(p.tex_t);
    shade = _mm256_set1_ps(p.shade);
    gain = _mm256_set1_ps(p.gain);
    lo = _mm256_set1_ps(mt.lo);
    range = _mm256_set1_ps(mt.range);
    inv_scale = _mm256_set1_ps(mt.inv_scale);
    tile = _mm256_set1_epi32(mt.tile);
  } else {
    const __m256i prow = _mm256_mullo_epi32(pidx, _mm256_set1_epi32(sizeof(KPanel) / 4));
    const __m256i mrow = _mm256_mullo_epi32(mat, _mm256_set1_epi32(sizeof(KMaterial) / 4));
    const float* P = reinterpret_cast<const float*>(k.panels);
    const float* M = reinterpret_cast<const float*>(k.materials);
    tex_s = _mm256_i32gather_ps(P + offsetof(KPanel, tex_s) / 4, prow, 4);
    tex_t = _mm256_i32gather_ps(P + offsetof(KPanel, tex_t) / 4, prow, 4);
    shade = _mm256_i32gather_ps(P + offsetof(KPanel, shade) / 4, prow, 4);
    gain = _mm256_i32gather_ps(P + offsetof(KPanel, gain) / 4, prow, 4);
    lo = _mm256_i32gather_ps(M + offsetof(KMaterial, lo) / 4, mrow, 4);
    range = _mm256_i32gather_ps(M + offsetof(KMaterial, range) / 4, mrow, 4);
    inv_scale = _mm256_i32gather_ps(M + offsetof(KMaterial, inv_scale) / 4, mrow, 4);
    tile = _mm256_i32gather_epi32(reinterpret_cast<const int*>(M) + offsetof(KMaterial, tile) / 4, mrow, 4);
  }

  const __m256 u = _mm256_loadu_ps(pu), v = _mm256_loadu_ps(pv), t = _mm256_loadu_ps(pt);
  const __m256 inv_f = _mm256_set1_ps(k.inv_f);
  const __m256 x = _mm256_mul_ps(_mm256_sub_ps(u, _mm256_set1_ps(k.cx)), inv_f);
  const __m256 y = _mm256_mul_ps(_mm256_sub_ps(v, _mm256_set1_ps(k.cy)), inv_f);
  const __m256 len = _mm256_add_ps(
      _mm256_set1_ps(1.0f),
      _mm256_mul_ps(_mm256_set1_ps(0.5f), _mm256_add_ps(_mm256_mul_ps(x, x), _mm256_mul_ps(y, y))));
  const __m256 abs_nd = _mm256_and_ps(_mm256_loadu_ps(pnd), _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFFFFFF)));
  const __m256 q = _mm256_div_ps(std_max(abs_nd, _mm256_set1_ps(0.02f)), len);
  __m256 rs = _mm256_castsi256_ps(
      _mm256_sub_epi32(_mm256_set1_epi32(0x5F3759DF), _mm256_srli_epi32(_mm256_castps_si256(q), 1)));
  rs = _mm256_mul_ps(rs, _mm256_sub_ps(_mm256_set1_ps(1.5f),
                                       _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f), q), rs), rs)));
  const __m256 footprint = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(t, len), rs), inv_f);
  const __m256 ss = _mm256_add_ps(_mm256_mul_ps(_mm256_loadu_ps(ps), inv_scale), tex_s);
  const __m256 st = _mm256_add_ps(_mm256_mul_ps(_mm256_loadu_ps(pr), inv_scale), tex_t);
  const __m256 tv = sample8(L, tile, ss, st, _mm256_mul_ps(footprint, inv_scale));
  const __m256 value = _mm256_add_ps(_mm256_mul_ps(_mm256_add_ps(lo, _mm256_mul_ps(range, tv)), gain), shade);
  _mm256_storeu_ps(out, _mm256_blendv_ps(value, _mm256_set1_ps(k.background), miss));
}

void shade_avx2_kernel(const RenderTables& k, const Rays& rays, std::size_t n, float* out) {
  const Levels L = levels_of(k);
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    shade8(k, L, rays.u + i, rays.v + i, rays.t + i, rays.s + i, rays.r + i, rays.nd + i, rays.panel + i,
           rays.material + i, out + i);
  }
  if (i == n) return;
  // The tail through 8-lane scratch: spare lanes are misses.
  const std::size_t m = n - i;
  float u[8] = {}, v[8] = {}, t[8] = {}, s[8] = {}, r[8] = {}, nd[8] = {}, o[8];
  std::uint32_t panel[8];
  std::int32_t mat[8] = {};
  std::fill_n(panel, 8, kNoHit);
  std::copy_n(rays.u + i, m, u);
  std::copy_n(rays.v + i, m, v);
  std::copy_n(rays.t + i, m, t);
  std::copy_n(rays.s + i, m, s);
  std::copy_n(rays.r + i, m, r);
  std::copy_n(rays.nd + i, m, nd);
  std::copy_n(rays.panel + i, m, panel);
  std::copy_n(rays.material + i, m, mat);
  shade8(k, L, u, v, t, s, r, nd, panel, mat, o);
  std::copy_n(o, m, out + i);
}

}  // namespace

bool cpu_has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}

TraceKernel trace_avx2() { return cpu_has_avx2() ? trace_avx2_kernel : nullptr; }
ShadeKernel shade_avx2() { return cpu_has_avx2() ? shade_avx2_kernel : nullptr; }

#else

bool cpu_has_avx2() { return false; }
TraceKernel trace_avx2() { return nullptr; }
ShadeKernel shade_avx2() { return nullptr; }

#endif

}  // namespace stereohil::world::detail
