// Vehicle model: speed, first-order yaw response, rate limit, draughts, speed and altitude
// variation, flapping, the IMU heading, collisions, passages.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "stereohil/world/vehicle.h"
#include "world_test_util.h"

namespace stereohil::world {
namespace {

// The idealised vehicle without draughts: constant speed and altitude, exact IMU, no bobbing.
VehicleParams calm() {
  VehicleParams p = VehicleParams::ideal();
  p.draught_velocity_mps = 0;
  p.draught_yaw_rate_rps = 0;
  return p;
}

TEST(Vehicle, FliesStraightAtTrimSpeed) {
  Vehicle v(calm(), test::camera_at(1.0, 2.0, 0.5), 1);
  for (int i = 0; i < 26; ++i) v.step();
  const Vec3 p = v.state().position;
  EXPECT_NEAR(p.x, 1.0 + 0.7 * std::cos(0.5), 1e-9);
  EXPECT_NEAR(p.y, 2.0 + 0.7 * std::sin(0.5), 1e-9);
  EXPECT_DOUBLE_EQ(p.z, 1.0);
  EXPECT_DOUBLE_EQ(v.state().yaw, 0.5);
  EXPECT_NEAR(v.state().t_s, 1.0, 1e-9);
}

TEST(Vehicle, YawRateFollowsTheCommandWithTheTimeConstant) {
  const VehicleParams prm = calm();
  Vehicle v(prm, test::camera_at(0, 0), 1);
  v.command(1.0);  // within the rate limit
  const double tau = prm.yaw_time_constant_s;
  const int n = static_cast<int>(std::lround(tau * 26 * 4));  // 4 time constants
  for (int i = 0; i < n; ++i) {
    v.step();
    const double t = v.state().t_s;
    EXPECT_NEAR(v.state().yaw_rate, 1.0 - std::exp(-t / tau), 1e-9) << "t=" << t;
    // Heading = integral of the rate: t - tau (1 - e^-t/tau) (integrated exactly).
    EXPECT_NEAR(v.state().yaw, t - tau * (1.0 - std::exp(-t / tau)), 1e-9) << "t=" << t;
  }
  // Unit DC gain: after the command returns to 0 the heading change equals the commanded one.
  v.command(0.0);
  for (int i = 0; i < 60; ++i) v.step();
  EXPECT_NEAR(v.state().yaw, static_cast<double>(n) / 26.0, 1e-3);
}

TEST(Vehicle, YawRateIsLimited) {
  const VehicleParams prm = calm();
  Vehicle v(prm, test::camera_at(0, 0), 1);
  v.command(-5.0);
  double peak = 0;
  for (int i = 0; i < 60; ++i) {
    v.step();
    peak = std::max(peak, std::fabs(v.state().yaw_rate));
  }
  EXPECT_LE(peak, prm.max_yaw_rate_rps + 1e-12);
  EXPECT_NEAR(v.state().yaw_rate, -prm.max_yaw_rate_rps, 1e-3);  // 9 time constants
  // Banking into the turn: right turn -> right wing down (roll > 0).
  EXPECT_GT(v.pose().roll, 0.05);
}

TEST(Vehicle, DraughtsAreSeededAndOfTheConfiguredSize) {
  VehicleParams prm;  // default draughts
  Vehicle a(prm, test::camera_at(0, 0), 42), b(prm, test::camera_at(0, 0), 42), c(prm, test::camera_at(0, 0), 43);
  double sum2 = 0;
  const int n = 26 * 600;
  for (int i = 0; i < n; ++i) {
    a.step();
    b.step();
    c.step();
    sum2 += a.state().draught_velocity.y * a.state().draught_velocity.y;
  }
  EXPECT_EQ(a.state().position.x, b.state().position.x);
  EXPECT_EQ(a.state().yaw, b.state().yaw);
  EXPECT_NE(a.state().position.y, c.state().position.y);
  EXPECT_NEAR(std::sqrt(sum2 / n), prm.draught_velocity_mps, 0.35 * prm.draught_velocity_mps);
}

TEST(Vehicle, CollidesWithAWallAtItsRadius) {
  Scene s(1);
  test::add_facing_wall(s, 2.0);
  const VehicleParams prm = calm();
  Vehicle v(prm, test::camera_at(0, 0), 1);
  int steps = 0;
  while (!collision(s, v.state().position, prm.radius_m) && steps < 200) {
    v.step();
    ++steps;
  }
  ASSERT_LT(steps, 200);
  EXPECT_NEAR(v.state().position.x, 2.0 - prm.radius_m, 0.7 / 26 + 1e-9);
  const auto c = collision(s, v.state().position, prm.radius_m);
  EXPECT_EQ(s.objects()[static_cast<std::size_t>(c->object)].name, "facing wall");
}

TEST(Vehicle, PassesThroughADoorAndHitsItsFrameOffCentre) {
  Scene s(1);
  const int wall = test::add_facing_wall(s, 2.0);
  const int door = s.add_open_door(wall, 10.0, 0.9, 1.9, 0.10);
  s.add_window(wall, 10.0 + 2.0, 0.9, 1.0, 1.0, 0.10);  // at y = -2
  const VehicleParams prm = calm();
  // Centre: crosses the door plane inside the opening, never touches anything.
  {
    Vehicle v(prm, test::camera_at(0, 0.1), 1);
    int crossings = 0;
    for (int i = 0; i < 26 * 5; ++i) {
      const Vec3 a = v.state().position;
      v.step();
      ASSERT_FALSE(collision(s, v.state().position, prm.radius_m)) << "at x=" << v.state().position.x;
      if (const auto c = door_crossing(s, a, v.state().position)) {
        ++crossings;
        EXPECT_EQ(c->frame, door);
        EXPECT_EQ(c->direction, 1);  // the wall faces the camera: front to back
      }
    }
    EXPECT_EQ(crossings, 1);
  }
  // 0.4 m off the axis: the wingtip hits the post (the door's frame) before the plane.
  {
    Vehicle v(prm, test::camera_at(0, 0.4), 1);
    std::optional<Contact> c;
    for (int i = 0; i < 26 * 5 && !c; ++i) {
      v.step();
      c = collision(s, v.state().position, prm.radius_m);
    }
    ASSERT_TRUE(c);
    const FrameObject* f = frame_at(s, c->point);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->kind, FrameKind::kOpenDoor);
    EXPECT_LT(v.state().position.x, 2.0);
  }
  // Into the window: a contact inside a distractor's frame.
  {
    Vehicle v(prm, test::camera_at(0, -2.0), 1);
    std::optional<Contact> c;
    for (int i = 0; i < 26 * 5 && !c; ++i) {
      const Vec3 a = v.state().position;
      v.step();
      EXPECT_FALSE(door_crossing(s, a, v.state().position));
      c = collision(s, v.state().position, prm.radius_m);
    }
    ASSERT_TRUE(c);
    const FrameObject* f = frame_at(s, c->point);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->kind, FrameKind::kWindow);
  }
}

