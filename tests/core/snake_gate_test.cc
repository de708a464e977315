#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "stereohil/core/snake_gate.h"
#include "test_images.h"

namespace stereohil::core {
namespace {

using testing::FrameSides;
using testing::Image;

struct Detection {
  GateDetection det;
  proto::Gate gates[proto::kMaxGates];
  GateWorkspace ws;
};

Detection run(const Image& im, const Params& p = Params{}) {
  Detection r;
  Xorshift32 rng(p.seed);
  r.det = detect_gates(im.data(), p, rng, r.gates, &r.ws);
  return r;
}

void print(const char* what, const Detection& r) {
  std::printf("%s: %zu gates, door %d, samples %u skipped %u searches %u candidates %u replaced %u\n", what,
              r.det.gate_count, r.det.door_found ? 1 : 0, r.det.stats.samples, r.det.stats.skipped_inside,
              r.det.stats.searches, r.det.stats.candidates, r.det.stats.replaced);
  for (std::size_t i = 0; i < r.det.gate_count; ++i) {
    const proto::Gate& g = r.gates[i];
    std::printf("  gate %zu: c=(%.2f, %.2f) hw=%.2f hh=%.2f th=%.3f fit=%.3f sides=%u\n", i, double(g.cx), double(g.cy),
                double(g.half_width), double(g.half_height), double(g.theta), double(g.fitness), g.sides);
  }
}

// Door on a textured wall: posts x 40..43 and 76..79, top bar y 20..23, posts down to y 85.
// Centre lines: x 41.5 and 77.5, y 21.5; the open bottom ends at y 85.
Image door_image(std::uint32_t seed = 7) {
  Image im = testing::wall(seed);
  testing::frame(im, 40, 20, 79, 85, 4, 40);
  return im;
}

TEST(SnakeGate, FindsDoorCentreWithinOnePixel) {
  const Detection r = run(door_image());
  print("door", r);
  ASSERT_TRUE(r.det.door_found);
  EXPECT_NEAR(r.det.door.cx, 59.5f, 1.0f);
  EXPECT_NEAR(r.det.door.cy, (21.5f + 85.0f) / 2.0f, 1.0f);
  EXPECT_NEAR(r.det.door.half_width, 18.0f, 1.0f);  // centre line, not the outer edge (20)
  EXPECT_NEAR(r.det.door.half_height, (85.0f - 21.5f) / 2.0f, 1.0f);
  EXPECT_EQ(r.det.door.sides, 3);
  EXPECT_NEAR(r.det.door.theta, 0.0f, 0.02f);
  EXPECT_GT(r.det.door.fitness, 0.6f);
  // Angles as docs/DESIGN.md "Bearing and elevation".
  const float fovx = 57.4f * 3.14159265f / 180.0f;
  const float fovy = 44.5f * 3.14159265f / 180.0f;
  EXPECT_NEAR(r.det.door.bearing_rad, (r.det.door.cx - 64.0f) / 128.0f * fovx, 1e-6f);
  EXPECT_NEAR(r.det.door.elevation_rad, -(r.det.door.cy - 48.0f) / 96.0f * fovy, 1e-6f);
  EXPECT_NEAR(r.det.door.height_rad, 2.0f * r.det.door.half_height / 96.0f * fovy, 1e-6f);
}

TEST(SnakeGate, DoorFoundForManySeedsAndWalls) {
  for (std::uint32_t seed = 1; seed <= 25; ++seed) {
    Params p;
    p.seed = seed * 2654435761u;
    const Detection r = run(door_image(100 + seed), p);
    ASSERT_TRUE(r.det.door_found) << "seed " << seed;
    EXPECT_EQ(r.det.gate_count, 1u) << "seed " << seed;
    EXPECT_NEAR(r.det.door.cx, 59.5f, 1.0f) << "seed " << seed;
    EXPECT_NEAR(r.det.door.cy, (21.5f + 85.0f) / 2.0f, 1.0f) << "seed " << seed;
  }
}

TEST(SnakeGate, SameGateNeverReportedTwiceAndInsideSamplesSkipped) {
  const Detection r = run(door_image());
  EXPECT_EQ(r.det.gate_count, 1u);
  EXPECT_EQ(r.det.stats.samples, 1000u);
  // The door's grown rectangle covers ~40 x 70 of 128 x 96 px: a large share of later samples.
  EXPECT_GT(r.det.stats.skipped_inside, 100u);
  // Every in-range sample outside the door would start a search; inside ones do not.
  EXPECT_LT(r.det.stats.searches, 60u);
}

TEST(SnakeGate, PointInQuadUsesNonCrossingCornerOrder) {
  Quad q;
  q.c[0] = {10, 10};  // TL
  q.c[1] = {30, 10};  // TR
  q.c[2] = {30, 40};  // BR
  q.c[3] = {10, 40};  // BL
  EXPECT_TRUE(point_in_quad(q, 20, 25));
  EXPECT_TRUE(point_in_quad(q, 11, 39));
  EXPECT_FALSE(point_in_quad(q, 5, 25));
  EXPECT_FALSE(point_in_quad(q, 20, 41));
  // The reference's bow-tie order (TL, TR, BL, BR) would call the centre "outside" here.
  Quad bowtie = q;
  bowtie.c[2] = q.c[3];
  bowtie.c[3] = q.c[2];
  EXPECT_FALSE(point_in_quad(bowtie, 20, 25));
}

TEST(SnakeGate, CrossesSlantedSides) {
  Image im = testing::wall(11);
  // Posts leaning by 6 px over their height, 2 px thick; top bar joins their upper ends.
  testing::line(im, 40, 20, 46, 85, 2, 50);
  testing::line(im, 80, 20, 86, 85, 2, 50);
  testing::fill(im, 40, 19, 81, 20, 50);
  const Detection r = run(im);
  print("slanted", r);
  ASSERT_TRUE(r.det.door_found);
  // Height spans the whole post: the snake followed the slant instead of stopping at the first step.
  EXPECT_NEAR(r.det.door.half_height, (85.0f - 19.5f) / 2.0f, 1.5f);
  EXPECT_NEAR(r.det.door.cx, (43.0f + 83.0f) / 2.0f, 1.0f);
}

TEST(SnakeGate, CrossesOnePixelGap) {
  Image im = door_image(13);
  // One-pixel gap across the left post and the right post at different heights.
  testing::fill(im, 40, 50, 43, 50, 200);
  testing::fill(im, 76, 62, 79, 62, 200);
  const Detection r = run(im);
  print("gap", r);
  ASSERT_TRUE(r.det.door_found);
  EXPECT_NEAR(r.det.door.half_height, (85.0f - 21.5f) / 2.0f, 1.0f);
  EXPECT_NEAR(r.det.door.cy, (21.5f + 85.0f) / 2.0f, 1.0f);
}

TEST(SnakeGate, ClosedDoorIsNotAnOpenDoor) {
  Image im = door_image(17);
  // Door leaf in range (gray 90) filling the opening, ending 3 px above the posts' ends so the
  // frame still has no bottom side: only the centre-line test can reject it.
  testing::fill(im, 44, 24, 75, 82, 90);
  const Detection r = run(im);
  print("closed", r);
  EXPECT_FALSE(r.det.door_found);
  ASSERT_GE(r.det.gate_count, 1u);
  for (std::size_t i = 0; i < r.det.gate_count; ++i) {
    EXPECT_EQ(r.det.side_mask[i], kSideTop | kSideLeft | kSideRight);
    EXPECT_EQ(door_filter(im.data(), Params{}, r.gates[i], r.det.side_mask[i], r.ws), 3);  // centre line
  }
}

TEST(SnakeGate, FilledPlateIsNotADoor) {
  Image im = testing::wall(19);
  testing::fill(im, 40, 20, 79, 85, 60);
  const Detection r = run(im);
  print("plate", r);
  EXPECT_FALSE(r.det.door_found);
}

TEST(SnakeGate, FourSidedWindowIsNotADoor) {
  Image im = testing::wall(23);
  FrameSides s;
  s.bottom = true;
  testing::frame(im, 40, 20, 79, 85, 4, 40, s);
  const Detection r = run(im);
  print("window", r);
  ASSERT_GE(r.det.gate_count, 1u);
  EXPECT_EQ(r.gates[0].sides, 4);
  EXPECT_FALSE(r.det.door_found);
}

TEST(SnakeGate, DarkBoxInFrontOfTheDoorIsNotItsBottomSide) {
  // A dark box hides the lower part of the left post: its top edge runs from past the left post
  // into the opening and closes the frame as a fourth side. Its line goes on past the corner, so
  // it is not the frame's own bottom bar: still a door, centred within the visible frame.
  Image im = door_image();
  testing::fill(im, 24, 64, 66, 95, 45);
  const Detection r = run(im);
  print("occluded door", r);
  ASSERT_TRUE(r.det.door_found);
  EXPECT_NEAR(r.det.door.cx, 59.5f, 1.5f);
  EXPECT_GE(r.det.door.cy, 21.5f);
  EXPECT_LE(r.det.door.cy, 85.0f);
  // A window's bottom bar ends at its corners: not a door (as FourSidedWindowIsNotADoor).
  Image w = testing::wall(23);
  FrameSides s;
  s.bottom = true;
  testing::frame(w, 40, 20, 79, 85, 4, 40, s);
  EXPECT_FALSE(run(w).det.door_found);
}

TEST(SnakeGate, HorizontalSideAtTheBottomIsNotADoor) {
  Image im = testing::wall(29);
  FrameSides s;
  s.top = false;
  s.bottom = true;
  testing::frame(im, 40, 10, 79, 75, 4, 40, s);
  const Detection r = run(im);
  print("u-shape", r);
  ASSERT_GE(r.det.gate_count, 1u);
  EXPECT_EQ(r.gates[0].sides, 3);
  EXPECT_FALSE(r.det.door_found);
}

TEST(SnakeGate, WideShapeIsNotADoor) {
  Image im = testing::wall(31);
  testing::frame(im, 20, 40, 107, 85, 4, 40);  // 3 sides, wider than tall
  const Detection r = run(im);
  print("wide", r);
  ASSERT_GE(r.det.gate_count, 1u);
  EXPECT_EQ(r.gates[0].sides, 3);
  EXPECT_FALSE(r.det.door_found);
}

TEST(SnakeGate, BlankWallFindsNothingAndStopsAtMaxGates) {
  const Detection blank = run(testing::wall(37));
  EXPECT_EQ(blank.det.gate_count, 0u);
  EXPECT_EQ(blank.det.stats.searches, 0u);
  // Many small windows: detection stops at n_max_gates.
  Image im = testing::wall(41);
  FrameSides s;
  s.bottom = true;
  for (int gy = 0; gy < 4; ++gy)
    for (int gx = 0; gx < 6; ++gx) testing::frame(im, 2 + gx * 21, 2 + gy * 23, 2 + gx * 21 + 16, 2 + gy * 23 + 18, 2, 40, s);
  Params p;
  p.n_max_gates = 5;
  const Detection r = run(im, p);
  EXPECT_EQ(r.det.gate_count, 5u);
}

// Dark lines 3 px wide every 8 px both ways on a bright wall: every sample on a line starts a
// search whose snakes run the length of the image.
Image dark_grid() {
  Image im;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) im.at(x, y) = (x % 8 < 3 || y % 8 < 3) ? 50 : 200;
  return im;
}

TEST(SnakeGate, DenseDarkGridIsBoundedByThePixelTestBudget) {
  const Image im = dark_grid();
  const Detection a = run(im);
  EXPECT_EQ(a.det.stats.budget_exhausted, 1);
  EXPECT_EQ(a.det.stats.pixel_tests, kMaxPixelTests);  // a hard bound: the last search is cut short
  EXPECT_LT(a.det.stats.samples, 1000u);
  EXPECT_FALSE(a.det.door_found);
  const Detection b = run(im);
  EXPECT_EQ(a.det.stats.samples, b.det.stats.samples);
  EXPECT_EQ(a.det.gate_count, b.det.gate_count);
  // An ordinary door scene stays far below the budget.
  const Detection d = run(door_image());
  EXPECT_EQ(d.det.stats.budget_exhausted, 0);
  EXPECT_LT(d.det.stats.pixel_tests, kMaxPixelTests / 4);
}

// The first draw (a sample's x) of each frame's stream over 4,096 consecutive frames: uniform
// over the columns and uncorrelated from frame to frame. Seeding xorshift32 with seed ^ frame
// (no mixing) fails both by far, which is why frame_seed hashes.
struct FirstDraws {
  double chi2 = 0;  // against uniform over 128 columns, 127 degrees of freedom
  double lag1 = 0;  // Pearson correlation of frame k's draw with frame k+1's
};
template <class SeedOf>
FirstDraws first_draws(SeedOf seed_of) {
  constexpr int kFrames = 4096;
  std::vector<double> x(kFrames);
  int bins[128] = {};
  for (int k = 0; k < kFrames; ++k) {
    Xorshift32 rng(seed_of(static_cast<std::uint32_t>(k)));
    const std::uint32_t v = rng.below(128);
    x[static_cast<std::size_t>(k)] = v;
    ++bins[v];
  }
  FirstDraws d;
  const double expect = kFrames / 128.0;
  for (int b : bins) d.chi2 += (b - expect) * (b - expect) / expect;
  double mean = 0;
  for (double v : x) mean += v;
  mean /= kFrames;
  double num = 0, den = 0;
  for (int k = 0; k + 1 < kFrames; ++k) num += (x[k] - mean) * (x[k + 1] - mean);
  for (double v : x) den += (v - mean) * (v - mean);
  d.lag1 = den > 0 ? num / den : 1.0;
  return d;
}

TEST(SnakeGate, FrameSeedsOfConsecutiveFramesStartUncorrelatedStreams) {
  for (std::uint32_t seed : {Params{}.seed, 1u, 2u, 0u, 0xFFFFFFFFu}) {
    SCOPED_TRACE(seed);
    const FirstDraws mixed = first_draws([seed](std::uint32_t k) { return frame_seed(seed, k); });
    // chi2(127) exceeds 181 with probability 0.1 %; |r| of 4,096 independent draws exceeds 0.06
    // with probability < 0.01 %.
    EXPECT_LT(mixed.chi2, 181.0);
    EXPECT_LT(std::fabs(mixed.lag1), 0.06);
    const FirstDraws linear = first_draws([seed](std::uint32_t k) { return seed ^ k; });
    EXPECT_GT(linear.chi2, 1000.0) << "seed ^ k was expected to give correlated first draws";
  }
  // The values protocol/PROTOCOL.md quotes for a third implementation.
  EXPECT_EQ(frame_seed(0x2545F491u, 0), 0xD3C13C97u);
  EXPECT_EQ(frame_seed(1, 1), 0xDD1A04C9u);
  // Distinct frames, distinct seeds; never 0 (xorshift's fixed point).
  EXPECT_NE(frame_seed(1, 0), frame_seed(1, 1));
  EXPECT_NE(frame_seed(1, 5), frame_seed(2, 5));
  for (std::uint32_t k = 0; k < 100000; ++k) ASSERT_NE(frame_seed(7, k), 0u);
}

TEST(SnakeGate, SameSeedSameGatesOtherSeedStillFindsDoor) {
  const Image im = door_image(43);
  const Detection a = run(im);
  const Detection b = run(im);
  ASSERT_EQ(a.det.gate_count, b.det.gate_count);
  for (std::size_t i = 0; i < a.det.gate_count; ++i) testing::expect_same_gate(a.gates[i], b.gates[i]);
  Params p;
  p.seed = 12345;
  const Detection c = run(im, p);
  ASSERT_TRUE(c.det.door_found);
  EXPECT_NEAR(c.det.door.cx, a.det.door.cx, 1.0f);
}

// A door image under another exposure: every gray level times `gain`, and darker towards the
// corners (vignetting, relative illumination falling to `corner` there).
Image exposed(const Image& im, double gain, double corner) {
  Image out;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const double dx = (x - 63.5) / 63.5, dy = (y - 47.5) / 47.5;
      const double r2 = (dx * dx + dy * dy) / 2.0;  // 1 at the corner
      const double v = im.at(x, y) * gain * (1.0 - (1.0 - corner) * r2);
      out.at(x, y) = static_cast<std::uint8_t>(std::min(255.0, std::lround(v) * 1.0));
    }
  }
  return out;
}

