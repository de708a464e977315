#include "stereohil/core/params.h"

#include "stereohil/core/stereo.h"

namespace stereohil::core {
namespace {

// NaN fails every comparison, so `in(v, lo, hi)` also rejects NaN.
inline bool in(float v, float lo, float hi) { return v >= lo && v <= hi; }
inline bool positive(float v, float hi) { return v > 0.0f && v <= hi; }

}  // namespace

proto::Status validate(const Params& p) {
  const bool ok =
      p.disparity_range >= 1 && p.disparity_range <= kMaxDisparityRange &&
      p.min_disparity <= kMaxMinDisparity && p.distinct_ratio_q8 >= 256 && p.subpixel <= 1 &&
      p.gradient_threshold <= 255 * 2 &&
      positive(p.speed_mps, 20.0f) && positive(p.avoid_rate_rps, 10.0f) &&
      in(p.margin_m, 0.0f, 10.0f) && in(p.reaction_time_s, 0.0f, 10.0f) &&
      positive(p.half_height_m, 10.0f) && in(p.focal_px, 10.0f, 10000.0f) &&
      positive(p.baseline_m, 2.0f) &&
      p.n_max_gates >= 1 && p.n_max_gates <= proto::kMaxGates && p.min_side_px >= 2 &&
      p.min_side_px <= 64 && p.gray_min <= p.gray_max && in(p.min_fitness, 0.0f, 1.0f) &&
      in(p.door_aspect_min, 0.0f, 100.0f) && in(p.door_centerline_max, 0.0f, 1.0f) &&
      p.door_sides >= 2 && p.door_sides <= 4 &&
      positive(p.bearing_lpf_alpha, 1.0f) && in(p.max_heading_error_rad, 0.0f, 3.2f) &&
      in(p.door_close_height_rad, 0.0f, 3.2f) && in(p.traverse_time_s, 0.0f, 600.0f) &&
      in(p.offset_angle_rad, -3.2f, 3.2f) && in(p.offset_time_s, 0.0f, 600.0f) &&
      positive(p.frame_period_s, 1.0f) && in(p.heading_gain_per_s, 0.0f, 100.0f) &&
      in(p.max_turn_rate_rps, p.avoid_rate_rps, 10.0f);
  return ok ? proto::Status::kOk : proto::Status::kBadValue;
}

}  // namespace stereohil::core