struct Moments {
  double n = 0, sum = 0, sum2 = 0;
  void add(double x) {
    n += 1;
    sum += x;
    sum2 += x * x;
  }
  double mean() const { return sum / n; }
  double sd() const { return std::sqrt(std::max(0.0, sum2 / n - mean() * mean())); }
};

TEST(VehicleFlight, SpeedAndAltitudeVaryAroundTrimWithTheirSigmas) {
  const VehicleParams p;  // the defaults
  Moments speed, altitude;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    Vehicle v(p, test::camera_at(0, 0, 0), seed);
    for (int i = 0; i < 26 * 120; ++i) {
      v.step();
      if (i % 13 == 0) {
        speed.add(v.state().speed_mps);
        altitude.add(v.state().position.z - 1.0);
      }
    }
  }
  EXPECT_NEAR(speed.mean(), p.speed_mps, 0.02);
  EXPECT_NEAR(speed.sd(), p.speed_sigma_mps, 0.2 * p.speed_sigma_mps);
  EXPECT_NEAR(altitude.mean(), 0.0, 0.05);
  EXPECT_NEAR(altitude.sd(), p.altitude_sigma_m, 0.25 * p.altitude_sigma_m);
}

TEST(VehicleFlight, FlappingPitchesAndHeavesTheCamera) {
  VehicleParams p = calm();
  p.flap_pitch_rad = 0.02;
  p.flap_heave_m = 0.005;
  Vehicle v(p, test::camera_at(0, 0, 0), 3);
  double max_pitch = 0, max_heave = 0;
  for (int i = 0; i < 26 * 10; ++i) {
    v.step();
    max_pitch = std::max(max_pitch, std::fabs(v.pose().pitch));
    max_heave = std::max(max_heave, std::fabs(v.pose().position.z - v.state().position.z));
  }
  // 12 Hz sampled at 26 Hz walks through every phase: the amplitudes are reached, not exceeded.
  EXPECT_LE(max_pitch, 0.02 + 1e-12);
  EXPECT_GT(max_pitch, 0.019);
  EXPECT_LE(max_heave, 0.005 + 1e-12);
  EXPECT_GT(max_heave, 0.0047);
  EXPECT_DOUBLE_EQ(v.state().position.z, 1.0) << "heave moves the camera, not the body";
}

