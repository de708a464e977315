// The per-pixel stages of the camera model (sensor.h) that the renderer runs on each view after
// shading: motion blur over the exposure, then gain x vignetting, row and pixel noise and
// quantisation. Private to the world module.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "stereohil/world/camera.h"
#include "stereohil/world/math.h"
#include "stereohil/world/sensor.h"

namespace stereohil::world::detail {

// Output-level vignetting factor per pixel, row-major: relative illumination ^ gamma. Computed
// once per renderer so that the per-frame pass needs no transcendental function.
std::vector<float> vignetting_table(const SensorModel& model, const CameraModel& cam);

// The rigid motion of one camera between the start and the end of its exposure, as maps from
// the camera frame at the frame's pose: p_end = m[1] p + t[1], p_start = m[0] p + t[0].
struct ExposureMotion {
  bool active = false;
  float m[2][9] = {};
  float t[2][3] = {};
};
// `previous` is the pose one frame period before `pose`; the motion is extrapolated linearly over
// [-exposure/2, +exposure/2] around `pose`. right_offset_m: the camera's offset along the right
// axis (0 for the left camera, the baseline for the right one).
ExposureMotion exposure_motion(const SensorModel& model, const Pose& pose, const Pose& previous,
                               double right_offset_m);

// Averages `values` along each pixel's image motion over the exposure (a box over the path,
// bilinear taps at most 1 px apart). depth: the view's depth per pixel (Z, 0 = nothing hit, seen
// at infinity). cam must be the view's camera (principal point included).
void motion_blur(const ExposureMotion& motion, const CameraModel& cam, const float* values,
                 const float* depth, float* out);

// Gain, vignetting, row noise, pixel noise, rounding and clipping to 0..255. vignetting may be
// null (none). noise_key seeds the noise of this view and frame.
void expose(const SensorModel& model, const float* values, const float* vignetting,
            float output_gain, std::uint64_t noise_key, int width, int height, std::uint8_t* out);

// The same two stages 8 pixels at a time (sensor_avx2.cc), bit-identical; null where the build
// or the CPU has no AVX2.
using MotionBlurKernel = void (*)(const ExposureMotion&, const CameraModel&, const float* values,
                                  const float* depth, float* out);
using ExposeKernel = void (*)(const SensorModel&, const float* values, const float* vignetting,
                              float output_gain, std::uint64_t noise_key, int width, int height,
                              std::uint8_t* out);
MotionBlurKernel motion_blur_avx2();
ExposeKernel expose_avx2();

// ---- The per-pixel arithmetic both kinds of kernel share (scalar; the AVX2 kernels use it for
// the pixels left over when a row is not a multiple of 8 wide and mirror it lane for lane).

inline constexpr std::uint64_t kRowTag = 0x524F5753;  // "ROWS": the row noise's stream
inline constexpr std::uint64_t kNoiseStep = 0x9E3779B97F4A7C15ull;
inline constexpr float kSqrt3 = 1.7320508f;

// Zero-mean, variance 1/3 from one 64-bit hash: the sum of four 16-bit uniforms (close enough to
// Gaussian for sensor noise, and cheap). Callers scale by sigma, then by sqrt(3), in that order:
// the ideal model's images stay bit-identical to the renderer's before the camera model.
inline float sum4_of(std::uint64_t r) {
  r = (r ^ (r >> 30)) * 0xBF58476D1CE4E5B9ull;
  r = (r ^ (r >> 27)) * 0x94D049BB133111EBull;
  r ^= r >> 31;
  const float s4 = static_cast<float>(r & 0xFFFF) + static_cast<float>((r >> 16) & 0xFFFF) +
                   static_cast<float>((r >> 32) & 0xFFFF) + static_cast<float>(r >> 48);
  return s4 / 65536.0f - 2.0f;
}

// Row y's noise offset (0 without row noise).
inline float row_noise(float row_sigma, std::uint64_t row_key, int y) {
  return row_sigma > 0 ? row_sigma * sum4_of(row_key + static_cast<std::uint64_t>(y + 1) * kNoiseStep) * kSqrt3
                       : 0.0f;
}

// Pixel i of expose().
inline std::uint8_t expose_pixel(float value, const float* vignetting, float output_gain, float row,
                                 float sigma, std::uint64_t noise_key, std::size_t i) {
  float g = value * (vignetting ? vignetting[i] * output_gain : output_gain);
  g += row;
  // One splitmix64 round per pixel: plenty for noise, a quarter of hash_mix's cost.
  if (sigma > 0) g += sigma * sum4_of(noise_key + (i + 1) * kNoiseStep) * kSqrt3;
  return static_cast<std::uint8_t>(std::clamp(g, 0.0f, 255.0f) + 0.5f);
}

// Pixel (x, y) of motion_blur().
inline float blur_pixel(const ExposureMotion& mo, const CameraModel& cam, const float* values,
                        const float* depth, int x, int y) {
  const int w = cam.width, h = cam.height;
  const float f = static_cast<float>(cam.focal_px), cx = static_cast<float>(cam.cx),
              cy = static_cast<float>(cam.cy), inv_f = 1.0f / f;
  auto at = [&](float sx, float sy) {
    sx = std::clamp(sx, 0.0f, static_cast<float>(w - 1));
    sy = std::clamp(sy, 0.0f, static_cast<float>(h - 1));
    const int x0 = std::min(static_cast<int>(sx), w - 2), y0 = std::min(static_cast<int>(sy), h - 2);
    const float fx = sx - static_cast<float>(x0), fy = sy - static_cast<float>(y0);
    const float* r0 = values + y0 * w + x0;
    const float* r1 = r0 + w;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  };
  const std::size_t i = static_cast<std::size_t>(y * w + x);
  const float xn = (static_cast<float>(x) - cx) * inv_f, yn = (static_cast<float>(y) - cy) * inv_f;
  const float z = depth[i];
  // Nothing hit: a direction (at infinity), which only the rotation moves.
  const float px = z > 0 ? z * xn : xn, py = z > 0 ? z * yn : yn, pz = z > 0 ? z : 1.0f;
  const float tw = z > 0 ? 1.0f : 0.0f;
  float ex[2], ey[2];
  bool ok = true;
  for (int e = 0; e < 2; ++e) {
    const float* m = mo.m[e];
    const float qx = m[0] * px + m[1] * py + m[2] * pz + tw * mo.t[e][0];
    const float qy = m[3] * px + m[4] * py + m[5] * pz + tw * mo.t[e][1];
    const float qz = m[6] * px + m[7] * py + m[8] * pz + tw * mo.t[e][2];
    if (qz <= 1e-3f) {
      ok = false;
      break;
    }
    ex[e] = f * qx / qz;
    ey[e] = f * qy / qz;
  }
  const float dx = ok ? ex[1] - ex[0] : 0.0f, dy = ok ? ey[1] - ey[0] : 0.0f;
  const float len = std::max(std::fabs(dx), std::fabs(dy));
  if (len < 0.05f) return values[i];
  // The pixel integrates what crosses it while the image moves by (dx, dy), centred on the
  // frame's pose (the exposure's middle): a box, sampled by the midpoint rule (tap k stands
  // for the k-th of `taps` equal parts of the path, each under 1 px).
  const int taps = std::min(32, static_cast<int>(std::ceil(len)) + 1);
  const float step = 1.0f / static_cast<float>(taps);
  float acc = 0;
  for (int k = 0; k < taps; ++k) {
    const float s = (static_cast<float>(k) + 0.5f) * step - 0.5f;
    acc += at(static_cast<float>(x) - s * dx, static_cast<float>(y) - s * dy);
  }
  return acc / static_cast<float>(taps);
}

}  // namespace stereohil::world::detail
