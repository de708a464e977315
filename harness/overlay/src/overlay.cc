#include "stereohil/overlay/overlay.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace stereohil::overlay {
namespace {

constexpr int kW = core::kWidth * kScale, kH = core::kHeight * kScale;

cv::Point at(double x, double y) {
  // +0.5: pixel (i, j) has its centre at (i, j) and covers [i - 0.5, i + 0.5].
  return {static_cast<int>(std::lround((x + 0.5) * kScale)), static_cast<int>(std::lround((y + 0.5) * kScale))};
}

void text(cv::Mat& img, const std::string& s, cv::Point p, const cv::Scalar& c, double size = 0.45) {
  // A dark halo under light text keeps labels readable on any background.
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, size, colour::kBlack, 3, cv::LINE_AA);
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, size, c, 1, cv::LINE_AA);
}

cv::Vec3b viridis(double t) {
  // Five anchors of matplotlib's viridis, linearly interpolated (BGR).
  static const double a[5][3] = {{84, 1, 68}, {139, 82, 59}, {140, 144, 33}, {99, 201, 93}, {37, 231, 253}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  const double f = t - i;
  cv::Vec3b out;
  for (int k = 0; k < 3; ++k) out[k] = static_cast<std::uint8_t>(std::lround(a[i][k] + f * (a[i + 1][k] - a[i][k])));
  return out;
}

}  // namespace

void draw_gate(cv::Mat& bgr, const proto::Gate& g, const cv::Scalar& c, int thickness) {
  const double cs = std::cos(g.theta), sn = std::sin(g.theta);
  const double hx[4] = {-g.half_width, g.half_width, g.half_width, -g.half_width};
  const double hy[4] = {-g.half_height, -g.half_height, g.half_height, g.half_height};
  std::vector<cv::Point> pts;
  for (int i = 0; i < 4; ++i) pts.push_back(at(g.cx + cs * hx[i] - sn * hy[i], g.cy + sn * hx[i] + cs * hy[i]));
  cv::polylines(bgr, pts, true, c, thickness, cv::LINE_AA);
}