TEST(VehicleFlight, TheMotionReferenceFollowsTheInstantaneousRates) {
  // The blur's reference pose is one frame period back along the rates of this instant: its
  // pitch difference is the flap's pitch rate times the period, which the true pose one frame
  // earlier (about half a flap away) does not give.
  VehicleParams p = calm();
  p.flap_pitch_rad = 0.02;
  p.flap_heave_m = 0.005;
  Vehicle v(p, test::camera_at(0, 0, 0.3), 5);
  v.command(1.0);
  const double t = p.frame_period_s, w = 2 * 3.14159265358979 * p.flap_frequency_hz;
  int differs = 0;
  for (int i = 0; i < 52; ++i) {
    const Pose before = v.pose();
    v.step();
    const Pose now = v.pose(), ref = v.motion_reference();
    const double rate = p.flap_pitch_rad * w * std::cos(v.state().flap_phase);
    EXPECT_NEAR(now.pitch - ref.pitch, rate * t, 1e-12);
    EXPECT_NEAR(now.yaw - ref.yaw, v.state().yaw_rate * t, 1e-12);
    EXPECT_NEAR(std::hypot(now.position.x - ref.position.x, now.position.y - ref.position.y), p.speed_mps * t, 1e-9);
    EXPECT_DOUBLE_EQ(now.roll, ref.roll);
    if (std::fabs((now.pitch - before.pitch) - rate * t) > 0.005) ++differs;
  }
  EXPECT_GT(differs, 20) << "the true earlier pose is no stand-in for the rates at 12 Hz flapping";
}

TEST(VehicleFlight, TheIdealImuIsTheTruthDraughtsIncluded) {
  VehicleParams p = VehicleParams::ideal();  // draughts on
  Vehicle v(p, test::camera_at(0, 0, 0.3), 5);
  for (int i = 0; i < 26 * 30; ++i) {
    v.command(i % 100 < 50 ? 0.8 : -0.4);
    v.step();
    ASSERT_NEAR(v.imu_heading(), v.state().yaw, 1e-12);
  }
  EXPECT_GT(std::fabs(v.state().yaw - 0.3), 1.0) << "the check covered a turning flight";
}

TEST(VehicleFlight, TheImuHeadingDriftsAsItsGyroBiasWalkAndNoisePredict) {
  const VehicleParams p;
  const double t = 10.0;
  // Heading error after t: initial bias sigma_b * t, random walk w: w^2 t^3 / 3, white noise n^2 t.
  const double predicted = std::sqrt(p.gyro_bias_sigma_rps * p.gyro_bias_sigma_rps * t * t +
                                     p.gyro_bias_walk_rps_per_sqrt_s * p.gyro_bias_walk_rps_per_sqrt_s * t * t * t / 3 +
                                     p.gyro_noise_rps_per_sqrt_hz * p.gyro_noise_rps_per_sqrt_hz * t);
  Moments err;
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    Vehicle v(p, test::camera_at(0, 0, 0), seed);
    for (int i = 0; i < 260; ++i) v.step();
    err.add(v.imu_heading() - v.state().yaw);
  }
  EXPECT_NEAR(err.mean(), 0.0, 3 * predicted / std::sqrt(300.0));
  EXPECT_NEAR(err.sd(), predicted, 0.15 * predicted);
}

}  // namespace
}  // namespace stereohil::world