TEST(SnakeGate, ColourRangeFollowsExposureAndVignetting) {
  // At 0.55 gain with the corners at 0.7, the wall (140..250) drops to 54..138 and much of it
  // into the fixed range 5..108: the fixed range sees a dark blotchy wall, the exposure-following
  // range still sees only the frame (40 -> 15..22).
  const Image im = exposed(door_image(), 0.55, 0.7);
  Params fixed;
  fixed.gray_ratio_q8 = 0;
  const Detection f = run(im, fixed);
  const Detection a = run(im);
  ASSERT_TRUE(a.det.door_found);
  EXPECT_NEAR(a.det.door.cx, 59.5f, 1.0f);
  EXPECT_NEAR(a.det.door.cy, (21.5f + 85.0f) / 2.0f, 1.5f);
  EXPECT_FALSE(f.det.door_found && std::fabs(f.det.door.cx - 59.5f) < 1.0f &&
               std::fabs(f.det.door.half_height - a.det.door.half_height) < 1.0f)
      << "the fixed range should not see this door as cleanly";
  EXPECT_GT(f.det.stats.searches, 4 * a.det.stats.searches) << "the dimmed wall is in the fixed range";
  // Brighter than nominal: the bound stays at gray_max (the range only ever narrows).
  const Detection b = run(exposed(door_image(), 1.25, 1.0));
  ASSERT_TRUE(b.det.door_found);
  EXPECT_NEAR(b.det.door.cx, 59.5f, 1.0f);
}