cv::Mat disparity_preview(const core::DisparityMap& map, double max_px) {
  const int bar_h = 46;
  cv::Mat img(kH + bar_h, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat view = img(cv::Rect(0, 0, kW, kH));
  for (int y = 0; y < core::kHeight; ++y) {
    for (int x = 0; x < core::kWidth; ++x) {
      const std::uint16_t v = map.at(x, y);
      const cv::Vec3b c = v == 0 ? cv::Vec3b(50, 50, 50) : viridis(v / static_cast<double>(core::kDisparityScale) / max_px);
      view(cv::Rect(x * kScale, y * kScale, kScale, kScale)).setTo(cv::Scalar(c[0], c[1], c[2]));
    }
  }
  // Scale bar: the colour ramp with ticks every 2 px of disparity, "no match" swatch at the left.
  const int x0 = 90, x1 = kW - 14, y0 = kH + 6, y1 = kH + 20;
  for (int x = x0; x <= x1; ++x) {
    const cv::Vec3b c = viridis(static_cast<double>(x - x0) / (x1 - x0));
    cv::line(img, {x, y0}, {x, y1}, cv::Scalar(c[0], c[1], c[2]));
  }
  cv::rectangle(img, cv::Rect(6, y0, 14, y1 - y0), cv::Scalar(50, 50, 50), cv::FILLED);
  cv::putText(img, "none", {24, y1}, cv::FONT_HERSHEY_SIMPLEX, 0.4, colour::kBlack, 1, cv::LINE_AA);
  for (int d = 0; d <= static_cast<int>(max_px); d += 2) {
    const int x = x0 + static_cast<int>(std::lround(d / max_px * (x1 - x0)));
    cv::line(img, {x, y1}, {x, y1 + 4}, colour::kBlack);
    const std::string label = std::to_string(d);
    cv::putText(img, label, {x - 4 * static_cast<int>(label.size()), y1 + 17}, cv::FONT_HERSHEY_SIMPLEX, 0.38,
                colour::kBlack, 1, cv::LINE_AA);
  }
  cv::putText(img, "px", {x1 - 2, y0 - 2}, cv::FONT_HERSHEY_SIMPLEX, 0.35, colour::kBlack, 1, cv::LINE_AA);
  return img;
}

cv::Mat frame_overlay(const FrameView& v, OverlayCounts* counts) {
  cv::Mat gray(core::kHeight, core::kWidth, CV_8UC1, const_cast<std::uint8_t*>(v.left));
  cv::Mat big, left;
  cv::resize(gray, big, cv::Size(kW, kH), 0, 0, cv::INTER_NEAREST);
  cv::cvtColor(big, left, cv::COLOR_GRAY2BGR);
  OverlayCounts n;
  if (v.map != nullptr) {
    for (int y = 0; y < core::kHeight; ++y) {
      for (int x = 0; x < core::kWidth; ++x) {
        const std::uint16_t d = v.map->at(x, y);
        if (d == 0) continue;
        ++n.matched;
        if (v.droplet == nullptr) continue;
        const int tx = v.turn_direction >= 0 ? x : core::kWidth - 1 - x;  // the right turn mirrors the table
        const std::uint16_t thr = v.droplet->at(tx, y);
        if (thr != core::kDropletNever && d > thr) {
          ++n.inside;
          left(cv::Rect(x * kScale, y * kScale, kScale, kScale)).setTo(colour::kVermillion);
        }
      }
    }
  }
  if (v.gap_column) {
    const cv::Point top = at(*v.gap_column, -0.5), bottom = at(*v.gap_column, core::kHeight - 0.5);
    cv::line(left, top, bottom, colour::kBlue, 2, cv::LINE_AA);
    text(left, "free gap", top + cv::Point(4, 30), colour::kBlue);
  }
  for (const auto& t : v.truth) {
    std::vector<cv::Point> pts;
    for (const auto& c : t.corners) pts.push_back(at(c[0], c[1]));
    cv::polylines(left, pts, true, t.must_detect ? colour::kYellow : colour::kSky, 1, cv::LINE_AA);
  }
  for (std::size_t i = 0; i < v.gates.size(); ++i) {
    const proto::Gate& g = v.gates[i];
    draw_gate(left, g, colour::kOrange, 1);
    text(left, fmt::format("g{}", i), at(g.cx - g.half_width, g.cy - g.half_height) + cv::Point(2, 14), colour::kOrange, 0.42);
  }
  if (v.door) {
    const proto::Gate& d = *v.door;
    draw_gate(left, d, colour::kGreen, 2);
    const cv::Point c = at(d.cx, d.cy);
    cv::drawMarker(left, c, colour::kGreen, cv::MARKER_CROSS, 14, 2, cv::LINE_AA);
    text(left, fmt::format("door f={:.2f} b={:+.3f} rad", d.fitness, d.bearing_rad), c + cv::Point(8, -8), colour::kGreen);
  }
  // Legend strip under the frame.
  cv::Mat legend(46, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  int lx = 6;
  auto item = [&](const cv::Scalar& c, const std::string& s) {
    cv::rectangle(legend, cv::Rect(lx, 10, 14, 10), c, cv::FILLED);
    cv::putText(legend, s, {lx + 18, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.38, colour::kBlack, 1, cv::LINE_AA);
    lx += 24 + 7 * static_cast<int>(s.size());
  };
  item(colour::kOrange, "gates (g<idx>)");
  item(colour::kGreen, "door");
  item(colour::kYellow, "true door");
  item(colour::kVermillion, "inside droplet");
  item(colour::kBlue, "free gap");
  if (v.map != nullptr) {
    cv::putText(legend, fmt::format("{} matches, {} inside the droplet", n.matched, n.inside), {6, 38},
                cv::FONT_HERSHEY_SIMPLEX, 0.38, colour::kBlack, 1, cv::LINE_AA);
  }
  cv::Mat left_col;
  cv::vconcat(left, legend, left_col);
  cv::Mat body = left_col;
  if (v.map != nullptr) {
    cv::Mat disp = disparity_preview(*v.map, v.max_disparity_px);
    cv::Mat gap(left_col.rows, 12, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::Mat disp_col(left_col.rows, disp.cols, CV_8UC3, cv::Scalar(255, 255, 255));
    disp.copyTo(disp_col(cv::Rect(0, 0, disp.cols, std::min(disp.rows, disp_col.rows))));
    cv::hconcat(std::vector<cv::Mat>{left_col, gap, disp_col}, body);
  }
  const int line_h = 20;
  cv::Mat head(static_cast<int>(v.header.size()) * line_h + (v.header.empty() ? 0 : 8), body.cols, CV_8UC3,
               cv::Scalar(255, 255, 255));
  for (std::size_t i = 0; i < v.header.size(); ++i) {
    cv::putText(head, v.header[i], {6, 18 + static_cast<int>(i) * line_h}, cv::FONT_HERSHEY_SIMPLEX, 0.48,
                colour::kBlack, 1, cv::LINE_AA);
  }
  cv::Mat out;
  if (head.rows > 0) {
    cv::vconcat(head, body, out);
  } else {
    out = body;
  }
  if (counts != nullptr) *counts = n;
  return out;
}

}  // namespace stereohil::overlay
