#include "stereohil/world/render.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "render_kernel.h"
#include "sensor_stage.h"
#include "texture.h"

namespace stereohil::world {
namespace {

using detail::kNoHit;
using detail::KDecal;
using detail::KMaterial;
using detail::KPanel;
using detail::KRect;
using detail::KView;
using detail::Rays;

constexpr int kTile = 16;  // screen tiles of 16 x 16 px hold the panels that may cover them
constexpr double kDecalCellM = 0.2;  // decal grid cells (resolve()): about a door post's width
constexpr std::size_t kDecalGridFrom = 6;  // decals on a panel from which the grid pays
constexpr float kSub[4][2] = {{-0.25f, -0.25f}, {0.25f, -0.25f}, {-0.25f, 0.25f}, {0.25f, 0.25f}};

// Storage behind a Rays view.
struct RayStore {
  std::vector<float> u, v, t, s, r, nd;
  std::vector<std::uint32_t> panel;
  std::vector<std::int32_t> material;
  void resize(std::size_t n) {
    for (auto* a : {&u, &v, &t, &s, &r, &nd}) a->resize(n);
    panel.resize(n);
    material.resize(n);
  }
  Rays rays() {
    return {u.data(), v.data(), t.data(), s.data(), r.data(), nd.data(), panel.data(), material.data()};
  }
};

}  // namespace

namespace detail {

void trace_portable(const RenderTables& k, const std::uint16_t* list, std::size_t list_n,
                    const Rays& rays, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const float u = rays.u[i], v = rays.v[i];
    float best = std::numeric_limits<float>::infinity();
    std::uint32_t hit = kNoHit;
    for (std::size_t j = 0; j < list_n; ++j) {
      const std::uint16_t pi = list[j];
      const KView& q = k.view[pi];
      if (q.zmin >= best) break;
      const float nd = q.N0 + q.Nu * u + q.Nv * v;
      // A hit needs the ray to run towards the plane: nd and cn of opposite sign.
      if (!(q.cn * nd < 0.0f)) continue;
      const float t = -q.cn / nd;
      if (t >= best) continue;
      const KPanel& p = k.panels[pi];
      const float s = q.cs + t * (q.A0 + q.Au * u + q.Av * v);
      if (s < 0.0f || s > p.w) continue;
      const float r = q.ct + t * (q.B0 + q.Bu * u + q.Bv * v);
      if (r < 0.0f || r > p.h) continue;
      bool in_hole = false;
      for (int h = p.hole_begin; h < p.hole_end; ++h) {
        const KRect& c = k.holes[h];
        if (s >= c.s0 && s <= c.s1 && r >= c.t0 && r <= c.t1) {
          in_hole = true;
          break;
        }
      }
      if (in_hole) continue;
      best = t;
      rays.t[i] = t;
      rays.s[i] = s;
      rays.r[i] = r;
      rays.nd[i] = nd;
      hit = pi;
    }
    rays.panel[i] = hit;
    if (hit == kNoHit) rays.t[i] = rays.s[i] = rays.r[i] = rays.nd[i] = 0.0f;
  }
}

void shade_portable(const RenderTables& k, const Rays& rays, std::size_t n, float* out) {
  const TextureTile* const* tiles = k.tiles;
  for (std::size_t i = 0; i < n; ++i) {
    if (rays.panel[i] == kNoHit) {
      out[i] = k.background;
      continue;
    }
    const KPanel& p = k.panels[rays.panel[i]];
    const KMaterial& m = k.materials[rays.material[i]];
    // Pixel footprint on the surface: distance / f, stretched by 1/sqrt(cos(incidence)) (the
    // geometric mean of the two axes of the footprint's ellipse, a compromise between blur and
    // aliasing). With |dir| = L: distance = t L, cos = |nd| / L, so footprint = t L^1.5 / (f
    // sqrt|nd|). The LOD needs only a rough value: one Newton step of the bit-trick inverse
    // square root is plenty.
    const float x = (rays.u[i] - k.cx) * k.inv_f, y = (rays.v[i] - k.cy) * k.inv_f;
    const float len = 1.0f + 0.5f * (x * x + y * y);  // L = sqrt(1 + x^2 + y^2) within 2 %
    const float q = std::max(std::fabs(rays.nd[i]), 0.02f) / len;  // cos(incidence)
    std::uint32_t bits;
    std::memcpy(&bits, &q, sizeof bits);
    bits = 0x5F3759DFu - (bits >> 1);
    float rs;
    std::memcpy(&rs, &bits, sizeof rs);
    rs *= 1.5f - 0.5f * q * rs * rs;  // 1 / sqrt(cos)
    const float footprint = rays.t[i] * len * rs * k.inv_f;
    const float tv = tiles[m.tile]->sample(rays.s[i] * m.inv_scale + p.tex_s,
                                           rays.r[i] * m.inv_scale + p.tex_t,
                                           footprint * m.inv_scale);
    out[i] = (m.lo + m.range * tv) * p.gain + p.shade;
  }
}

}  // namespace detail

