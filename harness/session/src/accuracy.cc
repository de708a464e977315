#include "stereohil/session/accuracy.h"

#include <algorithm>
#include <cmath>

#include "stereohil/session/session.h"

namespace stereohil::session {

double bearing_of(double x_px) {
  constexpr double kFovX = 57.4 * 3.14159265358979323846 / 180.0;
  return (x_px - 64.0) / 128.0 * kFovX;
}

void DoorAccuracy::add(const std::vector<TruthDoor>& doors, const proto::Result* result) {
  ++frames_;
  const bool must = std::any_of(doors.begin(), doors.end(), [](const TruthDoor& d) { return d.must_detect; });
  if (must) ++with_door_;
  if (result == nullptr) {
    ++lost_;
    if (must) ++misses_;
    return;
  }
  bool matched = false;
  if (result->door_valid) {
    for (const auto& d : doors) {
      double x0 = d.corners[0][0], x1 = x0, y0 = d.corners[0][1], y1 = y0;
      for (const auto& c : d.corners) {
        x0 = std::min(x0, c[0]);
        x1 = std::max(x1, c[0]);
        y0 = std::min(y0, c[1]);
        y1 = std::max(y1, c[1]);
      }
      const double cx = result->door.cx, cy = result->door.cy;
      if (cx >= x0 - kMatchMarginPx && cx <= x1 + kMatchMarginPx && cy >= y0 - kMatchMarginPx &&
          cy <= y1 + kMatchMarginPx) {
        matched = true;
        bearing_errors_.push_back(std::abs(static_cast<double>(result->door.bearing_rad) - d.bearing_rad));
        break;
      }
    }
    if (matched) {
      ++tp_;
    } else {
      ++fp_;
    }
  }
  if (must && !matched) ++misses_;
}

nlohmann::json DoorAccuracy::to_json() const {
  const Percentiles b = percentiles(bearing_errors_);
  double mean = 0;
  for (double e : bearing_errors_) mean += e;
  if (!bearing_errors_.empty()) mean /= static_cast<double>(bearing_errors_.size());
  const double reported = static_cast<double>(tp_ + fp_);
  return {{"frames", frames_},
          {"frames_with_door_in_view", with_door_},
          {"true_positives", tp_},
          {"false_positives", fp_},
          {"misses", misses_},
          {"lost_frames", lost_},
          {"precision", reported > 0 ? static_cast<double>(tp_) / reported : 0.0},
          // Share of the must-detect frames that were detected. Not tp / with_door: hits on doors
          // partly out of view are true positives but not in the denominator (recall came out > 1).
          {"recall", with_door_ > 0 ? static_cast<double>(with_door_ - misses_) / static_cast<double>(with_door_)
                                    : 0.0},
          {"bearing_error_rad",
           {{"mean", mean}, {"p50", b.p50}, {"p95", b.p95}, {"max", b.max}, {"count", b.count}}}};
}

}  // namespace stereohil::session
