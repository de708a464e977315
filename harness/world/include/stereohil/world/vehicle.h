// Simulated DelFly for closed-loop flights (docs/DESIGN.md "Honest simulation", where every
// default below has its source): first-order yaw-rate response to the board's turn-rate command
// with a rate limit, draughts, a forward speed that varies around trim, an altitude that drifts,
// the camera bobbing with the flapping, and the autopilot's IMU heading (gyro integrated, with
// bias and noise) that the harness sends to the board with each frame.
//
// What it obeys: ControlOutput::turn_rate_rps of each result (rad/s, + = left / counter-
// clockwise seen from above), the command the core documents for a simulator (control.h). The
// command is held until the next one arrives (a lost result keeps the last command). The yaw
// rate follows the command clipped to +-max_yaw_rate_rps through a first-order lag
// (yaw_time_constant_s). The core closes its heading loop on imu_heading(), not on the truth.
#pragma once
#include <cstdint>
#include <optional>

#include "stereohil/board_spec.h"
#include "stereohil/world/math.h"
#include "stereohil/world/scene.h"

namespace stereohil::world {

struct VehicleParams {
  double speed_mps = 0.7;               // forward trim speed (docs/DESIGN.md "Honest simulation")
  double frame_period_s = board::kFramePeriodS;  // one step() = one frame
  double yaw_time_constant_s = 0.25;
  double max_yaw_rate_rps = 1.8;
  double radius_m = 0.14;               // half the 28 cm wing span: collision sphere
  int substeps = 4;                     // integration steps per frame
  // Banking: a flapping-wing MAV rolls into turns, roll = -atan(v * r / g) (left turn = left
  // wing down), which the camera sees.
  bool bank_in_turns = true;
  // Draughts: Ornstein-Uhlenbeck processes (stationary standard deviation, correlation time) on
  // the horizontal drift velocity (world frame, each axis) and on the yaw rate.
  double draught_velocity_mps = 0.05;
  double draught_yaw_rate_rps = 0.012;
  double draught_time_constant_s = 1.5;
  // Forward speed: trim + an OU process (stationary sigma, correlation time).
  double speed_sigma_mps = 0.1;
  double speed_time_constant_s = 2.0;
  // Altitude: the start height + an OU process; 2 sigma = 0.3 m.
  double altitude_sigma_m = 0.15;
  double altitude_time_constant_s = 4.0;
  // Flapping: the body (and camera) pitches and heaves at the flapping frequency.
  double flap_frequency_hz = 12.0;
  double flap_pitch_rad = 0.02;   // amplitude
  double flap_heave_m = 0.005;    // amplitude
  // IMU heading = integral of (true yaw rate + gyro bias + gyro noise). The bias is drawn at
  // each reset (residual after start-up calibration) and then random-walks.
  double gyro_bias_sigma_rps = 0.005;
  double gyro_bias_walk_rps_per_sqrt_s = 0.0005;
  double gyro_noise_rps_per_sqrt_hz = 0.0001;

  // Constant speed and altitude, no bobbing, an exact IMU: the idealised vehicle of the first
  // closed-loop experiments (draughts and the yaw lag kept).
  static VehicleParams ideal();
};

struct VehicleState {
  Vec3 position;             // m; z = start height + altitude_offset
  double yaw = 0;            // rad, unwrapped
  double yaw_rate = 0;       // rad/s, the vehicle's own (lagged) response to the command
  double command_rps = 0;    // last command received
  Vec2 draught_velocity;     // m/s
  double draught_yaw_rate = 0;
  double speed_mps = 0;      // forward speed now
  double altitude_offset = 0;  // m, from the start height
  double flap_phase = 0;     // rad
  double gyro_bias = 0;      // rad/s
  double imu_heading = 0;    // rad, unwrapped: the start yaw + integral of the measured rate
  double t_s = 0;            // time since the last reset
};

class Vehicle {
 public:
  // seed drives the draughts; with both draught sigmas 0 the flight is noise-free.
  Vehicle(VehicleParams params, Pose start, std::uint64_t seed);

  // Places the vehicle at `start` (position, yaw; pitch/roll ignored), zero yaw rate and
  // command, draughts redrawn from their stationary distribution. The random stream continues.
  void reset(Pose start);
  void command(double turn_rate_rps) { state_.command_rps = turn_rate_rps; }
  // Advances one frame period.
  void step();

  const VehicleState& state() const { return state_; }
  const VehicleParams& params() const { return params_; }
  // Camera (left) pose: position (heave included), yaw, flapping pitch, bank angle.
  Pose pose() const;
  // pose() moved back by one frame period along the instantaneous rates (velocity, yaw rate,
  // flapping pitch and heave rates; the bank held): what the renderer's motion blur takes the
  // image motion over the exposure from (Renderer::render's `previous`). The true pose a period
  // earlier would not do: at 12 Hz flapping a 26 Hz frame period is about half a flap, so the
  // difference would give the flap's blur the wrong size and sign.
  Pose motion_reference() const;
  // What the autopilot's IMU says the heading is (drifts away from state().yaw).
  double imu_heading() const { return state_.imu_heading; }

 private:
  VehicleParams params_;
  VehicleState state_;
  double start_z_ = 0;
  Rng rng_;
  Rng flight_rng_;  // speed, altitude, flapping phase and IMU: apart from the draughts' stream
};

// First contact of the vehicle sphere with the scene at `p`, if any (distance < radius).
std::optional<Contact> collision(const Scene& scene, Vec3 p, double radius);

// A door or gate plane crossed inside its clear opening by the segment a -> b.
struct Crossing {
  int frame = -1;      // index into Scene::frames()
  int direction = 0;   // +1: from the front side to the back side, -1: the other way
  Vec3 point;
};
std::optional<Crossing> door_crossing(const Scene& scene, Vec3 a, Vec3 b);

// Frame object whose outer rectangle (bars included, +-0.1 m off its plane) contains p.
const FrameObject* frame_at(const Scene& scene, Vec3 p);

}  // namespace stereohil::world
