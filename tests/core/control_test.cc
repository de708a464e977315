#include <gtest/gtest.h>

#include <cmath>

#include "stereohil/core/control.h"

namespace stereohil::core {
namespace {

using proto::FlightState;

proto::Gate door_with(float bearing, float height) {
  proto::Gate g;
  g.bearing_rad = bearing;
  g.height_rad = height;
  g.sides = 3;
  return g;
}

proto::DropletOutput droplet(float rate = 0.0f, std::int8_t dir = 1) {
  proto::DropletOutput d;
  d.turn_rate_rps = rate;
  d.turn_direction = dir;
  d.phase = rate != 0.0f ? proto::DropletPhase::kAvoiding : proto::DropletPhase::kStraight;
  return d;
}

struct Script {
  Controller c;
  explicit Script(const Params& p) { c.configure(p); }
  proto::ControlOutput door(float bearing, float height, std::int8_t dir = 1) {
    return c.update(true, door_with(bearing, height), droplet(0.0f, dir));
  }
  proto::ControlOutput none(float rate = 0.0f, std::int8_t dir = 1) {
    return c.update(false, proto::Gate{}, droplet(rate, dir));
  }
};

// Full cycle EXPLORE -> TRACK_DOOR -> TRAVERSE -> OFFSET -> EXPLORE with the given numbers.
void full_cycle(const Params& p, int confirm, int traverse_frames, int offset_frames, float offset_angle) {
  Script s(p);
  const float small = p.door_close_height_rad * 0.5f;
  for (int i = 0; i < confirm - 1; ++i) EXPECT_EQ(s.door(0.1f, small).state, FlightState::kExplore) << i;
  EXPECT_EQ(s.door(0.1f, small).state, FlightState::kTrackDoor);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(s.door(0.05f, small).state, FlightState::kTrackDoor);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(s.none().state, FlightState::kTrackDoor);  // no timeout
  const proto::ControlOutput close = s.door(0.0f, p.door_close_height_rad);
  EXPECT_EQ(close.state, FlightState::kTraverse);
  const float held = close.heading_setpoint_rad;
  // TRAVERSE lasts traverse_frames frames including the one that entered it.
  for (int i = 1; i < traverse_frames; ++i) {
    const proto::ControlOutput o = s.door(0.3f, small);  // a smaller door is another one: ignored
    ASSERT_EQ(o.state, FlightState::kTraverse) << i;
    EXPECT_FLOAT_EQ(o.heading_setpoint_rad, held);
  }
  // OFFSET: set-point turned away from the droplet's avoidance direction (+1 = left -> right).
  const proto::ControlOutput off = s.none(0.0f, 1);
  EXPECT_EQ(off.state, FlightState::kOffset);
  EXPECT_NEAR(off.heading_setpoint_rad, held - offset_angle, 1e-5f);
  EXPECT_LT(off.turn_rate_rps, 0.0f);  // turning right
  for (int i = 1; i < offset_frames; ++i) ASSERT_EQ(s.none().state, FlightState::kOffset) << i;
  const proto::ControlOutput back = s.none();
  EXPECT_EQ(back.state, FlightState::kExplore);
  EXPECT_EQ(back.turn_rate_rps, 0.0f);
  // The heading estimate reached the offset set-point (rate limit 1 rad/s, 45 deg in < 1 s).
  EXPECT_NEAR(s.c.heading_estimate(), held - offset_angle, 1e-3f);
}

TEST(Control, DefaultsThreeDetectionsFiveSecondsFortyFiveDegreesOneSecond) {
  Params p;
  Controller c;
  c.configure(p);
  EXPECT_EQ(c.traverse_frames(), 130u);  // 5 s at 26 Hz
  EXPECT_EQ(c.offset_frames(), 26u);     // 1 s
  full_cycle(p, 3, 130, 26, 0.785398f);
}

TEST(Control, ChangedNumbers) {
  Params p;
  p.door_confirm_frames = 5;
  p.traverse_time_s = 2.0f;
  p.offset_angle_rad = 0.5f;
  p.offset_time_s = 0.5f;
  p.frame_period_s = 0.1f;
  p.avoid_rate_rps = 2.0f;
  p.max_turn_rate_rps = 2.0f;
  Controller c;
  c.configure(p);
  EXPECT_EQ(c.traverse_frames(), 20u);
  EXPECT_EQ(c.offset_frames(), 5u);
  full_cycle(p, 5, 20, 5, 0.5f);
}

TEST(Control, DetectionsMustBeConsecutive) {
  Script s{Params{}};
  EXPECT_EQ(s.door(0, 0.2f).state, FlightState::kExplore);
  EXPECT_EQ(s.door(0, 0.2f).state, FlightState::kExplore);
  EXPECT_EQ(s.none().state, FlightState::kExplore);
  EXPECT_EQ(s.door(0, 0.2f).state, FlightState::kExplore);
  EXPECT_EQ(s.door(0, 0.2f).state, FlightState::kExplore);
  EXPECT_EQ(s.door(0, 0.2f).state, FlightState::kTrackDoor);
}

TEST(Control, OffsetOppositeToRightAvoidance) {
  Params p;
  Script s(p);
  for (int i = 0; i < 3; ++i) s.door(0, 0.2f, -1);
  const proto::ControlOutput t = s.door(0, 0.7f, -1);
  ASSERT_EQ(t.state, FlightState::kTraverse);
  for (int i = 1; i < 130; ++i) s.none(0, -1);
  const proto::ControlOutput off = s.none(0, -1);
  ASSERT_EQ(off.state, FlightState::kOffset);
  EXPECT_NEAR(off.heading_setpoint_rad, t.heading_setpoint_rad + p.offset_angle_rad, 1e-5f);
  EXPECT_GT(off.turn_rate_rps, 0.0f);
}

TEST(Control, TrackDoorLowPassAndHeadingLock) {
  Params p;
  Script s(p);
  s.door(0.2f, 0.2f);
  s.door(0.2f, 0.2f);
  // Third detection: TRACK_DOOR, set-point moves alpha of the way to (heading - bearing).
  const proto::ControlOutput o = s.door(0.2f, 0.2f);
  ASSERT_EQ(o.state, FlightState::kTrackDoor);
  EXPECT_NEAR(o.heading_setpoint_rad, -p.bearing_lpf_alpha * 0.2f, 1e-6f);
  // Door to the right (positive bearing) -> turn right (negative rate), deadbeat within the limit.
  EXPECT_NEAR(o.turn_rate_rps, std::max(-p.max_turn_rate_rps, o.heading_setpoint_rad / p.frame_period_s), 1e-5f);
  EXPECT_LT(o.turn_rate_rps, 0.0f);
  // Door lost: the set-point holds and the heading converges on it.
  for (int i = 0; i < 10; ++i) {
    const proto::ControlOutput h = s.none();
    EXPECT_FLOAT_EQ(h.heading_setpoint_rad, o.heading_setpoint_rad);
  }
  EXPECT_NEAR(s.c.heading_estimate(), o.heading_setpoint_rad, 1e-6f);
  // The droplet is ignored while tracking.
  const proto::ControlOutput d = s.none(1.0f);
  EXPECT_EQ(d.state, FlightState::kTrackDoor);
  EXPECT_NEAR(d.turn_rate_rps, 0.0f, 1e-6f);
}


TEST(Control, TraverseFollowsTheSameDoorOnlyAndLimitsToTheFastestTurn) {
  Params p;
  Script s(p);
  for (int i = 0; i < 3; ++i) s.door(0.0f, 0.3f);
  const proto::ControlOutput t = s.door(0.0f, 0.65f);
  ASSERT_EQ(t.state, FlightState::kTraverse);
  // The same door, larger and 0.1 rad to the right: followed through the low-pass.
  float heading = s.c.heading_estimate();
  const proto::ControlOutput a = s.door(0.1f, 0.7f);
  ASSERT_EQ(a.state, FlightState::kTraverse);
  EXPECT_NEAR(a.heading_setpoint_rad, t.heading_setpoint_rad + p.bearing_lpf_alpha * ((heading - 0.1f) - t.heading_setpoint_rad), 1e-6f);
  // Smaller than 0.85 x the last followed (0.7), or more than 0.2 rad away from its bearing: another
  // door (the one facing it across a corridor), ignored.
  EXPECT_FLOAT_EQ(s.door(0.1f, 0.58f).heading_setpoint_rad, a.heading_setpoint_rad);
  EXPECT_FLOAT_EQ(s.door(0.35f, 0.8f).heading_setpoint_rad, a.heading_setpoint_rad);
  EXPECT_FLOAT_EQ(s.door(-0.15f, 0.8f).heading_setpoint_rad, a.heading_setpoint_rad);
  // Just inside both bounds: followed again.
  heading = s.c.heading_estimate();
  const proto::ControlOutput b = s.door(0.25f, 0.6f);
  EXPECT_NEAR(b.heading_setpoint_rad, a.heading_setpoint_rad + p.bearing_lpf_alpha * ((heading - 0.25f) - a.heading_setpoint_rad), 1e-6f);
  // A far door in TRACK_DOOR turns at most at max_turn_rate_rps (1.8 rad/s), not avoid_rate_rps.
  Script f(p);
  for (int i = 0; i < 3; ++i) f.door(-1.5f, 0.3f);
  const proto::ControlOutput o = f.door(-1.5f, 0.3f);
  EXPECT_FLOAT_EQ(o.turn_rate_rps, p.max_turn_rate_rps);
}

TEST(Control, PathPointsSteerOffWhileTheDropletIsOff) {
  Params p;
  const float step = p.max_turn_rate_rps * p.frame_period_s;
  const PathPoints left_post{20, 2}, right_post{1, 15}, few{5, 5}, eleven{6, 5};
  Controller c;
  c.configure(p);
  const proto::Gate small = door_with(0.0f, 0.3f);
  for (int i = 0; i < 3; ++i) c.update(true, small, droplet());
  ASSERT_EQ(c.state(), FlightState::kTrackDoor);
  float sp = c.update(false, proto::Gate{}, droplet()).heading_setpoint_rad;
  // More points on the left: the set-point moves right (negative) by one frame at the fastest turn.
  float next = c.update(false, proto::Gate{}, droplet(), nullptr, left_post).heading_setpoint_rad;
  EXPECT_NEAR(next, sp - step, 1e-6f);
  sp = next;
  next = c.update(false, proto::Gate{}, droplet(), nullptr, right_post).heading_setpoint_rad;
  EXPECT_NEAR(next, sp + step, 1e-6f);
  sp = next;
  // inside_threshold (10) points or fewer: nothing in the path.
  EXPECT_FLOAT_EQ(c.update(false, proto::Gate{}, droplet(), nullptr, few).heading_setpoint_rad, sp);
  EXPECT_NEAR(c.update(false, proto::Gate{}, droplet(), nullptr, eleven).heading_setpoint_rad, sp - step, 1e-6f);
  // TRAVERSE steers off as well.
  const proto::ControlOutput t = c.update(true, door_with(0.0f, 0.7f), droplet());
  ASSERT_EQ(t.state, FlightState::kTraverse);
  EXPECT_NEAR(c.update(false, proto::Gate{}, droplet(), nullptr, right_post).heading_setpoint_rad,
              t.heading_setpoint_rad + step, 1e-6f);
  // A wall across the path (both halves blocked) ends TRAVERSE: EXPLORE, the droplet's again.
  const PathPoints wall{11, 11}, one_side{40, 10};
  EXPECT_EQ(c.update(false, proto::Gate{}, droplet(), nullptr, one_side).state, FlightState::kTraverse);
  const proto::ControlOutput w = c.update(false, proto::Gate{}, droplet(1.0f), nullptr, wall);
  EXPECT_EQ(w.state, FlightState::kExplore);
  EXPECT_GT(w.turn_rate_rps, 0.0f);  // the droplet's turn from this very frame
  // EXPLORE leaves obstacles to the droplet: the path points change nothing there.
  Controller e;
  e.configure(p);
  const proto::ControlOutput x = e.update(false, proto::Gate{}, droplet(), nullptr, left_post);
  EXPECT_EQ(x.state, FlightState::kExplore);
  EXPECT_EQ(x.turn_rate_rps, 0.0f);
  EXPECT_EQ(x.heading_setpoint_rad, 0.0f);
}

TEST(Control, ExploreIntegratesDropletRateAndResets) {
  Params p;
  Script s(p);
  float heading = 0;
  for (int i = 0; i < 20; ++i) {
    const proto::ControlOutput o = s.none(1.0f);
    heading += 1.0f * p.frame_period_s;
    EXPECT_EQ(o.state, FlightState::kExplore);
    EXPECT_FLOAT_EQ(o.turn_rate_rps, 1.0f);
    EXPECT_NEAR(o.heading_setpoint_rad, heading, 1e-5f);
    EXPECT_LE(std::abs(o.heading_setpoint_rad - s.c.heading_estimate()), p.max_heading_error_rad);
  }
  const proto::ControlOutput z = s.none(0.0f);
  EXPECT_EQ(z.turn_rate_rps, 0.0f);
  EXPECT_FLOAT_EQ(z.heading_setpoint_rad, s.c.heading_estimate());
  EXPECT_NEAR(s.c.heading_estimate(), heading, 1e-5f);
}

TEST(Control, ResetRestoresInitialState) {
  Script s{Params{}};
  for (int i = 0; i < 3; ++i) s.door(0.3f, 0.2f);
  EXPECT_EQ(s.c.state(), FlightState::kTrackDoor);
  s.c.reset();
  EXPECT_EQ(s.c.state(), FlightState::kExplore);
  EXPECT_EQ(s.c.heading_estimate(), 0.0f);
  EXPECT_EQ(s.door(0.3f, 0.2f).state, FlightState::kExplore);
}

// ---- the closed heading loop (a measured heading with every frame) ------------------------------

// A vehicle as the world models it (harness/world vehicle.h): the yaw rate follows the command
// through a first-order lag tau, clipped to a rate limit; the IMU adds a constant gyro bias.
struct LaggingVehicle {
  float tau = 0.25f, limit = 1.8f, dt = 1.0f / 26.0f, bias = 0.0f;
  float yaw = 0.0f, rate = 0.0f, imu = 0.0f;
  void fly(float command) {
    const float target = std::fmax(-limit, std::fmin(limit, command));
    const float a = 1.0f - std::exp(-dt / tau);
    const float r0 = rate;
    rate = r0 + (target - r0) * a;
    const float dyaw = target * dt - (target - r0) * tau * a;
    yaw += dyaw;
    imu += dyaw + bias * dt;
  }
};

TEST(ControlLoop, AVehicleThatFliesTheCommandGivesTheDeadReckonedRates) {
  // Exact IMU, instant response: the measured heading is the integral of the command, so the
  // closed loop must command exactly what the open one does.
  Controller open, closed;
  open.configure(Params{});
  closed.configure(Params{});
  float imu = 0.7f;  // the IMU's zero is arbitrary
  const float dt = Params{}.frame_period_s;
  for (int i = 0; i < 60; ++i) {
    const float r = (i / 10) % 2 == 0 ? 1.0f : 0.0f;
    const proto::ControlOutput a = open.update(false, proto::Gate{}, droplet(r));
    const proto::ControlOutput b = closed.update(false, proto::Gate{}, droplet(r), &imu);
    EXPECT_NEAR(b.turn_rate_rps, a.turn_rate_rps, 1e-4f) << "frame " << i;
    EXPECT_NEAR(b.heading_setpoint_rad, a.heading_setpoint_rad, 1e-4f) << "frame " << i;
    imu += b.turn_rate_rps * dt;
  }
}

TEST(ControlLoop, ALaggingVehicleMakesTheIntegratorCapBindAndTheLoopCatchUp) {
  Params p;
  p.avoid_rate_rps = 1.0f;
  p.max_heading_error_rad = 0.1f;
  Controller c;
  c.configure(p);
  LaggingVehicle v;
  v.tau = 0.5f;
  float max_error = 0;
  bool commanded_more_than_the_droplet = false;
  for (int i = 0; i < 104; ++i) {  // 4 s of avoidance turn at 0.6 rad/s (the loop settles in ~3 s)
    const proto::ControlOutput o = c.update(false, proto::Gate{}, droplet(0.6f), &v.imu);
    max_error = std::fmax(max_error, o.heading_setpoint_rad - c.heading_estimate());
    if (o.turn_rate_rps > 0.6f + 1e-3f) commanded_more_than_the_droplet = true;
    EXPECT_LE(o.turn_rate_rps, p.avoid_rate_rps);
    v.fly(o.turn_rate_rps);
  }
  EXPECT_NEAR(max_error, p.max_heading_error_rad, 1e-4f) << "the cap binds while the vehicle lags";
  EXPECT_TRUE(commanded_more_than_the_droplet) << "the feedback adds to the feed-forward";
  // Once caught up the vehicle turns at the droplet's rate: the lag cost no heading in the end
  // beyond the capped error.
  EXPECT_NEAR(v.rate, 0.6f, 0.02f);
}

TEST(ControlLoop, HeadingLockHoldsTheMeasuredHeadingAgainstAGyroDriftOfTheVehicle) {
  // TRAVERSE holds the set-point: with a disturbance turning the vehicle (modelled as the
  // vehicle's yaw moving while the command is 0), the loop must steer back; dead reckoning can't.
  Params p;
  Controller c;
  c.configure(p);
  for (int i = 0; i < 3; ++i) c.update(true, door_with(0.0f, 0.2f), droplet(), nullptr);
  float imu = 0.0f;
  c.update(true, door_with(0.0f, 0.7f), droplet(), &imu);  // -> TRAVERSE, anchored at 0
  ASSERT_EQ(c.state(), FlightState::kTraverse);
  const float hold = c.update(false, proto::Gate{}, droplet(), &imu).heading_setpoint_rad;
  imu += 0.2f;  // a draught turned the vehicle 0.2 rad left
  const proto::ControlOutput o = c.update(false, proto::Gate{}, droplet(), &imu);
  EXPECT_FLOAT_EQ(o.heading_setpoint_rad, hold);
  EXPECT_NEAR(o.turn_rate_rps, -p.heading_gain_per_s * 0.2f, 1e-4f) << "steers back to the right";
  EXPECT_NEAR(c.heading_estimate() - hold, 0.2f, 1e-5f);
}

TEST(ControlLoop, AWrappedMeasurementGivesAContinuousEstimate) {
  Controller c;
  c.configure(Params{});
  float m = 3.10f;
  c.update(false, proto::Gate{}, droplet(), &m);
  m = -3.10f;  // +0.083 rad across +-pi
  c.update(false, proto::Gate{}, droplet(), &m);
  EXPECT_NEAR(c.heading_estimate(), 2.0f * 3.14159265f - 6.20f, 1e-4f);
}

TEST(ControlLoop, AFrameWithoutMeasurementDeadReckonsAndTheNextReanchors) {
  Controller c;
  c.configure(Params{});
  const float dt = Params{}.frame_period_s;
  float m = 1.0f;
  c.update(false, proto::Gate{}, droplet(1.0f), &m);  // anchored; the estimate stays 0
  EXPECT_NEAR(c.heading_estimate(), 0.0f, 1e-6f);
  const proto::ControlOutput o = c.update(false, proto::Gate{}, droplet(1.0f), nullptr);
  EXPECT_NEAR(c.heading_estimate(), o.turn_rate_rps * dt, 1e-6f) << "dead reckoning for the gap";
  const float after_gap = c.heading_estimate();
  m = 5.0f;  // whatever the IMU moved during the gap is not counted twice
  c.update(false, proto::Gate{}, droplet(1.0f), &m);
  EXPECT_NEAR(c.heading_estimate(), after_gap, 1e-6f);
  m = 5.05f;
  c.update(false, proto::Gate{}, droplet(1.0f), &m);
  EXPECT_NEAR(c.heading_estimate(), after_gap + 0.05f, 1e-5f);
}

}  // namespace
}  // namespace stereohil::core