struct Renderer::Impl {
  std::vector<KPanel> panels;
  std::vector<KRect> holes;
  std::vector<KDecal> decals;
  std::vector<KMaterial> materials;
  std::vector<KView> view;
  std::vector<std::vector<std::uint16_t>> tiles;
  std::vector<std::uint32_t> ids;
  std::vector<float> values, depth, blurred;
  std::vector<float> vignetting;  // empty: none
  std::vector<std::uint8_t> marks;
  // Primary rays of the whole view, tile by tile: tile k's pixels are [tile_first[k],
  // tile_first[k + 1]), pixel_of maps them to row-major indices. Then the supersample rays.
  RayStore primary, sub;
  // Panels with many decals find a point's decal through a grid of cells about kDecalCellM wide
  // over the panel: cell c's decals are decal_cell_list[decal_cell_first[c] .. decal_cell_first[c + 1]).
  struct DecalGrid {
    int cells = -1;  // first cell, or -1: test the panel's decals in turn
    int nx = 0, ny = 0;
    float inv_cw = 0, inv_ch = 0;
  };
  // The cell of panel coordinate x: monotonic in x (one float multiply, a clamp, a truncation),
  // so a point inside a decal falls in a cell between those of the decal's edges. NaN and
  // out-of-panel points clamp to an edge cell.
  static int decal_cell(float x, float inv, int n) {
    const float c = x * inv;
    return static_cast<int>(c > 0.0f ? (c < static_cast<float>(n - 1) ? c : static_cast<float>(n - 1)) : 0.0f);
  }
  std::vector<DecalGrid> decal_grids;
  std::vector<int> decal_cell_first, decal_cell_list;
  std::vector<std::size_t> tile_first;
  std::vector<std::int32_t> pixel_of;
  std::vector<float> ray_values;  // shaded values of a batch of rays, in ray order
  std::vector<std::int32_t> sub_pixel;
  detail::TraceKernel trace = detail::trace_portable;
  detail::ShadeKernel shade = detail::shade_portable;
  detail::MotionBlurKernel blur = detail::motion_blur;
  detail::ExposeKernel expose = detail::expose;
  float inv_f = 1.0f;
  int tiles_x = 0, tiles_y = 0;

  void prepare(const Scene& scene, const CameraModel& cam, const CameraAxes& ax, Vec3 c);
  detail::RenderTables tables(const CameraModel& cam, const RenderOptions& opt) const;
  // The material each hit shows (its panel's, or the decal's it lies in); returns the pixel id
  // (panel << 8 | decal + 1), which tells the edge antialiasing where surfaces or paint change.
  std::uint32_t resolve(const Rays& rays, std::size_t i) const;
  void render_view(const Scene& scene, const CameraModel& cam, const RenderOptions& opt,
                   const CameraAxes& ax, Vec3 c, const detail::ExposureMotion& motion,
                   float output_gain, std::uint64_t noise_key, std::uint8_t* out, float* disparity);
};