TEST(SnakeGate, ColourRangeBoundsAreRatioTimesTheLocalBrightLevel) {
  Image im;
  for (auto& v : im.px) v = 200;
  im.at(5, 5) = 250;  // block (0, 0): reaches blocks 0..2 in both directions
  Params p;
  GateWorkspace ws;
  colour_range(im.data(), p, &ws);
  const unsigned near = (p.gray_ratio_q8 * 250u) >> 8, far = (p.gray_ratio_q8 * 200u) >> 8;
  EXPECT_EQ(ws.range_hi[0], std::min<unsigned>(near, p.gray_max));
  EXPECT_EQ(ws.range_hi[2 * kRangeBlockCols + 2], std::min<unsigned>(near, p.gray_max));
  EXPECT_EQ(ws.range_hi[3], std::min<unsigned>(far, p.gray_max));
  EXPECT_EQ(ws.range_hi[3 * kRangeBlockCols], std::min<unsigned>(far, p.gray_max));
  // A dim view: bounds follow it down, never below gray_min.
  for (auto& v : im.px) v = 100;
  colour_range(im.data(), p, &ws);
  EXPECT_EQ(ws.range_hi[40], (p.gray_ratio_q8 * 100u) >> 8);
  for (auto& v : im.px) v = 4;
  colour_range(im.data(), p, &ws);
  EXPECT_EQ(ws.range_hi[40], p.gray_min);
  // Ratio 0: the fixed range.
  p.gray_ratio_q8 = 0;
  colour_range(im.data(), p, &ws);
  for (std::uint8_t b : ws.range_hi) EXPECT_EQ(b, p.gray_max);
}

