// Closed-loop world: lockstep stepping, mission bookkeeping, holds and lost results, with a
// stand-in controller that steers by the truth (no firmware needed).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "stereohil/world/closed_loop.h"
#include "stereohil/world/json.h"

namespace stereohil::world {
namespace {

// Turns towards the nearest visible door of the given kind (the core's sign convention: bearing
// positive right, turn rate positive left).
proto::Result steer_to(const ClosedLoopFrame& f, FrameKind kind,
                       proto::FlightState state = proto::FlightState::kTrackDoor) {
  proto::Result r;
  r.control.state = state;
  double best = 1e9;
  for (const ObjectTruth& t : f.frame.truth.frames) {
    if (t.kind != kind || !t.in_front || t.visible < 0.3 || t.distance_m > best) continue;
    best = t.distance_m;
    r.control.turn_rate_rps = static_cast<float>(std::clamp(-3.0 * t.bearing_rad, -1.0, 1.0));
  }
  return r;
}

ScenarioOptions short_gate(int attempts) {
  ScenarioOptions o;
  o.attempts = attempts;
  o.render.sensor.noise_sigma = 0;
  return o;
}

TEST(ClosedLoop, SteeringByTheTruthPassesTheGate) {
  ClosedLoopWorld w("gate", 1, short_gate(3));
  EXPECT_EQ(w.start_poses().size(), 3u);
  std::size_t frames = 0;
  while (!w.done()) {
    const ClosedLoopFrame& f = w.render();
    EXPECT_EQ(f.index, frames);
    w.apply(steer_to(f, FrameKind::kGate));
    ASSERT_LT(++frames, 26u * 40);
  }
  const MissionOutcome o = w.outcome();
  EXPECT_TRUE(o.done);
  EXPECT_EQ(o.attempts, 3);
  EXPECT_EQ(o.passages, 3);
  EXPECT_EQ(o.collisions, 0);
  ASSERT_EQ(o.attempt_log.size(), 3u);
  for (const AttemptRecord& a : o.attempt_log) {
    EXPECT_EQ(a.reason, EndReason::kPassage);
    EXPECT_EQ(a.object, "gate");
    EXPECT_EQ(a.object_kind, "gate");
    EXPECT_EQ(a.board_state, "TRACK_DOOR");  // what steer_to reports
    EXPECT_GT(a.end.position.y, kArenaGateY);  // beyond the gate plane
    EXPECT_LT(a.flight_time_s, 12.0);
  }
  EXPECT_EQ(o.frames, frames);
  EXPECT_EQ(w.trajectory().size(), frames);
  EXPECT_THROW(w.render(), std::logic_error);

  // Outcome and trajectory survive JSON (the plots read them back from a run's summary).
  const MissionOutcome back = outcome_from_json(outcome_to_json(o));
  EXPECT_EQ(back.passages, 3);
  EXPECT_EQ(back.attempt_log[2].reason, EndReason::kPassage);
  EXPECT_DOUBLE_EQ(back.attempt_log[1].end.position.x, o.attempt_log[1].end.position.x);
  EXPECT_EQ(back.attempt_log[1].object_kind, "gate");
  EXPECT_EQ(back.attempt_log[1].board_state, "TRACK_DOOR");
  const Trajectory tr = trajectory_from_json(trajectory_to_json(w.trajectory()));
  ASSERT_EQ(tr.size(), w.trajectory().size());
  EXPECT_DOUBLE_EQ(tr[100].position.y, w.trajectory()[100].position.y);
}

TEST(ClosedLoop, StartPosesAreSpreadOffTheGateAxisAndSeeded) {
  ClosedLoopWorld a("gate", 5), b("gate", 5), c("gate", 6);
  const Mission& o = a.mission();
  ASSERT_EQ(a.start_poses().size(), 15u);
  double lo = 1e9, hi = -1e9;
  for (std::size_t i = 0; i < 15; ++i) {
    const Pose& p = a.start_poses()[i];
    EXPECT_EQ(p.position.x, b.start_poses()[i].position.x);
    const double d = kArenaGateY - p.position.y;
    EXPECT_GE(d, o.start_distance_min_m - 1e-9);
    EXPECT_LE(d, o.start_distance_max_m + 1e-9);
    lo = std::min(lo, p.position.x - kArenaGateX);
    hi = std::max(hi, p.position.x - kArenaGateX);
  }
  EXPECT_LT(lo, -0.8 * o.start_lateral_max_m);  // stratified: both sides always covered
  EXPECT_GT(hi, 0.8 * o.start_lateral_max_m);
  EXPECT_NE(a.start_poses()[0].position.x, c.start_poses()[0].position.x);
}

TEST(ClosedLoop, HeldAtTheStartUntilTheBoardIsBackInExplore) {
  ClosedLoopWorld w("gate", 2, short_gate(2));
  // Attempt 0: a result that says TRAVERSE keeps the vehicle in the pilot's hand.
  const Vec3 start = w.vehicle().state().position;
  for (int i = 0; i < 5; ++i) {
    const ClosedLoopFrame& f = w.render();
    EXPECT_TRUE(f.held);
    EXPECT_EQ(f.attempt_start, i == 0);
    EXPECT_FALSE(f.reset_board);  // the first attempt starts on a fresh board
    proto::Result r;
    r.control.state = proto::FlightState::kTraverse;
    w.apply(r);
    EXPECT_EQ(w.vehicle().state().position.x, start.x);
  }
  w.render();
  w.apply_lost();  // no result: still held
  EXPECT_EQ(w.vehicle().state().position.y, start.y);
  w.render();
  w.apply(steer_to(w.render(), FrameKind::kGate, proto::FlightState::kExplore));
  EXPECT_GT(w.vehicle().state().position.y, start.y);  // released: flies this very step
  EXPECT_FALSE(w.render().held);
  // Finish attempt 0 by flying; attempt 1 must ask for a board reset on its first frame.
  bool saw_reset = false;
  while (!w.done()) {
    const ClosedLoopFrame& f = w.render();
    if (f.attempt == 1 && f.attempt_start) {
      saw_reset = f.reset_board;
      EXPECT_TRUE(f.held);
    }
    w.apply(steer_to(f, FrameKind::kGate, proto::FlightState::kExplore));
  }
  EXPECT_TRUE(saw_reset);
  const MissionOutcome o = w.outcome();
  EXPECT_EQ(o.lost_results, 1u);
  EXPECT_GT(o.time_s, o.flight_time_s);  // the holds count in the time, not in flight
}

TEST(ClosedLoop, ALostResultKeepsTheLastCommand) {
  ClosedLoopWorld w("gate", 3, short_gate(1));
  proto::Result r;
  r.control.state = proto::FlightState::kExplore;
  r.control.turn_rate_rps = 0.8f;
  w.render();
  w.apply(r);
  for (int i = 0; i < 10; ++i) {
    w.render();
    w.apply_lost();
    EXPECT_DOUBLE_EQ(w.vehicle().state().command_rps, 0.8f);
  }
  EXPECT_GT(w.vehicle().state().yaw_rate, 0.6);
  EXPECT_EQ(w.outcome().lost_results, 10u);
}

TEST(ClosedLoop, FlyingIntoAWallEndsTheAttemptAsACollision) {
  ScenarioOptions o = short_gate(1);
  o.start_heading_max_rad = 0;
  ClosedLoopWorld w("double-gate", 4, o);
  proto::Result r;  // hard left into the side panel / arena
  r.control.state = proto::FlightState::kExplore;
  r.control.turn_rate_rps = 0.35f;
  for (int i = 0; i < 10; ++i) {
    w.render();
    w.apply(r);
  }
  // The board's last word is OFFSET; every result after it is lost (the vehicle keeps turning).
  r.control.state = proto::FlightState::kOffset;
  w.render();
  w.apply(r);
  while (!w.done()) {
    w.render();
    w.apply_lost();
  }
  const MissionOutcome out = w.outcome();
  EXPECT_EQ(out.collisions, 1);
  EXPECT_EQ(out.passages, 0);
  EXPECT_EQ(out.attempt_log[0].reason, EndReason::kCollision);
  EXPECT_FALSE(out.attempt_log[0].object.empty());
  // The side panel is a box, the arena's walls are walls: either way, named by its kind.
  const std::string kind = out.attempt_log[0].object_kind;
  EXPECT_TRUE(kind == "wall" || kind == "box") << kind << " (" << out.attempt_log[0].object << ")";
  EXPECT_EQ(out.attempt_log[0].board_state, "OFFSET");
}

TEST(ClosedLoop, EachAttemptRecordsOnlyItsOwnBoardState) {
  // Attempt 1 steers with results; attempt 2 gets none (the board is silent after its reset).
  ClosedLoopWorld w("gate", 1, short_gate(2));
  std::size_t n = 0;
  while (!w.done() && n++ < 26u * 80) {
    const ClosedLoopFrame& f = w.render();
    if (f.attempt == 0) {
      w.apply(steer_to(f, FrameKind::kGate, proto::FlightState::kTraverse));
    } else {
      w.apply_lost();
    }
  }
  const MissionOutcome o = w.outcome();
  ASSERT_EQ(o.attempt_log.size(), 2u);
  EXPECT_EQ(o.attempt_log[0].reason, EndReason::kPassage);
  EXPECT_EQ(o.attempt_log[0].board_state, "TRAVERSE");
  EXPECT_NE(o.attempt_log[1].reason, EndReason::kPassage);
  EXPECT_EQ(o.attempt_log[1].board_state, "");
  if (o.attempt_log[1].reason == EndReason::kTimeout) {
    EXPECT_EQ(o.attempt_log[1].object_kind, "");
  }
}

TEST(ClosedLoop, TwoRoomsCountsTraversalsAndEndsOnAFalseDoor) {
  ScenarioOptions o;
  o.render.sensor.noise_sigma = 0;
  ClosedLoopWorld w("two-rooms", 1, o);
  // Steer through the facing doors into room 2, then at room 2's window: a false door.
  std::size_t n = 0;
  while (!w.done() && n++ < 26 * 60) {
    const ClosedLoopFrame& f = w.render();
    const bool in_room2 = f.frame.truth.pose.position.x > 7.6;
    w.apply(steer_to(f, in_room2 ? FrameKind::kWindow : FrameKind::kOpenDoor));
  }
  const MissionOutcome out = w.outcome();
  ASSERT_TRUE(out.done);
  EXPECT_EQ(out.attempts, 1);
  EXPECT_EQ(out.passages, 2);    // door 1 and door 2
  EXPECT_EQ(out.traversals, 1);  // room 1 -> room 2
  EXPECT_EQ(out.false_doors, 1);
  EXPECT_EQ(out.end_reason, EndReason::kFalseDoor);
  EXPECT_EQ(out.attempt_log[0].object, "window 2");
  EXPECT_EQ(out.attempt_log[0].object_kind, "window");
  EXPECT_EQ(out.attempt_log[0].board_state, "TRACK_DOOR");
}

TEST(ClosedLoop, SameSeedSameFlight) {
  auto fly = [](std::uint32_t seed) {
    ClosedLoopWorld w("gate", seed, short_gate(1));
    while (!w.done()) w.apply(steer_to(w.render(), FrameKind::kGate));
    return w.trajectory();
  };
  const Trajectory a = fly(9), b = fly(9), c = fly(10);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].position.x, b[i].position.x);
  EXPECT_NE(a.back().position.x, c.back().position.x);
}

TEST(ClosedLoop, UnknownScenarioIsRejected) {
  EXPECT_THROW(ClosedLoopWorld("moon", 1), std::invalid_argument);
  EXPECT_THROW(build_scenario_scene("moon", 1), std::invalid_argument);
}

}  // namespace
}  // namespace stereohil::world