void Renderer::Impl::prepare(const Scene& scene, const CameraModel& cam, const CameraAxes& ax,
                             Vec3 c) {
  const auto& ps = scene.panels();
  view.resize(ps.size());
  for (auto& t : tiles) t.clear();
  const double f = cam.focal_px;
  const double near = 0.01;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const Panel& p = ps[i];
    KView& q = view[i];
    auto lin = [&](Vec3 axis, float* k0, float* ku, float* kv) {
      const double r = dot(axis, ax.right) / f, d = dot(axis, ax.down) / f;
      *k0 = static_cast<float>(dot(axis, ax.forward) - cam.cx * r - cam.cy * d);
      *ku = static_cast<float>(r);
      *kv = static_cast<float>(d);
    };
    lin(p.normal, &q.N0, &q.Nu, &q.Nv);
    lin(p.axis_s, &q.A0, &q.Au, &q.Av);
    lin(p.axis_t, &q.B0, &q.Bu, &q.Bv);
    const Vec3 oc = c - p.origin;
    q.cn = static_cast<float>(dot(p.normal, oc));
    q.cs = static_cast<float>(dot(p.axis_s, oc));
    q.ct = static_cast<float>(dot(p.axis_t, oc));
    if (std::fabs(q.cn) < 1e-6f) continue;  // seen edge-on: covers no pixel

    // Screen bounding box of the panel clipped to z > near (Sutherland-Hodgman, one plane).
    Vec3 cc[4];
    for (int k = 0; k < 4; ++k) {
      const double s = (k == 1 || k == 2) ? p.width : 0.0, t = (k >= 2) ? p.height : 0.0;
      const Vec3 w = p.origin + s * p.axis_s + t * p.axis_t - c;
      cc[k] = {dot(w, ax.right), dot(w, ax.down), dot(w, ax.forward)};
    }
    double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
    int kept = 0;
    auto add = [&](Vec3 q3) {
      const double u = cam.cx + f * q3.x / q3.z, v = cam.cy + f * q3.y / q3.z;
      u0 = std::min(u0, u);
      u1 = std::max(u1, u);
      v0 = std::min(v0, v);
      v1 = std::max(v1, v);
      ++kept;
    };
    for (int k = 0; k < 4; ++k) {
      const Vec3 a = cc[k], b = cc[(k + 1) % 4];
      const bool ia = a.z > near, ib = b.z > near;
      if (ia) add(a);
      if (ia != ib) {
        const double w = (near - a.z) / (b.z - a.z);
        add(a + w * (b - a));
      }
    }
    if (kept == 0) continue;
    double zmin = 1e30;
    for (int k = 0; k < 4; ++k) zmin = std::min(zmin, std::max(cc[k].z, near));
    q.zmin = static_cast<float>(zmin);
    const int tx0 = std::max(0, static_cast<int>(std::floor((u0 - 1.0) / kTile)));
    const int ty0 = std::max(0, static_cast<int>(std::floor((v0 - 1.0) / kTile)));
    const int tx1 = std::min(tiles_x - 1, static_cast<int>(std::floor((std::min(u1, 1e6) + 1.0) / kTile)));
    const int ty1 = std::min(tiles_y - 1, static_cast<int>(std::floor((std::min(v1, 1e6) + 1.0) / kTile)));
    for (int ty = ty0; ty <= ty1; ++ty) {
      for (int tx = tx0; tx <= tx1; ++tx) {
        tiles[static_cast<std::size_t>(ty * tiles_x + tx)].push_back(static_cast<std::uint16_t>(i));
      }
    }
  }
  // Near to far, so that trace() can stop at the first panel that starts behind its best hit.
  for (auto& t : tiles) {
    std::sort(t.begin(), t.end(), [&](std::uint16_t a, std::uint16_t b) {
      return view[a].zmin < view[b].zmin || (view[a].zmin == view[b].zmin && a < b);
    });
  }
}

