#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "stereohil/core/board_clock_fake.h"
#include "stereohil/core/pipeline.h"
#include "test_images.h"

namespace stereohil::core {
namespace {

using testing::bits;
using testing::expect_same_gate;
using testing::Image;

// Global, as on the board: constant-initialised, no constructor code.
Pipeline g_pipeline;
Pipeline g_other;

// Bit-for-bit equality of the snake-gate's output: gates, door and the work it took.
void expect_same_gates(const proto::Result& a, const proto::Result& b) {
  EXPECT_EQ(a.gate_pixel_tests, b.gate_pixel_tests);
  EXPECT_EQ(a.gate_budget_exhausted, b.gate_budget_exhausted);
  ASSERT_EQ(a.gate_count, b.gate_count);
  for (std::size_t i = 0; i < proto::kMaxGates; ++i) expect_same_gate(a.gates[i], b.gates[i]);
  EXPECT_EQ(a.door_valid, b.door_valid);
  expect_same_gate(a.door, b.door);
}

// Bit-for-bit equality of everything the pipeline computes (stage times excluded).
void expect_same(const proto::Result& a, const proto::Result& b) {
  EXPECT_EQ(a.stereo_evaluated, b.stereo_evaluated);
  EXPECT_EQ(a.stereo_matched, b.stereo_matched);
  expect_same_gates(a, b);
  EXPECT_EQ(bits(a.droplet.turn_rate_rps), bits(b.droplet.turn_rate_rps));
  EXPECT_EQ(a.droplet.phase, b.droplet.phase);
  EXPECT_EQ(a.droplet.low_texture, b.droplet.low_texture);
  EXPECT_EQ(a.droplet.turn_direction, b.droplet.turn_direction);
  EXPECT_EQ(a.droplet.points_inside, b.droplet.points_inside);
  EXPECT_EQ(a.droplet.matches_left, b.droplet.matches_left);
  EXPECT_EQ(a.droplet.matches_right, b.droplet.matches_right);
  EXPECT_EQ(bits(a.control.turn_rate_rps), bits(b.control.turn_rate_rps));
  EXPECT_EQ(bits(a.control.heading_setpoint_rad), bits(b.control.heading_setpoint_rad));
  EXPECT_EQ(a.control.state, b.control.state);
}

// A short sequence: a door frame on a textured wall at a few distances, then a near wall.
struct Frames {
  Image left[6], right[6];
  Frames() {
    const testing::SmoothTexture tex(61, 2.0);
    for (int i = 0; i < 6; ++i) {
      const double d = 3.0 + 1.5 * i;
      testing::render_pair(tex, d, &left[i], &right[i]);
      for (Image* im : {&left[i], &right[i]}) {
        // Texture is kept bright so the dark frame is the only thing in the door range.
        for (auto& v : im->px) v = static_cast<std::uint8_t>(130 + v / 2);
      }
      const int shift = static_cast<int>(std::lround(d));
      testing::frame(left[i], 40, 20 - i, 79, 85, 4, 40);
      testing::frame(right[i], 40 - shift, 20 - i, 79 - shift, 85, 4, 40);
    }
  }
};

TEST(Pipeline, DeterministicAcrossRunsAndReset) {
  static Frames f;
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  ASSERT_EQ(g_other.configure(Params{}), proto::Status::kOk);
  proto::Result first[6], second[6], third[6];
  for (int i = 0; i < 6; ++i) g_pipeline.process(f.left[i].data(), f.right[i].data(), &first[i]);
  g_pipeline.reset();
  for (int i = 0; i < 6; ++i) g_pipeline.process(f.left[i].data(), f.right[i].data(), &second[i]);
  for (int i = 0; i < 6; ++i) g_other.process(f.left[i].data(), f.right[i].data(), &third[i]);
  for (int i = 0; i < 6; ++i) {
    SCOPED_TRACE(i);
    expect_same(first[i], second[i]);
    expect_same(first[i], third[i]);
  }
  EXPECT_GT(first[0].stereo_matched, 500);
  EXPECT_EQ(first[2].door_valid, 1);
  EXPECT_EQ(first[2].control.state, proto::FlightState::kTrackDoor);  // three doors in a row
  // Re-configuring with the same parameters is also a reset.
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  proto::Result again;
  g_pipeline.process(f.left[0].data(), f.right[0].data(), &again);
  expect_same(first[0], again);
}

TEST(Pipeline, SeedChangesSamplesNotStereo) {
  static Frames f;
  Params p;
  p.seed = 99;
  ASSERT_EQ(g_pipeline.configure(p), proto::Status::kOk);
  proto::Result a;
  g_pipeline.process(f.left[0].data(), f.right[0].data(), &a);
  const GateStats sa = g_pipeline.last_gate_stats();
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  proto::Result b;
  g_pipeline.process(f.left[0].data(), f.right[0].data(), &b);
  const GateStats sb = g_pipeline.last_gate_stats();
  EXPECT_EQ(a.stereo_matched, b.stereo_matched);
  EXPECT_TRUE(sa.skipped_inside != sb.skipped_inside || sa.searches != sb.searches ||
              bits(a.door.cx) != bits(b.door.cx));
}

TEST(Pipeline, FillsStageTimesFromTheClockFacadeAndLeavesCallerFields) {
  static Frames f;
  board_clock_fake_set(1000);
  board_clock_fake_set_step(7);
  board_clock_fake_set_unit(proto::ClockUnit::kInstructions);
  board_clock_fake_set_stack(1234);
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  proto::Result r;
  r.frame_seq = 42;
  r.board_rx_time = 111;
  r.board_done_time = 222;
  g_pipeline.process(f.left[0].data(), f.right[0].data(), &r);
  for (std::size_t s = 0; s < proto::kStageCount; ++s) EXPECT_EQ(r.stage_time[s], 7u) << s;
  EXPECT_EQ(r.clock_unit, proto::ClockUnit::kInstructions);
  EXPECT_EQ(r.stack_high_water_bytes, 1234u);
  EXPECT_EQ(r.frame_seq, 42u);
  EXPECT_EQ(r.board_rx_time, 111u);
  EXPECT_EQ(r.board_done_time, 222u);
  // A clock that jumps by more than 2^32 saturates instead of wrapping.
  board_clock_fake_set_step(std::uint64_t{1} << 33);
  g_pipeline.process(f.left[0].data(), f.right[0].data(), &r);
  EXPECT_EQ(r.stage_time[0], 0xFFFFFFFFu);
  board_clock_fake_set_step(0);
  board_clock_fake_set_stack(0);
}

TEST(Pipeline, ResultMatchesStandAloneStages) {
  static Frames f;
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  proto::Result r;
  g_pipeline.process(f.left[1].data(), f.right[1].data(), &r);
  static DisparityMap map;
  static StereoWorkspace ws;
  const StereoStats st = compute_disparity(f.left[1].data(), f.right[1].data(), Params{}, &ws, &map);
  EXPECT_EQ(st.matched, r.stereo_matched);
  EXPECT_EQ(st.evaluated, r.stereo_evaluated);
  EXPECT_EQ(0, std::memcmp(map.value, g_pipeline.disparity().value, sizeof map.value));
  // The first frame after configure stands for frame_seq 0.
  Xorshift32 rng(frame_seed(Params{}.seed, 0));
  proto::Gate gates[proto::kMaxGates];
  GateWorkspace gate_ws;
  const GateDetection det = detect_gates(f.left[1].data(), Params{}, rng, gates, &gate_ws);
  ASSERT_EQ(det.gate_count, r.gate_count);
  for (std::size_t i = 0; i < det.gate_count; ++i) expect_same_gate(gates[i], r.gates[i]);
  EXPECT_EQ(det.door_found, r.door_valid == 1);
  for (std::size_t i = r.gate_count; i < proto::kMaxGates; ++i) EXPECT_EQ(r.gates[i].sides, 0);
}

// Each frame's samples come from (seed, frame_seq) alone: a frame that uses up the pixel-test
// bound does not reshuffle the next frame's samples, whatever came before.
TEST(Pipeline, AFrameThatExhaustsTheBudgetLeavesTheNextFrameUnchanged) {
  static Frames f;
  static Image dark;  // dark lines 3 px wide every 8 px: every sample on one snakes until the bound
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) dark.at(x, y) = (x % 8 < 3 || y % 8 < 3) ? 50 : 200;
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  ASSERT_EQ(g_other.configure(Params{}), proto::Status::kOk);
  proto::Result a0, a1, b0, b1;
  g_pipeline.process(f.left[1].data(), f.right[1].data(), 40, &a0);
  g_pipeline.process(f.left[2].data(), f.right[2].data(), 41, &a1);
  g_other.process(dark.data(), dark.data(), 40, &b0);
  g_other.process(f.left[2].data(), f.right[2].data(), 41, &b1);
  EXPECT_EQ(b0.gate_budget_exhausted, 1);
  EXPECT_EQ(b0.gate_pixel_tests, kMaxPixelTests);
  EXPECT_EQ(a0.gate_budget_exhausted, 0);
  EXPECT_GT(a0.gate_pixel_tests, 0u);
  EXPECT_LT(a0.gate_pixel_tests, kMaxPixelTests);
  EXPECT_NE(a0.gate_pixel_tests, b0.gate_pixel_tests);
  // Frame 41: the same gates, bit for bit, and the same work.
  expect_same_gates(a1, b1);
  // A stream continued across frames (the core's earlier design) would not have: the two first
  // frames leave the generator in different states.
  Xorshift32 after_door(Params{}.seed), after_dark(Params{}.seed);
  proto::Gate scratch[proto::kMaxGates];
  GateWorkspace ws;
  (void)detect_gates(f.left[1].data(), Params{}, after_door, scratch, &ws);
  (void)detect_gates(dark.data(), Params{}, after_dark, scratch, &ws);
  EXPECT_NE(after_door.state(), after_dark.state());
}

TEST(Pipeline, FrameSeqSelectsTheSampleStream) {
  static Frames f;
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  ASSERT_EQ(g_other.configure(Params{}), proto::Status::kOk);
  proto::Result a, b, c;
  g_pipeline.process(f.left[0].data(), f.right[0].data(), 1234, &a);
  const GateStats sa = g_pipeline.last_gate_stats();
  g_other.process(f.left[4].data(), f.right[4].data(), 0, &c);  // a different history...
  g_other.process(f.left[0].data(), f.right[0].data(), 1234, &b);  // ...same frame and number
  expect_same_gates(a, b);
  g_pipeline.process(f.left[0].data(), f.right[0].data(), 1235, &c);
  const GateStats sc = g_pipeline.last_gate_stats();
  EXPECT_TRUE(sa.skipped_inside != sc.skipped_inside || sa.searches != sc.searches || sa.pixel_tests != sc.pixel_tests)
      << "another frame number draws other samples";
}

TEST(Pipeline, ConfigureRejectsOutOfRangeValues) {
  ASSERT_EQ(g_pipeline.configure(Params{}), proto::Status::kOk);
  auto bad = [](auto mutate) {
    Params p;
    mutate(p);
    return g_pipeline.configure(p);
  };
  EXPECT_EQ(bad([](Params& p) { p.disparity_range = 0; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.disparity_range = 21; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.min_disparity = 21; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.distinct_ratio_q8 = 255; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.subpixel = 2; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.speed_mps = 0; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.avoid_rate_rps = std::numeric_limits<float>::quiet_NaN(); }),
            proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.focal_px = std::numeric_limits<float>::infinity(); }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.n_max_gates = 0; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.n_max_gates = 26; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.gray_min = 120; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.min_fitness = 1.5f; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.door_sides = 5; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.bearing_lpf_alpha = 0; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.frame_period_s = 0; }), proto::Status::kBadValue);
  EXPECT_EQ(bad([](Params& p) { p.traverse_time_s = -1; }), proto::Status::kBadValue);
  // A rejected configure leaves the previous configuration in force.
  EXPECT_EQ(g_pipeline.params().disparity_range, 20);
  EXPECT_TRUE(g_pipeline.configured());
  // Edge values are fine.
  EXPECT_EQ(bad([](Params& p) { p.disparity_range = 20; p.min_disparity = 20; p.seed = 0; p.n_max_gates = 25; }),
            proto::Status::kOk);
}

TEST(Pipeline, ProcessBeforeConfigureUsesDefaults) {
  static Pipeline fresh;  // never configured
  static Frames f;
  proto::Result r;
  fresh.process(f.left[0].data(), f.right[0].data(), &r);
  EXPECT_TRUE(fresh.configured());
  EXPECT_EQ(fresh.params().n_samples, Params{}.n_samples);
  EXPECT_GT(r.stereo_matched, 0);
}

TEST(Pipeline, DeinterleaveSplitsEvenAndOddBytes) {
  static std::uint8_t inter[proto::kFramePairBytes];
  static std::uint8_t l[kPixels], r[kPixels];
  for (std::size_t i = 0; i < proto::kFramePairBytes; ++i) inter[i] = static_cast<std::uint8_t>(i * 7 + (i >> 8));
  deinterleave(inter, l, r);
  for (std::size_t i = 0; i < kPixels; ++i) {
    ASSERT_EQ(l[i], inter[2 * i]);
    ASSERT_EQ(r[i], inter[2 * i + 1]);
  }
}

}  // namespace
}  // namespace stereohil::core
