#include "texture.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "stereohil/world/math.h"

namespace stereohil::world::detail {
namespace {

float smooth(float x) { return x * x * (3.0f - 2.0f * x); }

// Periodic value noise with `cell` texels per lattice cell over a kSize tile.
void add_octave(std::vector<float>& acc, int cell, float weight, std::uint64_t salt) {
  const int n = TextureTile::kSize;
  const int cells = n / cell;
  std::vector<float> lattice(static_cast<std::size_t>(cells * cells));
  for (int j = 0; j < cells; ++j) {
    for (int i = 0; i < cells; ++i) {
      const std::uint64_t h = hash_mix(salt, static_cast<std::uint64_t>(i), static_cast<std::uint64_t>(j));
      lattice[static_cast<std::size_t>(j * cells + i)] =
          static_cast<float>(h >> 40) / static_cast<float>(1 << 24) * 2.0f - 1.0f;
    }
  }
  for (int y = 0; y < n; ++y) {
    const float fy = (static_cast<float>(y) + 0.5f) / static_cast<float>(cell) - 0.5f;
    const int y0 = static_cast<int>(std::floor(fy));
    const float wy = smooth(fy - static_cast<float>(y0));
    const int j0 = (y0 % cells + cells) % cells, j1 = (j0 + 1) % cells;
    for (int x = 0; x < n; ++x) {
      const float fx = (static_cast<float>(x) + 0.5f) / static_cast<float>(cell) - 0.5f;
      const int x0 = static_cast<int>(std::floor(fx));
      const float wx = smooth(fx - static_cast<float>(x0));
      const int i0 = (x0 % cells + cells) % cells, i1 = (i0 + 1) % cells;
      auto at = [&](int i, int j) { return lattice[static_cast<std::size_t>(j * cells + i)]; };
      const float top = at(i0, j0) + wx * (at(i1, j0) - at(i0, j0));
      const float bot = at(i0, j1) + wx * (at(i1, j1) - at(i0, j1));
      acc[static_cast<std::size_t>(y * n + x)] += weight * (top + wy * (bot - top));
    }
  }
}

}  // namespace

const TextureTile& TextureTile::instance(TileKind kind) {
  static const TextureTile noise(TileKind::kValueNoise);
  if (kind == TileKind::kValueNoise) return noise;
  static const TextureTile painted(TileKind::kPainted);
  return painted;
}

TextureTile::TextureTile(TileKind kind) {
  for (int l = 0; l < kLevels; ++l) inv_texel_[l] = 1.0f / (kTexelM * static_cast<float>(1 << l));
  const int n = kSize;
  std::vector<float> acc(static_cast<std::size_t>(n * n), 0.0f);
  // Feature sizes from 4 to 64 cm: at the board's 0.0078 rad/px that is 2-8 px over the 1-5 m
  // ranges that matter, the band a 5x5 SAD window can lock on to.
  if (kind == TileKind::kPainted) {
    add_octave(acc, 512, 1.0f, 21);
    add_octave(acc, 256, 0.6f, 22);
    add_octave(acc, 128, 0.3f, 23);
  } else {
    add_octave(acc, 64, 0.55f, 11);
    add_octave(acc, 32, 0.85f, 12);
    add_octave(acc, 16, 1.0f, 13);
    add_octave(acc, 8, 0.8f, 14);
    add_octave(acc, 4, 0.45f, 15);
  }
  double sum = 0, sum2 = 0;
  for (float v : acc) {
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  const double mean = sum / static_cast<double>(acc.size());
  const double sd = std::sqrt(std::max(1e-12, sum2 / static_cast<double>(acc.size()) - mean * mean));
  // A soft threshold turns smooth noise into blotches with steep edges: the horizontal gradient
  // peaks that the sparse matcher evaluates (threshold 20 gray levels) become plentiful.
  auto& l0 = level_[0];
  l0.resize(acc.size());
  for (std::size_t i = 0; i < acc.size(); ++i) {
    const double z = (acc[i] - mean) / sd;
    // Painted: linear in the noise (soft shading, no edges), +-2.5 sigma spans the range.
    const double v = kind == TileKind::kPainted ? 0.5 + 0.2 * std::clamp(z, -2.5, 2.5)
                                                : 0.5 + 0.5 * std::tanh(1.5 * z);
    l0[i] = static_cast<std::uint8_t>(std::clamp(std::lround(v * 255.0), 0L, 255L));
  }
  for (int l = 1; l < kLevels; ++l) {
    const int m = n >> l, p = m * 2;
    const auto& src = level_[l - 1];
    auto& dst = level_[l];
    dst.resize(static_cast<std::size_t>(m * m));
    for (int y = 0; y < m; ++y) {
      for (int x = 0; x < m; ++x) {
        auto at = [&](int i, int j) { return static_cast<int>(src[static_cast<std::size_t>(j * p + i)]); };
        const int s = at(2 * x, 2 * y) + at(2 * x + 1, 2 * y) + at(2 * x, 2 * y + 1) +
                      at(2 * x + 1, 2 * y + 1);
        dst[static_cast<std::size_t>(y * m + x)] = static_cast<std::uint8_t>((s + 2) / 4);
      }
    }
  }
  for (int l = 0; l < kLevels; ++l) {
    const int m = n >> l, mask = m - 1;
    const auto& src = level_[l];
    auto& q = padded_[l];
    // The slack lets a 4-byte load at the last texel stay inside the allocation.
    q.assign(static_cast<std::size_t>((m + 1) * (m + 1) + kGatherSlack), 0);
    for (int y = 0; y <= m; ++y) {
      for (int x = 0; x <= m; ++x) {
        q[static_cast<std::size_t>(y * (m + 1) + x)] = src[static_cast<std::size_t>((y & mask) * m + (x & mask))];
      }
    }
  }
}

}  // namespace stereohil::world::detail