detail::RenderTables Renderer::Impl::tables(const CameraModel& cam, const RenderOptions& opt) const {
  detail::RenderTables k;
  k.view = view.data();
  k.panels = panels.data();
  k.holes = holes.data();
  k.materials = materials.data();
  k.tiles[0] = &detail::TextureTile::instance(detail::TileKind::kValueNoise);
  k.tiles[1] = &detail::TextureTile::instance(detail::TileKind::kPainted);
  k.cx = static_cast<float>(cam.cx);
  k.cy = static_cast<float>(cam.cy);
  k.inv_f = inv_f;
  k.background = static_cast<float>(opt.background);
  return k;
}

[[gnu::always_inline]] inline std::uint32_t Renderer::Impl::resolve(const Rays& rays, std::size_t i) const {
  const std::uint32_t pi = rays.panel[i];
  if (pi == kNoHit) {
    rays.material[i] = 0;  // any valid index: vector kernels read it before they select the background
    return kNoHit;
  }
  const KPanel& p = panels[pi];
  if (p.decal_begin == p.decal_end) {
    rays.material[i] = p.material;
    return pi << 8;
  }
  const float s = rays.s[i], r = rays.r[i];
  auto inside = [&](int j) {
    const KDecal& d = decals[static_cast<std::size_t>(j)];
    return s >= d.r.s0 && s <= d.r.s1 && r >= d.r.t0 && r <= d.r.t1;
  };
  const DecalGrid& g = decal_grids[pi];
  if (g.cells < 0) {
    for (int j = p.decal_begin; j < p.decal_end; ++j) {
      if (!inside(j)) continue;
      rays.material[i] = decals[static_cast<std::size_t>(j)].material;
      return (pi << 8) | static_cast<std::uint32_t>(j - p.decal_begin + 1);
    }
  } else {
    // The first decal in panel order that holds the point: the cell's list keeps that order,
    // and holds every decal that could.
    const int c = g.cells + decal_cell(r, g.inv_ch, g.ny) * g.nx + decal_cell(s, g.inv_cw, g.nx);
    for (int q = decal_cell_first[static_cast<std::size_t>(c)]; q < decal_cell_first[static_cast<std::size_t>(c) + 1]; ++q) {
      const int j = decal_cell_list[static_cast<std::size_t>(q)];
      if (!inside(j)) continue;
      rays.material[i] = decals[static_cast<std::size_t>(j)].material;
      return (pi << 8) | static_cast<std::uint32_t>(j - p.decal_begin + 1);
    }
  }
  rays.material[i] = p.material;
  return pi << 8;
}

