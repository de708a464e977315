#include "stereohil/world/vehicle.h"

#include <algorithm>
#include <cmath>

namespace stereohil::world {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// One exact step of an Ornstein-Uhlenbeck process (keeps its stationary sigma for any step).
double ou_step(double x, double sigma, double tau, double h, Rng& rng) {
  if (sigma <= 0) return 0;
  const double decay = std::exp(-h / tau);
  return decay * x + sigma * std::sqrt(1.0 - decay * decay) * rng.normal();
}

}  // namespace

VehicleParams VehicleParams::ideal() {
  VehicleParams p;
  p.speed_sigma_mps = 0;
  p.altitude_sigma_m = 0;
  p.flap_pitch_rad = 0;
  p.flap_heave_m = 0;
  p.gyro_bias_sigma_rps = 0;
  p.gyro_bias_walk_rps_per_sqrt_s = 0;
  p.gyro_noise_rps_per_sqrt_hz = 0;
  return p;
}

Vehicle::Vehicle(VehicleParams params, Pose start, std::uint64_t seed)
    : params_(params), rng_(hash_mix(seed, 0xD3A6)), flight_rng_(hash_mix(seed, 0xF11E)) {
  reset(start);
}

void Vehicle::reset(Pose start) {
  state_ = {};
  state_.position = start.position;
  start_z_ = start.position.z;
  state_.yaw = start.yaw;
  state_.draught_velocity = {params_.draught_velocity_mps * rng_.normal(),
                             params_.draught_velocity_mps * rng_.normal()};
  state_.draught_yaw_rate = params_.draught_yaw_rate_rps * rng_.normal();
  state_.speed_mps = params_.speed_mps + params_.speed_sigma_mps * flight_rng_.normal();
  state_.altitude_offset = params_.altitude_sigma_m * flight_rng_.normal();
  state_.position.z = start_z_ + state_.altitude_offset;
  state_.flap_phase = kTwoPi * flight_rng_.uniform();
  state_.gyro_bias = params_.gyro_bias_sigma_rps * flight_rng_.normal();
  state_.imu_heading = start.yaw;
}

void Vehicle::step() {
  const int n = std::max(1, params_.substeps);
  const double h = params_.frame_period_s / n;
  const double lag = 1.0 - std::exp(-h / params_.yaw_time_constant_s);
  // Exact discretisation of the OU process: keeps the stationary sigma for any step size.
  const double decay = std::exp(-h / params_.draught_time_constant_s);
  const double kick = std::sqrt(1.0 - decay * decay);
  const double target = std::clamp(state_.command_rps, -params_.max_yaw_rate_rps, params_.max_yaw_rate_rps);
  for (int i = 0; i < n; ++i) {
    // Exact solution over the substep: r(t) = target + (r0 - target) e^(-t/tau), and its
    // integral for the heading. |target| <= limit and r moves monotonically towards it, so the
    // rate never exceeds the limit.
    const double r0 = state_.yaw_rate;
    state_.yaw_rate = r0 + (target - r0) * lag;
    const double dyaw = target * h - (target - r0) * params_.yaw_time_constant_s * lag + state_.draught_yaw_rate * h;
    state_.yaw += dyaw;
    // The gyro sees the whole rotation (draughts included) plus its bias and white rate noise,
    // whose integral over h has sigma density * sqrt(h).
    state_.imu_heading += dyaw + state_.gyro_bias * h +
                          (params_.gyro_noise_rps_per_sqrt_hz > 0
                               ? params_.gyro_noise_rps_per_sqrt_hz * std::sqrt(h) * flight_rng_.normal()
                               : 0.0);
    if (params_.gyro_bias_walk_rps_per_sqrt_s > 0) {
      state_.gyro_bias += params_.gyro_bias_walk_rps_per_sqrt_s * std::sqrt(h) * flight_rng_.normal();
    }
    state_.position.x += (state_.speed_mps * std::cos(state_.yaw) + state_.draught_velocity.x) * h;
    state_.position.y += (state_.speed_mps * std::sin(state_.yaw) + state_.draught_velocity.y) * h;
    if (params_.speed_sigma_mps > 0) {
      state_.speed_mps = params_.speed_mps + ou_step(state_.speed_mps - params_.speed_mps, params_.speed_sigma_mps,
                                                     params_.speed_time_constant_s, h, flight_rng_);
    }
    if (params_.altitude_sigma_m > 0) {
      state_.altitude_offset = ou_step(state_.altitude_offset, params_.altitude_sigma_m,
                                       params_.altitude_time_constant_s, h, flight_rng_);
      state_.position.z = start_z_ + state_.altitude_offset;
    }
    state_.flap_phase = std::fmod(state_.flap_phase + kTwoPi * params_.flap_frequency_hz * h, kTwoPi);
    if (params_.draught_velocity_mps > 0) {
      state_.draught_velocity.x = decay * state_.draught_velocity.x + params_.draught_velocity_mps * kick * rng_.normal();
      state_.draught_velocity.y = decay * state_.draught_velocity.y + params_.draught_velocity_mps * kick * rng_.normal();
    }
    if (params_.draught_yaw_rate_rps > 0) {
      state_.draught_yaw_rate = decay * state_.draught_yaw_rate + params_.draught_yaw_rate_rps * kick * rng_.normal();
    }
    state_.t_s += h;
  }
}

