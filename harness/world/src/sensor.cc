#include "stereohil/world/sensor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sensor_stage.h"
#include "stereohil/board_spec.h"

namespace stereohil::world {
namespace {

double unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }  // [0, 1)

// A smooth random process in [lo, hi]: uniform values at knots `period` apart, joined by
// smoothstep (continuous in value and slope), a pure function of (key, t).
double smooth_process(std::uint64_t key, double t, double period, double lo, double hi) {
  const double u = t / period;
  const double k = std::floor(u);
  const double w = u - k, s = w * w * (3.0 - 2.0 * w);
  const auto knot = static_cast<std::uint64_t>(static_cast<std::int64_t>(k));
  const double a = unit(hash_mix(key, knot)), b = unit(hash_mix(key, knot + 1));
  return lo + (hi - lo) * (a + (b - a) * s);
}

// Tags that keep the sensor's random streams apart from each other and from the scene's.
constexpr std::uint64_t kGainTag = 0x4741494E;      // "GAIN"
constexpr std::uint64_t kMismatchTag = 0x4D49534D;  // "MISM"
constexpr std::uint64_t kShiftTag = 0x53484654;     // "SHFT"


void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("sensor model: ") + what);
}

}  // namespace

SensorModel SensorModel::ideal() { return SensorModel{}; }

SensorModel SensorModel::board() {
  // Sources and reasoning per value: docs/DESIGN.md "Honest simulation", table "Camera model".
  SensorModel m;
  m.noise_sigma = 3.0;
  m.row_noise_sigma = 1.0;
  m.gain_min = 0.7;
  m.gain_max = 1.3;
  m.gain_period_s = 1.0;
  m.lr_gain_mismatch = 0.10;
  m.gamma = 0.45;
  m.vignetting_corner = 0.469;  // cos^4 of the 34.4 deg half-diagonal field
  m.exposure_s = 0.020;
  m.max_vertical_shift_px = 0.5;
  return m;
}

void SensorModel::validate() const {
  require(std::isfinite(noise_sigma) && noise_sigma >= 0 && noise_sigma <= 64, "noise_sigma must be in 0..64");
  require(std::isfinite(row_noise_sigma) && row_noise_sigma >= 0 && row_noise_sigma <= 64,
          "row_noise_sigma must be in 0..64");
  require(gain_min > 0 && gain_min <= gain_max && gain_max <= 16, "gain range must satisfy 0 < gain_min <= gain_max <= 16");
  require(gain_period_s > 0 && std::isfinite(gain_period_s), "gain_period_s must be > 0");
  require(lr_gain_mismatch >= 0 && lr_gain_mismatch < 1, "lr_gain_mismatch must be in [0, 1)");
  require(gamma > 0 && gamma <= 4, "gamma must be in (0, 4]");
  require(vignetting_corner > 0 && vignetting_corner <= 1, "vignetting_corner must be in (0, 1]");
  require(exposure_s >= 0 && exposure_s <= board::kFramePeriodS,
          "exposure_s must be in 0..one frame period (1/26 s)");
  require(max_vertical_shift_px >= 0 && max_vertical_shift_px <= 4, "max_vertical_shift_px must be in 0..4");
}

std::optional<SensorModel> sensor_preset(std::string_view name) {
  if (name == "ideal") return SensorModel::ideal();
  if (name == "board") return SensorModel::board();
  return std::nullopt;
}

std::string sensor_preset_list() { return "ideal, board"; }

SensorFrame sensor_frame(const SensorModel& m, std::uint32_t seed, std::uint64_t frame_index) {
  SensorFrame f;
  const double t = static_cast<double>(frame_index) * board::kFramePeriodS;
  const double common = m.gain_min == m.gain_max
                            ? m.gain_min
                            : smooth_process(hash_mix(seed, kGainTag), t, m.gain_period_s, m.gain_min, m.gain_max);
  for (int c = 0; c < 2; ++c) {
    const double h = 0.5 * m.lr_gain_mismatch;
    const double mis = h == 0 ? 0.0
                              : smooth_process(hash_mix(seed, kMismatchTag, static_cast<std::uint64_t>(c)), t,
                                               m.gain_period_s, -h, h);
    f.gain[c] = common * (1.0 + mis);
    f.output_gain[c] = m.gamma == 1.0 ? f.gain[c] : std::pow(f.gain[c], m.gamma);
  }
  f.right_shift_px = m.max_vertical_shift_px * (2.0 * unit(hash_mix(seed, kShiftTag)) - 1.0);
  return f;
}

