// The renderer's two hot loops as batch kernels over rays of one screen tile: trace (nearest
// panel hit per ray) and shade (textured, mip-mapped value of each hit). render.cc drives them;
// the portable kernels live there, the AVX2 ones in render_avx2.cc. Every kernel gives the
// portable one's results bit for bit (same float operations in the same order, no FMA
// contraction), so the choice changes speed only. Private to the world module.
#pragma once
#include <cstddef>
#include <cstdint>

#include "texture.h"

namespace stereohil::world::detail {

inline constexpr std::uint32_t kNoHit = 0xFFFFFFFFu;

struct KRect {
  float s0, t0, s1, t1;
};

struct KDecal {
  KRect r;
  int material;
};

struct KMaterial {
  float lo, range, inv_scale;
  int tile;  // index into RenderTables::tiles
};

// A panel in float, with its holes and decals as index ranges.
struct KPanel {
  float w, h;
  float tex_s, tex_t, shade, gain;
  int material;
  int hole_begin, hole_end, decal_begin, decal_end;
};

// Per camera and frame: the panel's plane equations as linear functions of the pixel (u, v).
// With dir(u, v) = F + (u - cx) / f * R + (v - cy) / f * D (unit depth), n.dir = N0 + Nu u + Nv v
// and likewise for the two in-plane axes; cn, cs, ct are the camera centre's panel coordinates.
struct KView {
  float N0, Nu, Nv, A0, Au, Av, B0, Bu, Bv;
  float cn, cs, ct;
  float zmin;  // nearest depth of the panel's visible part: rays that already hit closer stop
};

inline constexpr int kTextureTiles = 2;  // TileKind::kValueNoise, TileKind::kPainted

struct RenderTables {
  const KView* view = nullptr;
  const KPanel* panels = nullptr;
  const KRect* holes = nullptr;
  const KMaterial* materials = nullptr;
  const TextureTile* tiles[kTextureTiles] = {};
  float cx = 0, cy = 0, inv_f = 1;  // the view's principal point and 1 / focal length
  float background = 128;           // value of rays that hit nothing
};

// Structure of arrays over caller-owned storage; `panel` is kNoHit for a ray that hits nothing.
struct Rays {
  float* u;
  float* v;
  float* t;   // depth of the hit (unit-depth ray direction)
  float* s;   // panel coordinates of the hit, m
  float* r;
  float* nd;  // panel normal . ray direction
  std::uint32_t* panel;
  std::int32_t* material;  // resolve()d: the panel's material or its decal's
};

inline Rays offset(const Rays& a, std::size_t k) {
  return {a.u + k, a.v + k, a.t + k, a.s + k, a.r + k, a.nd + k, a.panel + k, a.material + k};
}

// Nearest hit of each of rays[0..n) among the tile's panels `list` (sorted near to far by zmin).
using TraceKernel = void (*)(const RenderTables&, const std::uint16_t* list, std::size_t list_n,
                             const Rays& rays, std::size_t n);
// Value of each ray (background for no hit) into out[0..n); materials must be resolved.
using ShadeKernel = void (*)(const RenderTables&, const Rays& rays, std::size_t n, float* out);

void trace_portable(const RenderTables&, const std::uint16_t* list, std::size_t list_n,
                    const Rays& rays, std::size_t n);
void shade_portable(const RenderTables&, const Rays& rays, std::size_t n, float* out);
// Null where the build or the CPU has no AVX2.
TraceKernel trace_avx2();
ShadeKernel shade_avx2();

}  // namespace stereohil::world::detail