void Renderer::Impl::render_view(const Scene& scene, const CameraModel& cam,
                                 const RenderOptions& opt, const CameraAxes& ax, Vec3 c,
                                 const detail::ExposureMotion& motion, float output_gain,
                                 std::uint64_t noise_key, std::uint8_t* out, float* disparity) {
  prepare(scene, cam, ax, c);
  const detail::RenderTables k = tables(cam, opt);
  const int w = cam.width, hgt = cam.height;
  const std::size_t npx = static_cast<std::size_t>(w * hgt);
  const Rays pr = primary.rays(), sr = sub.rays();
  const std::size_t ntiles = tiles.size();

  // 1. One ray per pixel, tile by tile (a tile's rays share its panel list; `primary` holds the
  //    pixels tile by tile, with their coordinates filled in once): pixel ids and depth, and the
  //    hits for shading.
  for (std::size_t tl = 0; tl < ntiles; ++tl) {
    const auto& list = tiles[tl];
    trace(k, list.data(), list.size(), detail::offset(pr, tile_first[tl]), tile_first[tl + 1] - tile_first[tl]);
  }
  for (std::size_t j = 0; j < npx; ++j) {
    const std::size_t i = static_cast<std::size_t>(pixel_of[j]);
    ids[i] = resolve(pr, j);
    depth[i] = pr.panel[j] == kNoHit ? 0.0f : pr.t[j];
  }

  // 2. Which pixels are supersampled: all (kFull), those at a change of surface or paint
  //    (kEdges), none. Bit 1: differs from a horizontal neighbour (a vertical edge: split the
  //    pixel along x); bit 2: from a vertical neighbour. Two sub-samples for one direction, four
  //    for a corner or everywhere.
  const bool full = opt.antialias == RenderOptions::Antialias::kFull;
  const bool edges = opt.antialias == RenderOptions::Antialias::kEdges;
  // (kFull leaves the pixels that hit nothing at the background, as the other modes do.)
  for (std::size_t i = 0; i < npx; ++i) marks[i] = full && ids[i] != kNoHit ? 3 : 0;
  if (edges) {
    const std::size_t ws = static_cast<std::size_t>(w);
    for (int y = 0; y < hgt; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y * w + x);
        if (x + 1 < w && ids[i] != ids[i + 1]) {
          marks[i] |= 1;
          marks[i + 1] |= 1;
        }
        if (y + 1 < hgt && ids[i] != ids[i + ws]) {
          marks[i] |= 2;
          marks[i + ws] |= 2;
        }
      }
    }
  }

  // 3. Shading: the primary hits, then the supersample rays (which replace them), traced
  //    with their tile's list; each pixel's samples are consecutive and summed in order.
  shade(k, pr, npx, ray_values.data());
  for (std::size_t j = 0; j < npx; ++j) values[static_cast<std::size_t>(pixel_of[j])] = ray_values[j];
  if (full || edges) {
    static constexpr float kX[2][2] = {{-0.25f, 0.0f}, {0.25f, 0.0f}};
    static constexpr float kY[2][2] = {{0.0f, -0.25f}, {0.0f, 0.25f}};
    std::size_t count = 0;
    for (std::size_t tl = 0; tl < ntiles; ++tl) {
      const std::size_t first = count;
      for (std::size_t j = tile_first[tl]; j < tile_first[tl + 1]; ++j) {
        const std::size_t i = static_cast<std::size_t>(pixel_of[j]);
        const int mk = marks[i];
        if (!mk) continue;
        const float (*pat)[2] = mk == 3 ? kSub : (mk == 1 ? kX : kY);
        const int ns = mk == 3 ? 4 : 2;
        for (int q = 0; q < ns; ++q, ++count) {
          sr.u[count] = pr.u[j] + pat[q][0];
          sr.v[count] = pr.v[j] + pat[q][1];
          sub_pixel[count] = static_cast<std::int32_t>(i);
        }
      }
      if (count == first) continue;
      const auto& list = tiles[tl];
      trace(k, list.data(), list.size(), detail::offset(sr, first), count - first);
      for (std::size_t j = first; j < count; ++j) resolve(sr, j);
    }
    shade(k, sr, count, ray_values.data());
    for (std::size_t j = 0; j < count;) {
      const std::size_t i = static_cast<std::size_t>(sub_pixel[j]);
      const int ns = marks[i] == 3 ? 4 : 2;
      float acc = 0;
      for (int q = 0; q < ns; ++q) acc += ray_values[j + static_cast<std::size_t>(q)];
      values[i] = acc / static_cast<float>(ns);  // a power of two: the same as x 0.25 or x 0.5
      j += static_cast<std::size_t>(ns);
    }
  }
  const float* shaded = values.data();
  if (motion.active) {
    blur(motion, cam, values.data(), depth.data(), blurred.data());
    shaded = blurred.data();
  }
  expose(opt.sensor, shaded, vignetting.empty() ? nullptr : vignetting.data(), output_gain, noise_key, w,
         hgt, out);
  if (disparity) {
    const float fb = static_cast<float>(cam.focal_px * cam.baseline_m);
    for (std::size_t i = 0; i < npx; ++i) disparity[i] = depth[i] > 0 ? fb / depth[i] : 0.0f;
  }
}