namespace detail {

std::vector<float> vignetting_table(const SensorModel& m, const CameraModel& cam) {
  if (m.vignetting_corner >= 1.0) return {};
  // (1 + k r^2)^-2 with r in focal lengths; k fixed by the value at the corner pixel's centre.
  const double rc2 = (cam.cx * cam.cx + cam.cy * cam.cy) / (cam.focal_px * cam.focal_px);
  const double k = (1.0 / std::sqrt(m.vignetting_corner) - 1.0) / rc2;
  std::vector<float> v(static_cast<std::size_t>(cam.width * cam.height));
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const double dx = (x - cam.cx) / cam.focal_px, dy = (y - cam.cy) / cam.focal_px;
      const double q = 1.0 + k * (dx * dx + dy * dy);
      v[static_cast<std::size_t>(y * cam.width + x)] = static_cast<float>(std::pow(1.0 / (q * q), m.gamma));
    }
  }
  return v;
}

ExposureMotion exposure_motion(const SensorModel& m, const Pose& pose, const Pose& previous,
                               double right_offset_m) {
  ExposureMotion e;
  if (m.exposure_s <= 0) return e;
  const double rate = 1.0 / board::kFramePeriodS;
  const Vec3 vel = rate * (pose.position - previous.position);
  const double wy = rate * wrap_angle(pose.yaw - previous.yaw), wp = rate * (pose.pitch - previous.pitch),
               wr = rate * (pose.roll - previous.roll);
  if (dot(vel, vel) == 0 && wy == 0 && wp == 0 && wr == 0) return e;
  e.active = true;
  const CameraAxes a0 = camera_axes(pose);
  const Vec3 c0 = pose.position + right_offset_m * a0.right;
  const Vec3 b0[3] = {a0.right, a0.down, a0.forward};
  for (int end = 0; end < 2; ++end) {
    const double tau = (end == 0 ? -0.5 : 0.5) * m.exposure_s;
    Pose p = pose;
    p.position = pose.position + tau * vel;
    p.yaw += tau * wy;
    p.pitch += tau * wp;
    p.roll += tau * wr;
    const CameraAxes a = camera_axes(p);
    const Vec3 c = p.position + right_offset_m * a.right;
    const Vec3 b[3] = {a.right, a.down, a.forward};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) e.m[end][i * 3 + j] = static_cast<float>(dot(b[i], b0[j]));
      e.t[end][i] = static_cast<float>(dot(b[i], c0 - c));
    }
  }
  return e;
}

void motion_blur(const ExposureMotion& mo, const CameraModel& cam, const float* values,
                 const float* depth, float* out) {
  const int w = cam.width, h = cam.height;
  const std::size_t n = static_cast<std::size_t>(w * h);
  if (!mo.active) {
    std::copy(values, values + n, out);
    return;
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) out[static_cast<std::size_t>(y * w + x)] = blur_pixel(mo, cam, values, depth, x, y);
  }
}

void expose(const SensorModel& m, const float* values, const float* vignetting, float output_gain,
            std::uint64_t noise_key, int width, int height, std::uint8_t* out) {
  const float sigma = static_cast<float>(m.noise_sigma), row_sigma = static_cast<float>(m.row_noise_sigma);
  const std::uint64_t row_key = hash_mix(noise_key, kRowTag);
  for (int y = 0; y < height; ++y) {
    const float row = row_noise(row_sigma, row_key, y);
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * width + x);
      out[i] = expose_pixel(values[i], vignetting, output_gain, row, sigma, noise_key, i);
    }
  }
}

}  // namespace detail
}  // namespace stereohil::world
