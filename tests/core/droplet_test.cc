#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "stereohil/core/droplet.h"
#include "stereohil/core/fmath.h"
#include "stereohil/core/stereo.h"
#include "test_images.h"

namespace stereohil::core {
namespace {

using testing::Image;

DisparityMap g_map;
StereoWorkspace g_ws;
Droplet g_droplet;

// Droplet membership straight from its definition (droplet.h), independent of the table code:
// disk of radius r + margin around (-dir * r, D), or within margin of the segment (0,0)-(0,D),
// and |Y| <= half_height.
bool inside_droplet(const Params& p, double X, double Y, double Z, int dir) {
  const double r = p.speed_mps / p.avoid_rate_rps;
  const double R = r + p.margin_m;
  const double D = p.speed_mps * p.reaction_time_s;
  if (std::abs(Y) > p.half_height_m) return false;
  const double cx = -dir * r;
  if ((X - cx) * (X - cx) + (Z - D) * (Z - D) < R * R) return true;
  const double zc = std::clamp(Z, 0.0, double(D));
  return X * X + (Z - zc) * (Z - zc) < p.margin_m * p.margin_m;
}

double disparity_at(const Params& p, double Z) { return p.focal_px * p.baseline_m / Z; }

proto::DropletOutput wall_frame(const testing::SmoothTexture& tex, const Params& p, double Z, bool fresh) {
  Image l, r;
  testing::render_pair(tex, disparity_at(p, Z), &l, &r);
  compute_disparity(l.data(), r.data(), p, &g_ws, &g_map);
  if (fresh) g_droplet.configure(p);
  return g_droplet.update(g_map);
}

// The two 1-D tables give exactly the per-pixel threshold of the full geometry.
TEST(Droplet, SeparableTableEqualsThePerPixelThreshold) {
  for (float margin : {0.3f, 0.1f, 0.6f}) {
    Params p;
    p.margin_m = margin;
    p.half_height_m = margin + 0.1f;
    DropletTable table;
    build_droplet_table(p, &table);
    const float fb = p.focal_px * p.baseline_m * static_cast<float>(kDisparityScale);
    for (int v = 0; v < kHeight; ++v) {
      for (int u = 0; u < kWidth; ++u) {
        const float z = droplet_exit_depth(p, static_cast<float>(u), static_cast<float>(v), 1);
        ASSERT_GT(z, 0.0f);
        const float d = fb / z;
        const auto expected = d >= 65534.0f ? std::uint16_t{65534} : static_cast<std::uint16_t>(round_to_int(d));
        ASSERT_EQ(table.at(u, v), expected) << "u " << u << " v " << v << " margin " << margin;
      }
    }
  }
}

TEST(Droplet, TableMatchesGeometry) {
  Params p;
  g_droplet.configure(p);
  const double f = p.focal_px;
  int checked = 0, disagree = 0;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const std::uint16_t t = g_droplet.table().at(u, v);
      ASSERT_EQ(g_droplet.threshold(u, v), t);
      for (double Z = 0.2; Z < 2.0; Z += 0.05) {
        const double d16 = disparity_at(p, Z) * kDisparityScale;
        if (std::abs(d16 - t) <= 1.0) continue;  // rounding band of the table
        const bool by_table = std::lround(d16) > t;
        const bool by_geometry = inside_droplet(p, Z * (u - 63.5) / f, Z * (v - 47.5) / f, Z, +1);
        ++checked;
        disagree += by_table != by_geometry;
      }
    }
  }
  EXPECT_GT(checked, 100000);
  EXPECT_EQ(disagree, 0);
  // Defaults: r = 0.7, R = 1.0, D = 0.28; straight ahead (u = 63.5) the disk ends at
  // D + sqrt(R^2 - r^2) = 0.994 m; exit depths are symmetric in rows about the centre.
  EXPECT_NEAR(droplet_exit_depth(p, 63.5f, 47.5f, 1), 0.28f + std::sqrt(1.0f - 0.49f), 1e-4f);
  EXPECT_NEAR(droplet_exit_depth(p, 10.0f, 20.0f, 1), droplet_exit_depth(p, 10.0f, 75.0f, 1), 1e-5f);
  // Right turn is the mirror image.
  EXPECT_NEAR(droplet_exit_depth(p, 10.0f, 47.5f, 1), droplet_exit_depth(p, 117.0f, 47.5f, -1), 1e-5f);
  // The escape side reaches further than the other.
  EXPECT_GT(droplet_exit_depth(p, 5.0f, 47.5f, 1), droplet_exit_depth(p, 122.0f, 47.5f, 1));
}