Renderer::Renderer(const Scene& scene, CameraModel cam, RenderOptions options, std::uint32_t seed)
    : scene_(scene), cam_(cam), opt_(options), seed_(seed), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  // Tile lists hold 16-bit panel indices and pixel ids pack (panel << 8 | decal + 1).
  if (scene.panels().size() > 0xFFFF) throw std::invalid_argument("Renderer: more than 65535 panels");
  for (const Panel& p : scene.panels()) {
    if (p.decals.size() > 254) throw std::invalid_argument("Renderer: more than 254 decals on a panel");
  }
  opt_.sensor.validate();
  m.inv_f = static_cast<float>(1.0 / cam.focal_px);
  for (const Material& mt : scene.materials()) {
    const auto kind = mt.texture == Material::Texture::kPainted ? detail::TileKind::kPainted
                                                                : detail::TileKind::kValueNoise;
    m.materials.push_back({mt.lo, mt.hi - mt.lo, 1.0f / mt.scale, kind == detail::TileKind::kPainted ? 1 : 0});
  }
  for (const Panel& p : scene.panels()) {
    KPanel c;
    c.w = static_cast<float>(p.width);
    c.h = static_cast<float>(p.height);
    c.tex_s = static_cast<float>(p.tex_s);
    c.tex_t = static_cast<float>(p.tex_t);
    c.shade = p.shade;
    c.gain = p.gain;
    c.material = p.material;
    c.hole_begin = static_cast<int>(m.holes.size());
    for (const Rect& r : p.holes) {
      m.holes.push_back({static_cast<float>(r.s0), static_cast<float>(r.t0), static_cast<float>(r.s1),
                         static_cast<float>(r.t1)});
    }
    c.hole_end = static_cast<int>(m.holes.size());
    c.decal_begin = static_cast<int>(m.decals.size());
    for (const Decal& d : p.decals) {
      m.decals.push_back({{static_cast<float>(d.rect.s0), static_cast<float>(d.rect.t0),
                           static_cast<float>(d.rect.s1), static_cast<float>(d.rect.t1)},
                          d.material});
    }
    c.decal_end = static_cast<int>(m.decals.size());
    m.panels.push_back(c);
    Impl::DecalGrid g;
    if (p.decals.size() >= kDecalGridFrom && p.width > 0 && p.height > 0) {
      g.cells = static_cast<int>(m.decal_cell_first.size());
      g.nx = std::clamp(static_cast<int>(std::ceil(p.width / kDecalCellM)), 1, 64);
      g.ny = std::clamp(static_cast<int>(std::ceil(p.height / kDecalCellM)), 1, 64);
      g.inv_cw = static_cast<float>(g.nx / p.width);
      g.inv_ch = static_cast<float>(g.ny / p.height);
      for (int cy = 0; cy < g.ny; ++cy) {
        for (int cx = 0; cx < g.nx; ++cx) {
          m.decal_cell_first.push_back(static_cast<int>(m.decal_cell_list.size()));
          for (int j = c.decal_begin; j < c.decal_end; ++j) {
            const KRect& r = m.decals[static_cast<std::size_t>(j)].r;
            if (cx >= Impl::decal_cell(r.s0, g.inv_cw, g.nx) && cx <= Impl::decal_cell(r.s1, g.inv_cw, g.nx) &&
                cy >= Impl::decal_cell(r.t0, g.inv_ch, g.ny) && cy <= Impl::decal_cell(r.t1, g.inv_ch, g.ny)) {
              m.decal_cell_list.push_back(j);
            }
          }
        }
      }
    }
    m.decal_grids.push_back(g);
  }
  m.decal_cell_first.push_back(static_cast<int>(m.decal_cell_list.size()));
  m.tiles_x = (cam.width + kTile - 1) / kTile;
  m.tiles_y = (cam.height + kTile - 1) / kTile;
  m.tiles.resize(static_cast<std::size_t>(m.tiles_x * m.tiles_y));
  const std::size_t n = static_cast<std::size_t>(cam.width * cam.height);
  m.ids.resize(n);
  m.values.resize(n);
  m.depth.resize(n);
  m.marks.resize(n);
  m.blurred.resize(n);
  m.vignetting = detail::vignetting_table(opt_.sensor, cam);
  m.primary.resize(n);
  m.pixel_of.reserve(n);
  m.tile_first.push_back(0);
  for (int ty = 0; ty < m.tiles_y; ++ty) {
    for (int tx = 0; tx < m.tiles_x; ++tx) {
      const int ye = std::min(cam.height, (ty + 1) * kTile), xe = std::min(cam.width, (tx + 1) * kTile);
      for (int y = ty * kTile; y < ye; ++y) {
        for (int x = tx * kTile; x < xe; ++x) {
          m.primary.u[m.pixel_of.size()] = static_cast<float>(x);
          m.primary.v[m.pixel_of.size()] = static_cast<float>(y);
          m.pixel_of.push_back(y * cam.width + x);
        }
      }
      m.tile_first.push_back(m.pixel_of.size());
    }
  }
  m.sub.resize(4 * n);
  m.ray_values.resize(4 * n);
  m.sub_pixel.resize(4 * n);
  auto use_avx2 = [&m] {
    m.trace = detail::trace_avx2();
    m.shade = detail::shade_avx2();
    m.blur = detail::motion_blur_avx2();
    m.expose = detail::expose_avx2();
  };
  switch (opt_.kernel) {
    case RenderOptions::Kernel::kAuto:
      if (has_kernel(RenderOptions::Kernel::kAvx2)) use_avx2();
      break;
    case RenderOptions::Kernel::kPortable: break;
    case RenderOptions::Kernel::kAvx2:
      if (!has_kernel(RenderOptions::Kernel::kAvx2)) {
        throw std::invalid_argument("Renderer: the AVX2 kernels need an x86-64 build and a CPU with AVX2");
      }
      use_avx2();
      break;
  }
}

