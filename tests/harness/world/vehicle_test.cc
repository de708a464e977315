// Vehicle model: speed, first-order yaw response, rate limit, draughts, collisions, passages.
#include <gtest/gtest.h>

#include <cmath>

#include "stereohil/world/vehicle.h"
#include "world_test_util.h"

namespace stereohil::world {
namespace {

VehicleParams calm() {
  VehicleParams p;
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

}  // namespace
}  // namespace stereohil::world