// Sweep a fronto-parallel textured wall towards the camera; the first distance at which the
// droplet triggers must be the one the geometry predicts for the points the matcher delivered.
// Tolerance 3 cm: near the trigger (d ~ 5.5 px) the matcher's sub-pixel error (~0.06 px mean on
// such textures, see Stereo.SubPixelErrorBelowQuarterPixel) moves a point by ~1.4 cm in depth,
// the table rounds to 1/32 px (~0.7 cm); the sweep step is 1 cm.
void sweep_and_check(const Params& p, double z_far, double lo, double hi) {
  const testing::SmoothTexture tex(99, 2.0);
  double z_trigger = -1, z_pred = -1;
  const double f = p.focal_px;
  for (double Z = z_far; Z > 0.5; Z -= 0.01) {
    const proto::DropletOutput o = wall_frame(tex, p, Z, true);
    ASSERT_EQ(o.low_texture, 0) << Z;
    int predicted = 0;
    for (int v = 0; v < kHeight; ++v)
      for (int u = 0; u < kWidth; ++u)
        if (g_map.at(u, v) != 0 && inside_droplet(p, Z * (u - 63.5) / f, Z * (v - 47.5) / f, Z, +1)) ++predicted;
    if (z_pred < 0 && predicted > p.inside_threshold) z_pred = Z;
    if (z_trigger < 0 && o.phase == proto::DropletPhase::kAvoiding) {
      z_trigger = Z;
      EXPECT_NEAR(o.turn_rate_rps, p.avoid_rate_rps, 1e-6f);
      EXPECT_GT(o.points_inside, p.inside_threshold);
    }
    if (z_trigger > 0 && z_pred > 0) break;
  }
  std::printf("droplet: geometry predicts the trigger at %.2f m, triggered at %.2f m\n", z_pred, z_trigger);
  ASSERT_GT(z_trigger, 0);
  EXPECT_NEAR(z_trigger, z_pred, 0.03);
  EXPECT_GE(z_trigger, lo);
  EXPECT_LE(z_trigger, hi);
}

TEST(Droplet, WallTriggersAtGeometricDistance) {
  // Defaults: the droplet reaches D + R = 1.28 m on the turn side, just at the image edge.
  sweep_and_check(Params{}, 2.0, 1.15, 1.29);
}

TEST(Droplet, WallTriggersAtGeometricDistanceOtherParams) {
  Params p;
  p.speed_mps = 0.5f;       // r = 0.25, R = 0.45, D = 0.3: reach 0.75 m, well inside the view
  p.avoid_rate_rps = 2.0f;
  p.margin_m = 0.2f;
  p.reaction_time_s = 0.6f;
  sweep_and_check(p, 1.5, 0.6, 0.76);
}

TEST(Droplet, OpenSpaceDoesNotTrigger) {
  const testing::SmoothTexture tex(98, 2.0);
  Params p;
  g_droplet.configure(p);
  for (double Z : {4.0, 3.0, 2.0, 1.6}) {
    const proto::DropletOutput o = wall_frame(tex, p, Z, false);
    EXPECT_EQ(o.phase, proto::DropletPhase::kStraight) << Z;
    EXPECT_EQ(o.turn_rate_rps, 0.0f);
    EXPECT_EQ(o.points_inside, 0) << Z;
    EXPECT_EQ(o.low_texture, 0);
    EXPECT_GE(o.matches_left, p.min_side_matches);
    EXPECT_GE(o.matches_right, p.min_side_matches);
  }
}