TEST(SnakeGate, SamplesInsideAFilledAreaStartNoSearch) {
  // A dark square 50 x 50 px on a bright wall, in the fixed range: the samples that fall 7 px or
  // more inside it (replayed from the same stream: x then y per sample) start no search.
  Image im = testing::wall(5);
  testing::fill(im, 39, 23, 88, 72, 50);
  Params fixed;
  fixed.gray_ratio_q8 = 0;
  const Detection r = run(im, fixed);
  Xorshift32 replay(fixed.seed);
  unsigned deep = 0, in_square = 0;
  for (unsigned i = 0; i < r.det.stats.samples; ++i) {
    const int x = static_cast<int>(replay.below(kWidth));
    const int y = static_cast<int>(replay.below(kHeight));
    if (x >= 39 && x <= 88 && y >= 23 && y <= 72) ++in_square;
    if (x >= 39 + 7 && x <= 88 - 7 && y >= 23 + 7 && y <= 72 - 7) ++deep;
  }
  ASSERT_GT(deep, 10u) << r.det.stats.samples << " samples";
  EXPECT_EQ(r.det.stats.skipped_filled + r.det.stats.skipped_inside >= deep, true);
  EXPECT_LE(r.det.stats.searches, in_square - deep) << "only samples near the square's edge search";
  // A dark cabinet (40 x 40 px) beside the door does not hide the door.
  Image c = door_image();
  testing::fill(c, 84, 40, 123, 79, 45);
  const Detection d = run(c);
  ASSERT_TRUE(d.det.door_found);
  EXPECT_NEAR(d.det.door.cx, 59.5f, 1.0f);
}