bool Renderer::has_kernel(RenderOptions::Kernel kernel) {
  if (kernel != RenderOptions::Kernel::kAvx2) return true;
  return detail::trace_avx2() && detail::shade_avx2() && detail::motion_blur_avx2() && detail::expose_avx2();
}

const char* Renderer::kernel_name() const {
  return impl_->trace == detail::trace_portable ? "portable" : "avx2";
}

Renderer::~Renderer() = default;

void Renderer::render(const Pose& pose, std::uint64_t frame_index, std::uint8_t* left,
                      std::uint8_t* right, float* disparity, const Pose* previous) {
  const CameraAxes ax = camera_axes(pose);
  const SensorModel& sm = opt_.sensor;
  const SensorFrame sf = sensor_frame(sm, seed_, frame_index);
  detail::ExposureMotion still;
  const detail::ExposureMotion ml = previous ? detail::exposure_motion(sm, pose, *previous, 0.0) : still;
  const detail::ExposureMotion mr =
      previous ? detail::exposure_motion(sm, pose, *previous, cam_.baseline_m) : still;
  impl_->render_view(scene_, cam_, opt_, ax, pose.position, ml, static_cast<float>(sf.output_gain[0]),
                     hash_mix(seed_, frame_index, 0), left, disparity);
  // The right image shows the ideal image's row y + shift: the same camera with its principal
  // point `shift` higher. Only the right image moves, and truth is of the left camera.
  CameraModel rc = cam_;
  rc.cy -= sf.right_shift_px;
  impl_->render_view(scene_, rc, opt_, ax, pose.position + cam_.baseline_m * ax.right, mr,
                     static_cast<float>(sf.output_gain[1]), hash_mix(seed_, frame_index, 1), right, nullptr);
}

RenderedPair Renderer::render_frame(const Pose& pose, std::uint64_t frame_index, const Pose* previous) {
  RenderedPair f;
  const std::size_t n = static_cast<std::size_t>(cam_.width * cam_.height);
  f.left.resize(n);
  f.right.resize(n);
  f.truth.disparity.resize(n);
  render(pose, frame_index, f.left.data(), f.right.data(), f.truth.disparity.data(), previous);
  f.truth.pose = pose;
  f.truth.frames = object_truth(scene_, cam_, pose);
  f.truth.obstacle_distance_m = obstacle_distance(scene_, pose);
  return f;
}

