// `stereohil vision stereo|gates`: the firmware core in-process on PNG files.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <memory>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "cli.h"
#include "stereohil/core/snake_gate.h"
#include "stereohil/core/stereo.h"
#include "stereohil/frame/stereo_score.h"
#include "stereohil/recording/png.h"
#include "stereohil/recording/recording.h"
#include "stereohil/overlay/overlay.h"
#include "stereohil/protocol_json/protocol_json.h"

namespace stereohil::cli {
namespace {

// The core takes exactly what the board's cameras give: 128 x 96, 8-bit gray. Colour input is
// converted (documented in the README); anything else is refused from the PNG header, before a
// pixel is decoded, rather than silently resampled.
std::vector<std::uint8_t> read_png_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path + ": no such file");
  // A 128 x 96 PNG is a few kB; even with metadata chunks nothing near this is one.
  constexpr std::uintmax_t kMaxFileBytes = 16u << 20;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxFileBytes) {
    throw InputError(path + ": " + std::to_string(size) + " bytes, too large for a 128x96 PNG");
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.eof() && in.fail()) throw InputError(path + ": cannot read");
  return bytes;
}

std::vector<std::uint8_t> load_gray(const std::string& path, bool quiet) {
  const std::vector<std::uint8_t> bytes = read_png_file(path);
  const std::string at = path + ": ";
  try {
    const recording::PngHeader h = recording::read_png_header(bytes, at);
    if (h.width != core::kWidth || h.height != core::kHeight) {
      throw InputError(at + std::to_string(h.width) + "x" + std::to_string(h.height) +
                       ", expected 128x96 (the board's stereo-mode size)");
    }
    if (h.bit_depth == 16) throw InputError(at + "16-bit samples, expected 8-bit gray");
    if (h.colour_type == 4) throw InputError(at + "grayscale with alpha, expected gray (or colour, converted)");
    const recording::PngImage img = recording::decode_png(bytes, at, core::kWidth);
    if (img.bytes_per_sample != 1 || img.width != core::kWidth || img.height != core::kHeight) {
      throw InputError(at + "decodes to an unexpected image type");
    }
    if (img.channels == 1) return img.data;
    cv::Mat colour(core::kHeight, core::kWidth, img.channels == 3 ? CV_8UC3 : CV_8UC4,
                   const_cast<std::uint8_t*>(img.data.data()));
    cv::Mat gray;
    cv::cvtColor(colour, gray, img.channels == 3 ? cv::COLOR_RGB2GRAY : cv::COLOR_RGBA2GRAY);
    if (!quiet) std::fprintf(stderr, "stereohil: %s: colour image converted to gray (BT.601 luma)\n", path.c_str());
    return std::vector<std::uint8_t>(gray.datastart, gray.dataend);
  } catch (const recording::RecordingError& e) {
    throw InputError(e.what());
  }
}

// Disparity truth as recordings store it: 16-bit gray, 128 x 96, d = value / 256, 0 = unknown.
std::vector<std::uint16_t> load_truth(const std::string& path) {
  const std::vector<std::uint8_t> bytes = read_png_file(path);
  const std::string at = path + ": ";
  try {
    const recording::PngHeader h = recording::read_png_header(bytes, at);
    if (h.width != core::kWidth || h.height != core::kHeight) {
      throw InputError(at + std::to_string(h.width) + "x" + std::to_string(h.height) + ", expected 128x96 like the pair");
    }
    if (h.bit_depth != 16 || h.colour_type != 0) {
      throw InputError(at + std::to_string(h.bit_depth) + "-bit " + recording::png_colour_name(h.colour_type) +
                       ", expected 16-bit grayscale disparity (value/256 = px)");
    }
    const recording::PngImage img = recording::decode_png(bytes, at, core::kWidth);
    if (img.bytes_per_sample != 2 || img.channels != 1) throw InputError(at + "decodes to an unexpected image type");
    std::vector<std::uint16_t> out(core::kPixels);
    std::memcpy(out.data(), img.data.data(), out.size() * sizeof(std::uint16_t));
    return out;
  } catch (const recording::RecordingError& e) {
    throw InputError(e.what());
  }
}

}  // namespace

nlohmann::json gate_json(const proto::Gate& g) {
  return {{"cx", g.cx},
          {"cy", g.cy},
          {"half_width", g.half_width},
          {"half_height", g.half_height},
          {"theta", g.theta},
          {"fitness", g.fitness},
          {"sides", g.sides},
          {"bearing_rad", g.bearing_rad},
          {"elevation_rad", g.elevation_rad},
          {"width_rad", g.width_rad},
          {"height_rad", g.height_rad}};
}

// --config FILE, or the defaults; the core's own validation has the last word.
core::Params load_params(const std::string& config) {
  core::Params p;
  if (!config.empty()) {
    try {
      p = protocol_json::load_params_file(config);
    } catch (const protocol_json::ConfigError& e) {
      throw InputError(e.what());
    }
  }
  if (core::validate(p) != proto::Status::kOk) throw InputError(config + ": the core refuses these parameters");
  return p;
}