TEST(SnakeGate, NeighbourOrderFollowsSpec) {
  // Up: (0,-1), (0,-2), (+1,-1), (-1,-1), (+1,-2), (-1,-2), (+2,-2), (-2,-2).
  const std::uint8_t lo = 5, hi = 108;
  auto fresh = [] { return testing::wall(53); };
  {
    Image im = fresh();  // one-pixel gap: (0,-2) jumps it
    im.at(60, 60) = 40;
    im.at(60, 58) = 40;
    im.at(60, 57) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(e.x, 60);
    EXPECT_EQ(e.y, 57);
  }
  {
    Image im = fresh();  // fork: (+1,-1) before (-1,-1)
    im.at(60, 60) = 40;
    im.at(61, 59) = 40;
    im.at(59, 59) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(e.x, 61);
    EXPECT_EQ(e.y, 59);
  }
  {
    Image im = fresh();  // (-1,-1) before (+1,-2)
    im.at(60, 60) = 40;
    im.at(61, 58) = 40;
    im.at(59, 59) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(e.x, 59);
    EXPECT_EQ(e.y, 59);
  }
  {
    Image im = fresh();  // only (-2,-2) left
    im.at(60, 60) = 40;
    im.at(58, 58) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(e.x, 58);
    EXPECT_EQ(e.y, 58);
  }
  {
    Image im = fresh();  // down mirrors dy: (+1,+1) first
    im.at(60, 60) = 40;
    im.at(61, 61) = 40;
    im.at(59, 61) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kDown);
    EXPECT_EQ(e.x, 61);
    EXPECT_EQ(e.y, 61);
  }
  {
    Image im = fresh();  // right is down transposed: (+1,+1) before (+1,-1); gap jump (+2,0)
    im.at(60, 60) = 40;
    im.at(62, 60) = 40;
    im.at(63, 61) = 40;
    im.at(63, 59) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kRight);
    EXPECT_EQ(e.x, 63);
    EXPECT_EQ(e.y, 61);
  }
  {
    Image im = fresh();  // left is up transposed: (-1,+1) before (-1,-1)
    im.at(60, 60) = 40;
    im.at(59, 61) = 40;
    im.at(59, 59) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kLeft);
    EXPECT_EQ(e.x, 59);
    EXPECT_EQ(e.y, 61);
  }
  {
    Image im = fresh();  // after the eight, straight jumps over 2 and 3 px: (0,-3), (0,-4)
    im.at(60, 60) = 40;
    im.at(60, 57) = 40;  // gap of 2
    im.at(60, 53) = 40;  // gap of 3
    im.at(60, 48) = 40;  // gap of 4: not jumped
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(e.x, 60);
    EXPECT_EQ(e.y, 53);
  }
  {
    Image im = fresh();  // every one of the eight comes before a jump
    im.at(60, 60) = 40;
    im.at(58, 58) = 40;
    im.at(60, 57) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(e.x, 58);
    EXPECT_EQ(e.y, 58);
  }
  {
    Image im = fresh();  // jumps turn with the direction: right jumps (+3,0)
    im.at(60, 60) = 40;
    im.at(63, 60) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kRight);
    EXPECT_EQ(e.x, 63);
    EXPECT_EQ(e.y, 60);
  }
  {
    Image im = fresh();  // last, a bar straddling two columns: the pair as dark as one bar pixel
    for (int y = 44; y <= 60; ++y) im.at(60, y) = 40;
    for (int y = 50; y <= 55; ++y) {  // longer than the jumps bridge
      im.at(59, y) = 200;
      im.at(60, y) = 120;  // each half covered: 200 - 0.5 * 160, out of the range 5..108
      im.at(61, y) = 125;
      im.at(62, y) = 200;
    }
    const PointI e = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(e.x, 60);
    EXPECT_EQ(e.y, 44);
    // The same pair between flanks hardly brighter (a wall's texture): not a line.
    for (int y = 50; y <= 55; ++y) im.at(59, y) = im.at(62, y) = 128;
    const PointI w = snake_end(im.data(), lo, hi, 60, 60, SnakeDir::kUp);
    EXPECT_EQ(w.y, 56);
  }
  {
    Image im = fresh();  // stops at the image border
    for (int y = 0; y <= 10; ++y) im.at(5, y) = 40;
    const PointI e = snake_end(im.data(), lo, hi, 5, 10, SnakeDir::kUp);
    EXPECT_EQ(e.x, 5);
    EXPECT_EQ(e.y, 0);
  }
}

}  // namespace
}  // namespace stereohil::core