TEST(Droplet, LowTextureTriggers) {
  Params p;
  g_droplet.configure(p);
  Image blank;
  for (auto& v : blank.px) v = 120;
  compute_disparity(blank.data(), blank.data(), p, &g_ws, &g_map);
  const proto::DropletOutput o = g_droplet.update(g_map);
  EXPECT_EQ(o.phase, proto::DropletPhase::kAvoiding);
  EXPECT_EQ(o.low_texture, 1);
  EXPECT_EQ(o.turn_direction, 1);
  EXPECT_FLOAT_EQ(o.turn_rate_rps, p.avoid_rate_rps);
  // Texture on one half only is still too little to judge the other half.
  const testing::SmoothTexture tex(97, 2.0);
  Image l, r;
  testing::render_pair(tex, disparity_at(p, 3.0), &l, &r);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 64; x < kWidth; ++x) l.at(x, y) = r.at(x, y) = 120;
  compute_disparity(l.data(), r.data(), p, &g_ws, &g_map);
  const proto::DropletOutput half = g_droplet.update(g_map);
  EXPECT_EQ(half.low_texture, 1);
  EXPECT_LT(half.matches_right, p.min_side_matches);
  EXPECT_EQ(half.phase, proto::DropletPhase::kAvoiding);
}

TEST(Droplet, ClearsAfterClearFrames) {
  const testing::SmoothTexture tex(96, 2.0);
  for (std::uint8_t clear : {std::uint8_t{3}, std::uint8_t{5}, std::uint8_t{1}}) {
    Params p;
    p.clear_frames = clear;
    g_droplet.configure(p);
    EXPECT_EQ(wall_frame(tex, p, 0.8, false).phase, proto::DropletPhase::kAvoiding);
    for (int k = 1; k <= clear; ++k) {
      const proto::DropletOutput o = wall_frame(tex, p, 3.0, false);
      if (k < clear) {
        EXPECT_EQ(o.phase, proto::DropletPhase::kClearing) << int(clear) << " " << k;
        EXPECT_FLOAT_EQ(o.turn_rate_rps, p.avoid_rate_rps);
      } else {
        EXPECT_EQ(o.phase, proto::DropletPhase::kStraight) << int(clear) << " " << k;
        EXPECT_EQ(o.turn_rate_rps, 0.0f);
      }
    }
    // An obstacle during CLEARING restarts the count.
    if (clear >= 3) {
      wall_frame(tex, p, 0.8, false);
      wall_frame(tex, p, 3.0, false);
      EXPECT_EQ(wall_frame(tex, p, 0.8, false).phase, proto::DropletPhase::kAvoiding);
      EXPECT_EQ(wall_frame(tex, p, 3.0, false).phase, proto::DropletPhase::kClearing);
    }
  }
}


TEST(Droplet, EscalatesToTheFastestTurnOnceTheCircleStaysBlocked) {
  const testing::SmoothTexture tex(95, 2.0);
  Params p;
  g_droplet.configure(p);
  // Half the field of view, atan(64 / 116.9) = 0.50 rad, at 1 rad/s and 26 Hz: 13 frames.
  EXPECT_EQ(g_droplet.escalate_frames(), 13);
  for (int round = 0; round < 2; ++round) {
    for (int k = 1; k <= 20; ++k) {
      const proto::DropletOutput o = wall_frame(tex, p, 0.8, false);
      ASSERT_EQ(o.phase, proto::DropletPhase::kAvoiding) << k;
      EXPECT_FLOAT_EQ(o.turn_rate_rps, k < 13 ? p.avoid_rate_rps : p.max_turn_rate_rps) << round << " " << k;
    }
    // One clear frame ends the escalation: CLEARING turns at the nominal rate, and the next
    // blocked stretch counts its 13 frames afresh.
    const proto::DropletOutput c = wall_frame(tex, p, 3.0, false);
    EXPECT_EQ(c.phase, proto::DropletPhase::kClearing);
    EXPECT_FLOAT_EQ(c.turn_rate_rps, p.avoid_rate_rps);
  }
  // Another airframe and nominal rate: round(0.50 / 0.5 / 0.05) = 20 frames.
  p.avoid_rate_rps = 0.5f;
  p.max_turn_rate_rps = 2.5f;
  p.frame_period_s = 0.05f;
  g_droplet.configure(p);
  EXPECT_EQ(g_droplet.escalate_frames(), 20);
}