Pose Vehicle::pose() const {
  Pose p;
  p.position = state_.position;
  p.position.z += params_.flap_heave_m * std::sin(state_.flap_phase);
  p.yaw = state_.yaw;
  p.pitch = params_.flap_pitch_rad * std::sin(state_.flap_phase);
  if (params_.bank_in_turns) p.roll = -std::atan(state_.speed_mps * state_.yaw_rate / 9.81);
  return p;
}

Pose Vehicle::motion_reference() const {
  const double t = params_.frame_period_s;
  const double w = kTwoPi * params_.flap_frequency_hz;
  const double flap_rate = w * std::cos(state_.flap_phase);  // d/dt sin(phase)
  Pose p = pose();
  p.position.x -= (state_.speed_mps * std::cos(state_.yaw) + state_.draught_velocity.x) * t;
  p.position.y -= (state_.speed_mps * std::sin(state_.yaw) + state_.draught_velocity.y) * t;
  p.position.z -= params_.flap_heave_m * flap_rate * t;
  p.yaw -= (state_.yaw_rate + state_.draught_yaw_rate) * t;
  p.pitch -= params_.flap_pitch_rad * flap_rate * t;
  return p;
}

std::optional<Contact> collision(const Scene& scene, Vec3 p, double radius) {
  const Contact c = scene.nearest(p);
  if (c.distance < radius) return c;
  return std::nullopt;
}

std::optional<Crossing> door_crossing(const Scene& scene, Vec3 a, Vec3 b) {
  for (std::size_t i = 0; i < scene.frames().size(); ++i) {
    const FrameObject& f = scene.frames()[i];
    if (!f.passable()) continue;
    const double da = dot(a - f.base, f.normal), db = dot(b - f.base, f.normal);
    if ((da > 0) == (db > 0) || da == db) continue;
    const Vec3 c = a + (da / (da - db)) * (b - a);
    const double l = dot(c - f.base, f.lateral), z = c.z - f.base.z;
    if (std::fabs(l) < 0.5 * f.width && z > 0 && z < f.height) {
      return Crossing{static_cast<int>(i), da > 0 ? 1 : -1, c};
    }
  }
  return std::nullopt;
}

const FrameObject* frame_at(const Scene& scene, Vec3 p) {
  for (const FrameObject& f : scene.frames()) {
    const Vec3 d = p - f.base;
    const double n = dot(d, f.normal), l = dot(d, f.lateral), z = d.z;
    const double lo = f.bottom_bar ? -f.bar : 0.0;
    if (std::fabs(n) <= 0.1 + f.bar && std::fabs(l) <= 0.5 * f.width + f.bar + 1e-9 &&
        z >= lo - 1e-9 && z <= f.height + f.bar + 1e-9) {
      return &f;
    }
  }
  return nullptr;
}

}  // namespace stereohil::world
