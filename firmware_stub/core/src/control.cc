#include "stereohil/core/control.h"

#include "stereohil/core/fmath.h"

namespace stereohil::core {
namespace {

// The change between two headings, wrapped to +-pi; inline (no call in update(): the spills around
// a call would cost the core's stack budget). A change of 4 pi or more, or NaN, is no measurement
// of one frame's turn and counts as 0.
float heading_change(float to, float from) {
  float d = to - from;
  if (!(d > -4.0f * kPi && d < 4.0f * kPi)) return 0.0f;
  for (int i = 0; i < 2; ++i) {
    if (d > kPi) d -= 2.0f * kPi;
    if (d < -kPi) d += 2.0f * kPi;
  }
  return d;
}

// A door being approached only grows and moves little between frames; a smaller one, or one that
// jumps, is another door (the one facing it across a corridor, a door seen through this one). The
// jump bound is twice the bearing change of a frame at 1.8 rad/s plus the detector's bearing noise.
constexpr float kSameDoorGrowth = 0.85f;
constexpr float kSameDoorJumpRad = 0.2f;

std::uint32_t frames_for(float seconds, float dt) {
  const int n = round_to_int(seconds / dt);
  return n < 1 ? 1u : static_cast<std::uint32_t>(n);
}

}  // namespace

void Controller::configure(const Params& p) {
  alpha_ = p.bearing_lpf_alpha;
  max_error_ = p.max_heading_error_rad;
  close_height_ = p.door_close_height_rad;
  offset_angle_ = p.offset_angle_rad;
  dt_ = p.frame_period_s;
  rate_limit_ = p.max_turn_rate_rps;
  path_min_ = p.inside_threshold;
  gain_ = p.heading_gain_per_s;
  confirm_frames_ = p.door_confirm_frames;
  traverse_frames_ = frames_for(p.traverse_time_s, dt_);
  offset_frames_ = frames_for(p.offset_time_s, dt_);
  reset();
}

void Controller::reset() {
  state_ = proto::FlightState::kExplore;
  frames_in_state_ = 0;
  door_streak_ = 0;
  heading_ = 0.0f;
  setpoint_ = 0.0f;
  anchored_ = false;
  last_measured_ = 0.0f;
  door_height_ = 0.0f;
  door_bearing_ = 0.0f;
}

void Controller::steer_off_path(const PathPoints& path) {
  if (path.left + path.right <= path_min_) return;
  // Points on the left (image x < 64) -> turn right (negative), and vice versa.
  const float step = rate_limit_ * dt_;  // the fastest turn's change of heading in one frame
  setpoint_ += path.left > path.right ? -step : step;
}

void Controller::follow_door(const proto::Gate& door) {
  const float target = heading_ - door.bearing_rad;
  setpoint_ += alpha_ * (target - setpoint_);
  door_height_ = door.height_rad;
  door_bearing_ = door.bearing_rad;
}

float Controller::hold_rate() const {
  return clamp_f((setpoint_ - heading_) / dt_, -rate_limit_, rate_limit_);
}

float Controller::loop_rate(float feed_forward) const {
  return clamp_f(feed_forward + gain_ * (setpoint_ - heading_), -rate_limit_, rate_limit_);
}

proto::ControlOutput Controller::update(bool door_valid, const proto::Gate& door,
                                        const proto::DropletOutput& droplet, const float* measured,
                                        const PathPoints& path) {
  using proto::FlightState;
  if (measured != nullptr) {
    // Only the change is used: the IMU's zero is arbitrary and its heading may be wrapped.
    if (anchored_) heading_ += heading_change(*measured, last_measured_);
    last_measured_ = *measured;
    anchored_ = true;
  } else {
    anchored_ = false;
  }
  const bool closed = measured != nullptr;
  // Timed states end at the start of the frame after their last one. A TRAVERSE whose path is
  // blocked in both image halves has a wall across it, not a door post beside it: through the door
  // (or there never was one), obstacles are the droplet's again.
  const bool wall_across = state_ == FlightState::kTraverse && path.left > path_min_ && path.right > path_min_;
  if (wall_across || (state_ == FlightState::kOffset && frames_in_state_ >= offset_frames_)) {
    state_ = FlightState::kExplore;
    frames_in_state_ = 0;
    door_streak_ = 0;
  } else if (state_ == FlightState::kTraverse && frames_in_state_ >= traverse_frames_) {
    state_ = FlightState::kOffset;
    frames_in_state_ = 0;
    setpoint_ -= static_cast<float>(droplet.turn_direction) * offset_angle_;
  }

  if (state_ == FlightState::kExplore) {
    door_streak_ = door_valid ? static_cast<std::uint8_t>(door_streak_ < 255 ? door_streak_ + 1 : 255) : 0;
    if (door_valid && door_streak_ >= confirm_frames_) {
      state_ = FlightState::kTrackDoor;
      frames_in_state_ = 0;
    }
  }

  float rate = 0.0f;
  switch (state_) {
    case FlightState::kExplore: {
      const float r = droplet.turn_rate_rps;
      if (closed) {
        if (r != 0.0f) {
          rate = loop_rate(r);
          setpoint_ = clamp_f(setpoint_ + r * dt_, heading_ - max_error_, heading_ + max_error_);
        } else {
          setpoint_ = heading_;
        }
        break;
      }
      rate = r;
      heading_ += rate * dt_;
      if (rate != 0.0f) {
        setpoint_ = clamp_f(setpoint_ + rate * dt_, heading_ - max_error_, heading_ + max_error_);
      } else {
        setpoint_ = heading_;
      }
      break;
    }
    case FlightState::kTrackDoor: {
      steer_off_path(path);
      if (door_valid) {
        follow_door(door);
        if (door.height_rad >= close_height_) {
          state_ = FlightState::kTraverse;
          frames_in_state_ = 0;
        }
      }
      if (closed) {
        rate = loop_rate(0.0f);
        break;
      }
      rate = hold_rate();
      heading_ += rate * dt_;
      break;
    }
    case FlightState::kTraverse:
      if (door_valid && door.height_rad >= kSameDoorGrowth * door_height_ &&
          fabs_f(door.bearing_rad - door_bearing_) < kSameDoorJumpRad) {
        follow_door(door);
      }
      steer_off_path(path);
      [[fallthrough]];
    case FlightState::kOffset: {
      if (closed) {
        rate = loop_rate(0.0f);
        break;
      }
      rate = hold_rate();
      heading_ += rate * dt_;
      break;
    }
  }
  ++frames_in_state_;

  proto::ControlOutput o;
  o.turn_rate_rps = rate;
  o.heading_setpoint_rad = setpoint_;
  o.state = state_;
  return o;
}

}  // namespace stereohil::core