// The path tube straight from its definition (droplet.h "Path points"), in the table's own
// disparity units: a match of value dv at (u, v) lies at Z = f B 16 / dv.
bool inside_path(const Params& p, int u, int v, int dv) {
  const double Z = p.focal_px * p.baseline_m * kDisparityScale / dv;
  const double X = (u - 63.5) * Z / p.focal_px, Y = (v - 47.5) * Z / p.focal_px;
  const double reach = p.speed_mps * p.reaction_time_s + p.speed_mps / p.avoid_rate_rps + p.margin_m;
  return std::abs(X) < p.margin_m && std::abs(Y) < p.half_height_m && Z < reach;
}

TEST(Droplet, PathTableIsTheStraightTube) {
  for (int variant = 0; variant < 2; ++variant) {
    Params p;
    if (variant == 1) {
      p.margin_m = 0.2f;
      p.half_height_m = 0.3f;
      p.avoid_rate_rps = 1.5f;
    }
    // The table the droplet counts with (configure builds it).
    g_droplet.configure(p);
    const DropletTable& t = g_droplet.path_table();
    int inside = 0, boundary = 0;
    for (int v = 0; v < kHeight; ++v)
      for (int u = 0; u < kWidth; ++u)
        for (int dv = 1; dv < 20 * kDisparityScale; ++dv) {
          const bool table_in = dv > t.at(u, v);
          const bool geom_in = inside_path(p, u, v, dv);
          inside += geom_in;
          if (table_in == geom_in) continue;
          // Rounding a threshold to the nearest unit can only flip a value next to it.
          ++boundary;
          ASSERT_NE(inside_path(p, u, v, dv - 1), inside_path(p, u, v, dv + 1)) << u << " " << v << " " << dv;
        }
    EXPECT_GT(inside, 10000) << variant;
    EXPECT_LT(boundary, inside / 50) << variant;
  }
}

TEST(Droplet, PathPointsArePerImageHalfAndOnlyNearTheLine) {
  Params p;
  g_droplet.configure(p);
  const double fb16 = p.focal_px * p.baseline_m * kDisparityScale;
  const auto value_at = [&](double Z) { return static_cast<std::uint16_t>(std::lround(fb16 / Z)); };
  std::fill(std::begin(g_map.value), std::end(g_map.value), std::uint16_t{0});
  // A door post 0.15 m left of the line at 0.8 m (in the tube), three rows of it.
  for (int v = 40; v < 43; ++v) g_map.value[v * kWidth + 42] = value_at(0.8);  // X = -0.15 m
  // In the tube's columns but beyond its reach (1.28 m), or beside it (X = +0.5 m at 1 m): not counted.
  g_map.value[47 * kWidth + 70] = value_at(1.6);
  g_map.value[47 * kWidth + 122] = value_at(1.0);
  // One on the right within the tube: X = +0.09 m at 1.0 m.
  g_map.value[50 * kWidth + 74] = value_at(1.0);
  g_droplet.update(g_map);
  EXPECT_EQ(g_droplet.path_points().left, 3);
  EXPECT_EQ(g_droplet.path_points().right, 1);
  // On the line but high above it (row 0 at 1.2 m: Y = -0.49 m): outside the tube's height.
  std::fill(std::begin(g_map.value), std::end(g_map.value), std::uint16_t{0});
  g_map.value[0 * kWidth + 60] = value_at(1.2);
  g_droplet.update(g_map);
  EXPECT_EQ(g_droplet.path_points().left + g_droplet.path_points().right, 0);
}