int vision_stereo_command(const VisionArgs& a) {
  const std::string& out = a.out;
  const bool json = a.json;
  check_png_name(out, "--out");
  check_png_name(a.preview, "--preview");
  const auto left = load_gray(a.left, json);
  const auto right = load_gray(a.right, json);
  const std::vector<std::uint16_t> truth = a.truth.empty() ? std::vector<std::uint16_t>() : load_truth(a.truth);
  const core::Params params = load_params(a.config);
  auto map = std::make_unique<core::DisparityMap>();
  auto ws = std::make_unique<core::StereoWorkspace>();
  const core::StereoStats stats = core::compute_disparity(left.data(), right.data(), params, ws.get(), map.get());
  if (!out.empty()) {
    cv::Mat disp(core::kHeight, core::kWidth, CV_16UC1);
    for (int y = 0; y < core::kHeight; ++y) {
      for (int x = 0; x < core::kWidth; ++x) {
        // Core units are 1/16 px; the KITTI convention is 1/256 px.
        disp.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(map->at(x, y) * (256 / core::kDisparityScale));
      }
    }
    write_png(out, disp, "--out");
  }
  if (!a.preview.empty()) {
    const cv::Mat preview = overlay::disparity_preview(*map, params.min_disparity + params.disparity_range - 1);
    write_png(a.preview, preview, "--preview");
  }
  double sum = 0;
  for (std::size_t i = 0; i < core::kPixels; ++i) sum += map->value[i];
  const double mean = stats.matched ? sum / stats.matched / core::kDisparityScale : 0.0;
  std::optional<frame::StereoScore> score;
  if (!truth.empty()) score = frame::score_stereo(map->value, core::kDisparityScale, truth);
  if (json) {
    nlohmann::json j = {{"width", core::kWidth},     {"height", core::kHeight},
                        {"evaluated", stats.evaluated}, {"matched", stats.matched},
                        {"mean_disparity_px", mean},   {"disparity_scale", core::kDisparityScale}};
    if (!out.empty()) j["out"] = out;
    if (!a.preview.empty()) j["preview"] = a.preview;
    if (score) j["accuracy"] = score->to_json();
    std::cout << j.dump() << std::endl;
  } else {
    std::printf("stereo %dx%d: %u gradient peaks evaluated, %u matched (%.1f%%), mean disparity %.2f px\n",
                core::kWidth, core::kHeight, stats.evaluated, stats.matched,
                stats.evaluated ? 100.0 * stats.matched / stats.evaluated : 0.0, mean);
    if (!out.empty()) std::printf("disparity map written to %s (uint16, value/256 = px, 0 = no match)\n", out.c_str());
    if (!a.preview.empty()) std::printf("colour-mapped preview written to %s\n", a.preview.c_str());
    if (score) {
      const auto text = [](const std::optional<double>& v, double k, const char* unit) {
        return v ? fmt::format("{:.3f}{}", *v * k, unit) : std::string("n/a");
      };
      std::printf("accuracy against %s: density %s (%zu of %zu pixels with truth matched), bad-1px %s, bad-2px %s, "
                  "MAE %s\n",
                  a.truth.c_str(), text(score->density(), 1, "").c_str(), score->matched, score->truth_pixels,
                  text(score->bad1_share(), 100, " %").c_str(), text(score->bad2_share(), 100, " %").c_str(),
                  text(score->mae_px(), 1, " px").c_str());
    }
  }
  return 0;
}

int vision_gates_command(const VisionArgs& a) {
  const std::string& overlay = a.overlay;
  const bool json = a.json;
  check_png_name(overlay, "--overlay");
  const auto image = load_gray(a.image, json);
  const core::Params params = load_params(a.config);
  core::Xorshift32 rng(params.seed);
  proto::Gate gates[proto::kMaxGates];
  auto ws = std::make_unique<core::GateWorkspace>();
  const core::GateDetection det = core::detect_gates(image.data(), params, rng, gates, ws.get());
  if (!overlay.empty()) {
    overlay::FrameView view;
    view.left = image.data();
    view.gates.assign(gates, gates + det.gate_count);
    if (det.door_found) view.door = det.door;
    view.header = {a.image + ": " + std::to_string(det.gate_count) + " gate(s), " +
                   (det.door_found ? "door found" : "no door")};
    write_png(overlay, overlay::frame_overlay(view), "--overlay");
  }
  if (json) {
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t i = 0; i < det.gate_count; ++i) list.push_back(gate_json(gates[i]));
    nlohmann::json j = {{"gates", list},
                        {"door", det.door_found ? gate_json(det.door) : nlohmann::json(nullptr)},
                        {"samples", det.stats.samples},
                        {"searches", det.stats.searches}};
    std::cout << j.dump() << std::endl;
  } else {
    std::printf("%zu gate(s), %s\n", det.gate_count, det.door_found ? "door found" : "no door");
    for (std::size_t i = 0; i < det.gate_count; ++i) {
      const auto& g = gates[i];
      std::printf("  gate %zu: centre (%.1f, %.1f) half %.1f x %.1f px, theta %.3f, fitness %.2f, %u sides, "
                  "bearing %.3f rad, elevation %.3f rad\n",
                  i, g.cx, g.cy, g.half_width, g.half_height, g.theta, g.fitness, g.sides, g.bearing_rad,
                  g.elevation_rad);
    }
    if (det.door_found) {
      std::printf("  door: centre (%.1f, %.1f), bearing %.3f rad, %.3f x %.3f rad\n", det.door.cx, det.door.cy,
                  det.door.bearing_rad, det.door.width_rad, det.door.height_rad);
    }
    if (!overlay.empty()) std::printf("overlay written to %s\n", overlay.c_str());
  }
  return 0;
}

}  // namespace stereohil::cli