std::vector<std::uint16_t> disparity_to_kitti(const std::vector<float>& disparity) {
  std::vector<std::uint16_t> out(disparity.size());
  for (std::size_t i = 0; i < disparity.size(); ++i) {
    const double v = std::round(static_cast<double>(disparity[i]) * 256.0);
    out[i] = static_cast<std::uint16_t>(std::clamp(v, 0.0, 65535.0));
  }
  return out;
}

double obstacle_distance(const Scene& scene, const Pose& pose, double half_width_m,
                         double max_range_m) {
  const Vec3 fwd{std::cos(pose.yaw), std::sin(pose.yaw), 0};
  const Vec3 right{std::sin(pose.yaw), -std::cos(pose.yaw), 0};
  double best = std::numeric_limits<double>::infinity();
  for (int k = -2; k <= 2; ++k) {
    const Vec3 o = pose.position + (half_width_m * k / 2.0) * right;
    if (auto h = scene.raycast(o, fwd, 0.0, max_range_m)) best = std::min(best, h->t);
  }
  return best;
}

std::vector<ObjectTruth> object_truth(const Scene& scene, const CameraModel& cam, const Pose& pose) {
  std::vector<ObjectTruth> out;
  const double fovx = board::kFovXRad, fovy = board::kFovYRad;
  for (std::size_t fi = 0; fi < scene.frames().size(); ++fi) {
    const FrameObject& f = scene.frames()[fi];
    ObjectTruth t;
    t.frame = static_cast<int>(fi);
    t.kind = f.kind;
    t.name = f.name;
    const auto corners = f.centreline_corners(pose.position);
    t.in_front = true;
    t.in_view = true;
    for (int k = 0; k < 4; ++k) {
      const auto p = project(cam, pose, corners[static_cast<std::size_t>(k)]);
      if (!p) {
        t.in_front = t.in_view = false;
        continue;
      }
      t.corners[static_cast<std::size_t>(k)] = {p->x, p->y};
      if (!in_image(cam, p->x, p->y)) t.in_view = false;
    }
    const Vec3 centre = f.base + Vec3{0, 0, 0.5 * f.height};
    t.distance_m = norm(centre - pose.position);
    if (t.in_front) {
      const auto& c = t.corners;
      t.cx = 0.25 * (c[0][0] + c[1][0] + c[2][0] + c[3][0]);
      t.cy = 0.25 * (c[0][1] + c[1][1] + c[2][1] + c[3][1]);
      t.half_width = 0.25 * ((c[1][0] - c[0][0]) + (c[2][0] - c[3][0]));
      t.half_height = 0.25 * ((c[3][1] - c[0][1]) + (c[2][1] - c[1][1]));
      t.bearing_rad = board::bearing_of(t.cx);
      t.elevation_rad = board::elevation_of(t.cy);
      t.width_rad = 2.0 * t.half_width / 128.0 * fovx;
      t.height_rad = 2.0 * t.half_height / 96.0 * fovy;
    }
    // Visibility: centre-line samples on the image whose line of sight reaches the frame itself.
    const auto samples = f.centreline_samples();
    int seen = 0;
    for (const Vec3& s : samples) {
      const auto p = project(cam, pose, s);
      if (!p || !in_image(cam, p->x, p->y)) continue;
      const Vec3 d = s - pose.position;
      const auto h = scene.raycast(pose.position, d, 1e-6, 1.0 + 1e-6);
      if (!h || h->object == f.object || h->t > 1.0 - 0.02 / norm(d)) ++seen;
    }
    t.visible = samples.empty() ? 0.0 : static_cast<double>(seen) / static_cast<double>(samples.size());
    out.push_back(std::move(t));
  }
  return out;
}

}  // namespace stereohil::world