// A hand-made map for the free-gap tests: in each listed column bin, `per_row` matches on each
// of rows 44..51 (|Y| < 0.1 m out to 4 m: inside the height band) at depth Z.
struct GapMap {
  const Params p;
  double fb16 = p.focal_px * p.baseline_m * kDisparityScale;
  GapMap() { std::fill(std::begin(g_map.value), std::end(g_map.value), std::uint16_t{0}); }
  std::uint16_t value_at(double Z) const { return static_cast<std::uint16_t>(std::lround(fb16 / Z)); }
  void fill(int bin, double Z, int per_row = 4, int row0 = 44, int rows = 8) {
    for (int v = row0; v < row0 + rows; ++v)
      for (int k = 0; k < per_row; ++k) g_map.value[v * kWidth + bin * kGapBinPx + 1 + 3 * k] = value_at(Z);
  }
  void fill_run(int first, int last, double Z) {
    for (int b = first; b <= last; ++b) fill(b, Z);
  }
  float gap() const {
    DropletTable t;
    build_droplet_table(p, &t);
    return find_free_gap(g_map, t, threshold());
  }
  std::uint16_t threshold() const {
    Droplet d;
    d.configure(p);
    return d.gap_threshold();
  }
};

constexpr float centre_of(float first_bin, float last_bin) {
  return 0.5f * (first_bin + last_bin) * kGapBinPx + 0.5f * (kGapBinPx - 1);
}

TEST(Droplet, FreeGapIsTheWidestRunOfBinsSeenFartherThanTheEscapeCircle) {
  {
    GapMap m;
    // The escape circle's diameter: 2 (0.7 + 0.3) = 2.0 m, f B 16 / 2.0 = 56.1 -> 56.
    EXPECT_EQ(m.threshold(), 56);
    m.fill_run(0, kGapBins - 1, 1.0);
    EXPECT_EQ(m.gap(), kNoGap);  // a wall at 1 m everywhere
    m.fill_run(5, 6, 4.0);
    EXPECT_FLOAT_EQ(m.gap(), centre_of(5, 6));  // 95.5
    // A wider run wins over a nearer-the-centre one; a run of one bin is no gap.
    m.fill_run(1, 3, 4.0);
    EXPECT_FLOAT_EQ(m.gap(), centre_of(1, 3));
    m.fill(2, 1.0);
    EXPECT_FLOAT_EQ(m.gap(), centre_of(5, 6));
    m.fill(5, 1.0);
    EXPECT_EQ(m.gap(), kNoGap);  // bins 1, 3, 6 are free, each alone
  }
  {
    // Of two runs as wide, the one nearer the image centre; just beyond 2 m is free.
    GapMap m;
    m.fill_run(0, kGapBins - 1, 1.0);
    m.fill_run(0, 1, 2.05);
    m.fill_run(4, 5, 3.0);
    EXPECT_FLOAT_EQ(m.gap(), centre_of(4, 5));
    // 1.95 m is nearer than the circle's diameter: not free.
    m.fill(4, 1.95);
    EXPECT_FLOAT_EQ(m.gap(), centre_of(0, 1));
  }
  {
    // Up to kGapNearTolerance near points in a free bin are false matches; one more is an obstacle.
    GapMap m;
    m.fill_run(2, 3, 4.0);
    for (int k = 0; k < kGapNearTolerance; ++k) g_map.value[47 * kWidth + 3 * kGapBinPx + 2 + 3 * k] = m.value_at(0.9);
    EXPECT_FLOAT_EQ(m.gap(), centre_of(2, 3));
    g_map.value[48 * kWidth + 3 * kGapBinPx + 2] = m.value_at(0.9);
    EXPECT_EQ(m.gap(), kNoGap);
  }
  {
    // Nothing seen is not free: fewer than kGapMinMatches matches (a texture-poor or too-near
    // surface), or matches only above the droplet's height band (4 m away on rows 0..7:
    // Y < -0.55 m, beyond the 0.4 m band).
    GapMap m;
    m.fill(2, 4.0, 1, 44, kGapMinMatches - 1);
    m.fill(3, 4.0, 1, 44, kGapMinMatches - 1);
    EXPECT_EQ(m.gap(), kNoGap);
    m.fill(2, 4.0, 1, 44, kGapMinMatches);
    m.fill(3, 4.0, 1, 44, kGapMinMatches);
    EXPECT_FLOAT_EQ(m.gap(), centre_of(2, 3));
    GapMap high;
    high.fill(2, 4.0, 4, 0, 8);
    high.fill(3, 4.0, 4, 0, 8);
    EXPECT_EQ(high.gap(), kNoGap);
  }
}

