// What the board saw and answered, as images: the left frame with the gates it found (numbered
// as in the JSON, 0-based), the door it chose (centre and fitness), the true door where the
// source knows it, the droplet's obstacle pixels (matches inside the droplet) and the free gap it
// steered at, and beside it the disparity map colour-mapped with a scale bar. Colours are Okabe &
// Ito's colour-blind-safe set.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "stereohil/core/droplet.h"
#include "stereohil/core/stereo.h"
#include "stereohil/protocol/messages.h"

namespace stereohil::overlay {

inline constexpr int kScale = 4;  // every image pixel drawn as 4 x 4, so 1 px lines stay visible

// The map in core units (1/16 px, 0 = no match) colour-mapped over 0..max_disparity_px (viridis),
// unmatched pixels dark gray, at kScale, with a labelled scale bar underneath (8-bit BGR).
cv::Mat disparity_preview(const core::DisparityMap& map, double max_disparity_px);

struct TrueDoor {
  std::array<std::array<double, 2>, 4> corners{};  // TL, TR, BR, BL, px
  bool must_detect = true;
};

struct FrameView {
  const std::uint8_t* left = nullptr;   // 128 x 96 gray
  const core::DisparityMap* map = nullptr;
  const core::DropletTable* droplet = nullptr;  // nullptr: no obstacle pixels drawn
  int turn_direction = 1;               // selects the droplet's side (+1 left)
  std::optional<double> gap_column;     // the free gap the droplet steered at (px), drawn as a line
  double max_disparity_px = core::kMaxDisparityRange - 1;  // top of the colour scale
  std::vector<proto::Gate> gates;       // as the result listed them
  std::optional<proto::Gate> door;
  std::vector<TrueDoor> truth;
  std::vector<std::string> header;      // text lines above the images
};

struct OverlayCounts {
  std::uint32_t matched = 0;  // matches in the map
  std::uint32_t inside = 0;   // of them inside the droplet
};

// The left frame with its annotations and, when view.map is set, the disparity preview beside it.
cv::Mat frame_overlay(const FrameView& view, OverlayCounts* counts = nullptr);

// One gate's rectangle drawn onto an image at kScale (pixel centres mapped as in the core).
void draw_gate(cv::Mat& bgr, const proto::Gate& gate, const cv::Scalar& colour, int thickness);

// Okabe-Ito colours as BGR.
namespace colour {
inline const cv::Scalar kBlue(178, 114, 0), kVermillion(0, 94, 213), kGreen(115, 158, 0), kPurple(167, 121, 204),
    kOrange(0, 159, 230), kSky(233, 180, 86), kYellow(66, 228, 240), kWhite(255, 255, 255), kBlack(0, 0, 0);
}

}  // namespace stereohil::overlay
