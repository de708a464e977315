// Heading control and the door fly-through state machine (docs/DESIGN.md "Control").
//
// Conventions (all angles in rad, rates in rad/s):
//  - Positive heading and positive turn rate are to the LEFT (counter-clockwise seen from above),
//    the same sign as DropletOutput::turn_rate_rps. A gate's bearing_rad is positive to the RIGHT
//    of the image centre, so a door at bearing b lies at heading (heading_now - b).
//  - Heading estimate. With a measured heading (the autopilot's IMU heading, which FRAME_PAIR
//    carries as heading_source imu): the estimate follows the measurement's frame-to-frame change
//    (wrapped to +-pi, so a wrapped or an unwrapped input both work), starting where it stood at
//    the first measurement. Without one (recordings, scripted paths) the core dead-reckons:
//    heading += turn_rate_rps * frame_period_s after every frame. A frame without a measurement
//    after frames with one dead-reckons that frame and re-anchors on the next measurement. The
//    estimate starts at 0 on configure/reset; ControlOutput::heading_setpoint_rad is in its frame
//    ("relative to the heading at the start of the run"), unwrapped (it may pass +-pi).
//  - ControlOutput::turn_rate_rps is the command to fly; it is what a closed-loop simulator should
//    apply (yaw rate, rate-limited by the vehicle).
//
// Turn rate per state, measured heading (the closed heading loop, K = heading_gain_per_s):
//  EXPLORE with a droplet rate r != 0: e = set-point - heading (before this frame's step);
//              turn_rate = r + K * e; set-point += r * frame_period, held within
//              +-max_heading_error_rad of the heading (the integrator cap: it binds when the
//              vehicle turns slower than commanded). r == 0: set-point = heading, turn_rate 0.
//  other states: turn_rate = K * (set-point - heading).
//  Every turn rate is limited to +-max_turn_rate_rps (the airframe's fastest turn).
// Without a measured heading the estimate is the integral of the command itself, so the loop is
// open and the rates are the ones below (the estimate cannot see a vehicle that lags).
//
// Per state (the frame on which a transition condition is met already reports the new state):
//  EXPLORE     turn_rate = droplet rate. The rate is integrated into the set-point, which is held
//              within +-max_heading_error_rad of the heading; a zero rate resets the set-point to
//              the heading. door_confirm_frames consecutive frames with a door -> TRACK_DOOR.
//  TRACK_DOOR  droplet ignored. Path points first (below), then with a door:
//              set-point += alpha * ((heading - bearing) - set-point) (low-pass; without a door the
//              set-point holds: heading lock on the last door). turn_rate = (set-point - heading) /
//              frame_period. A door with height_rad >= door_close_height_rad -> TRAVERSE.
//  TRAVERSE    lasts round(traverse_time_s / frame_period_s) frames (>= 1), then -> OFFSET; it
//              ends at once, -> EXPLORE, when more than inside_threshold path points lie in each
//              image half (a wall across the path: the door is behind, or was never there). A
//              door that is the same door (height_rad >= 0.85 x the last followed door's, bearing
//              within 0.2 rad of its) is still followed as in TRACK_DOOR; then path points.
//  Path points (TRACK_DOOR, TRAVERSE; Droplet "path points"): more than inside_threshold
//              matches in the straight-path tube -> set-point -= max_turn_rate_rps * frame_period
//              when more of them are on the left half, += when not: the vehicle steers off a door
//              post or a wall in its path while the droplet is off.
//  OFFSET      on entry set-point -= droplet.turn_direction * offset_angle_rad (away from the side
//              the droplet would escape to), held for round(offset_time_s / frame_period_s) frames
//              (>= 1), then -> EXPLORE.
// TRACK_DOOR has no timeout: only a close door ends it (docs/DESIGN.md "Control").
#pragma once
#include <cstdint>

#include "stereohil/core/droplet.h"
#include "stereohil/core/params.h"

namespace stereohil::core {

class Controller {
 public:
  void configure(const Params& p);  // p must be valid; resets the state
  void reset();
  // measured: the autopilot's heading for this frame, rad (nullptr: none, dead reckoning).
  // path: this frame's Droplet::path_points().
  proto::ControlOutput update(bool door_valid, const proto::Gate& door,
                              const proto::DropletOutput& droplet, const float* measured = nullptr,
                              const PathPoints& path = PathPoints{});

  float heading_estimate() const { return heading_; }
  proto::FlightState state() const { return state_; }
  std::uint32_t frames_in_state() const { return frames_in_state_; }
  std::uint32_t traverse_frames() const { return traverse_frames_; }
  std::uint32_t offset_frames() const { return offset_frames_; }

 private:
  float hold_rate() const;
  float loop_rate(float feed_forward) const;
  void steer_off_path(const PathPoints& path);
  void follow_door(const proto::Gate& door);

  float alpha_ = 0.3f;
  float max_error_ = 0.5f;
  float close_height_ = 0.6f;
  float offset_angle_ = 0.785398f;
  float dt_ = 1.0f / 26.0f;
  float rate_limit_ = 1.8f;
  std::uint16_t path_min_ = 10;
  float gain_ = 2.0f;
  std::uint8_t confirm_frames_ = 3;
  std::uint32_t traverse_frames_ = 130;
  std::uint32_t offset_frames_ = 26;

  proto::FlightState state_ = proto::FlightState::kExplore;
  std::uint32_t frames_in_state_ = 0;
  std::uint8_t door_streak_ = 0;
  float heading_ = 0.0f;
  float setpoint_ = 0.0f;
  bool anchored_ = false;      // last_measured_ holds the previous frame's measurement
  float last_measured_ = 0.0f;
  float door_height_ = 0.0f;   // the door last followed (TRACK_DOOR, TRAVERSE)
  float door_bearing_ = 0.0f;
};

}  // namespace stereohil::core