TEST(Droplet, AnOccupiedDropletSteersAtTheFreeGapInsteadOfTheEscapeTurn) {
  for (const int side : {+1, -1}) {
    GapMap m;
    g_droplet.configure(m.p);
    // A wall at 0.8 m over five bins fills the droplet; three bins on one side see 4 m.
    const int far0 = side > 0 ? 5 : 0;
    for (int b = 0; b < kGapBins; ++b) m.fill(b, b >= far0 && b < far0 + 3 ? 4.0 : 0.8);
    const proto::DropletOutput o = g_droplet.update(g_map);
    ASSERT_EQ(o.phase, proto::DropletPhase::kAvoiding);
    ASSERT_EQ(o.low_texture, 0);
    EXPECT_GT(o.points_inside, m.p.inside_threshold);
    const float u = centre_of(static_cast<float>(far0), static_cast<float>(far0 + 2));
    EXPECT_FLOAT_EQ(g_droplet.gap_column(), u);
    // Gap to the right (u > 63.5): turn right (negative), at heading_gain_per_s x its bearing.
    const double expected = -m.p.heading_gain_per_s * std::atan((u - 63.5) / m.p.focal_px);
    EXPECT_NEAR(o.turn_rate_rps, expected, 1e-3) << side;
    EXPECT_LT(o.turn_rate_rps * static_cast<float>(side), 0.0f) << side;
    EXPECT_EQ(o.turn_direction, 1);  // the escape turn's side is unchanged
  }
  // The rate never exceeds the airframe's fastest turn.
  GapMap m;
  Params fast = m.p;
  fast.heading_gain_per_s = 20.0f;
  g_droplet.configure(fast);
  for (int b = 0; b < kGapBins; ++b) m.fill(b, b >= 6 ? 4.0 : 0.8);
  EXPECT_FLOAT_EQ(g_droplet.update(g_map).turn_rate_rps, -fast.max_turn_rate_rps);
}

TEST(Droplet, TooLittleTextureIsAnEscapeTurnEvenWithAGap) {
  GapMap m;
  g_droplet.configure(m.p);
  // The left half holds 14 matches (< min_side_matches 15), all far: by themselves a free run of
  // bins 0 and 1; the right half a near wall.
  m.fill(0, 4.0, 1, 44, 7);
  m.fill(1, 4.0, 1, 44, 7);
  for (int b = 4; b < kGapBins; ++b) m.fill(b, 0.8);
  const proto::DropletOutput o = g_droplet.update(g_map);
  ASSERT_EQ(o.low_texture, 1);
  EXPECT_EQ(g_droplet.gap_column(), kNoGap);
  EXPECT_FLOAT_EQ(o.turn_rate_rps, m.p.avoid_rate_rps);
}

TEST(Droplet, FramesSteeredAtAGapAreNoFramesOfABlockedCircle) {
  GapMap m;
  g_droplet.configure(m.p);
  const auto blocked = [&](bool with_gap) {
    for (int b = 0; b < kGapBins; ++b) m.fill(b, with_gap && b >= 5 ? 4.0 : 0.8);
    return g_droplet.update(g_map);
  };
  for (int k = 0; k < 30; ++k) ASSERT_LT(std::fabs(blocked(true).turn_rate_rps), m.p.max_turn_rate_rps) << k;
  // The gap closes: the escape turn starts at the nominal rate and escalates 13 frames later.
  for (int k = 1; k <= 14; ++k) {
    const proto::DropletOutput o = blocked(false);
    EXPECT_EQ(g_droplet.gap_column(), kNoGap);
    EXPECT_FLOAT_EQ(o.turn_rate_rps, k < 13 ? m.p.avoid_rate_rps : m.p.max_turn_rate_rps) << k;
  }
}

}  // namespace
}  // namespace stereohil::core
