// The shared procedural texture: a periodic multi-octave value-noise tile with a mip pyramid.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace stereohil::world::detail {

// kValueNoise: blotches with steep edges, features 4-64 cm (textured surfaces: the stereo matcher's
// friend). kPainted: smooth shading with features of 1.3-5 m and no edges (a painted wall: roller
// unevenness and light gradients, nothing a 5x5 SAD window can lock on to).
enum class TileKind : std::uint8_t { kValueNoise, kPainted };

class TextureTile {
 public:
  static constexpr int kSize = 1024;         // texels per side at level 0
  static constexpr int kLevels = 8;          // 1024 .. 8
  static constexpr float kTexelM = 0.01f;    // level-0 texel, m: the tile repeats every 10.24 m

  // Built once per process; depends on nothing (seeds move the tile per panel instead).
  static const TextureTile& instance(TileKind kind = TileKind::kValueNoise);

  // Value in [0, 1] at (s, t) metres (s, t >= 0), pre-filtered for a pixel footprint of `footprint_m`
  // (mip-mapped, see sample()).
  float sample(float s, float t, float footprint_m) const;

  // For vector kernels that run sample() themselves (render_avx2.cc): level l, (m + 1) x (m + 1)
  // bytes with m = kSize >> l, followed by kGatherSlack readable bytes, and its texels per metre.
  static constexpr int kGatherSlack = 4;
  const std::uint8_t* padded(int level) const { return padded_[level].data(); }
  float inv_texel(int level) const { return inv_texel_[level]; }

 private:
  explicit TextureTile(TileKind kind);
  float bilinear(int level, float s, float t) const;
  std::vector<std::uint8_t> level_[kLevels];
  // level_ with one wrapped column and row appended: (m + 1) x (m + 1).
  std::vector<std::uint8_t> padded_[kLevels];
  float inv_texel_[kLevels] = {};
};

inline float TextureTile::bilinear(int level, float s, float t) const {
  const int m = kSize >> level;
  // 8-bit fixed-point weights and integer interpolation: one int-to-float conversion. Rows are
  // padded with a wrapped copy of their first texel (and the level with a copy of its first
  // row), so the four neighbours need no wrap test; memory
  // stays at a byte per texel.
  // Callers pass s, t >= 0, so adding one period keeps the coordinate positive and the truncating
  // conversion is a floor.
  const float inv = inv_texel_[level] * 256.0f;
  const float off = (static_cast<float>(m) - 0.5f) * 256.0f;
  const int ix = static_cast<int>(s * inv + off), iy = static_cast<int>(t * inv + off);
  const int mask = m - 1;
  const int x0 = (ix >> 8) & mask, y0 = (iy >> 8) & mask;
  const int wx = ix & 255, wy = iy & 255;
  const std::uint8_t* p = padded_[level].data() + static_cast<std::size_t>(y0 * (m + 1) + x0);
  const int a = p[0], b = p[1], c = p[m + 1], e = p[m + 2];
  const int top = a * 256 + (b - a) * wx, bot = c * 256 + (e - c) * wx;
  return static_cast<float>(top * 256 + (bot - top) * wy) * (1.0f / (65536.0f * 255.0f));
}

inline float TextureTile::sample(float s, float t, float footprint_m) const {
  // Level whose texel matches the footprint. log2 is approximated piecewise-linearly from the
  // float's exponent and mantissa: continuous and monotonic, which is all a LOD needs.
  const float x = std::max(footprint_m * (1.0f / kTexelM), 1e-6f);
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  const float lod = static_cast<float>(static_cast<int>(bits >> 23) - 127) +
                    static_cast<float>(bits & 0x7FFFFFu) * (1.0f / 8388608.0f);
  // Blend two levels only in the middle quarter of each octave: still continuous in the
  // footprint (the two cameras, which see a point with nearly the same footprint, get nearly the
  // same value), but three pixels in four need a single bilinear lookup.
  const float l0 = lod - 0.375f;
  if (l0 <= 0.0f) return bilinear(0, s, t);
  if (l0 >= static_cast<float>(kLevels - 1)) return bilinear(kLevels - 1, s, t);
  const int l = static_cast<int>(l0);
  const float w = (l0 - static_cast<float>(l)) * 4.0f;
  if (w >= 1.0f) return bilinear(l + 1, s, t);
  const float a = bilinear(l, s, t);
  const float b = bilinear(l + 1, s, t);
  return a + w * (b - a);
}

}  // namespace stereohil::world::detail
