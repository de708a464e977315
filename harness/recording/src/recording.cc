#include <cstring>

#include "internal.h"

namespace stereohil::recording {

namespace fs = std::filesystem;
using detail::PixelKind;

namespace {

std::string manifest_where(const fs::path& dir) { return detail::shown(dir / "manifest.json"); }

std::string frame_field(size_t i, const char* what) {
  return "frames[" + std::to_string(i) + "]." + what;
}

}  // namespace

Recording Recording::open(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw RecordingError(detail::shown(dir) + ": no such directory");
  if (!fs::is_directory(dir, ec)) throw RecordingError(detail::shown(dir) + ": not a directory");

  const std::string where = manifest_where(dir);
  const fs::path manifest_path = dir / "manifest.json";
  if (!fs::exists(manifest_path, ec)) {
    throw RecordingError(where + ": file not found (not a recording directory?)");
  }
  const std::vector<uint8_t> manifest_bytes = detail::read_recording_file(dir, "manifest.json", where);

  Recording rec;
  rec.manifest_ = detail::parse_manifest(
      std::string(manifest_bytes.begin(), manifest_bytes.end()), where);
  rec.manifest_.dir = dir;

  detail::ContentHasher hasher;
  hasher.add("manifest.json", manifest_bytes);
  const Manifest& m = rec.manifest_;
  // One pass: each file is read once, fingerprinted and decoded, so open() costs one read of the
  // recording and holds one file in memory at a time.
  const auto check = [&](const std::string& rel, PixelKind kind, const std::string& field) {
    const std::string at = where + ": " + field;
    const auto bytes = detail::read_recording_file(dir, rel, at);
    hasher.add(rel, bytes);
    detail::decode_png_checked(bytes, kind, m.width, m.height, at, rel);
  };
  for (size_t i = 0; i < m.frames.size(); ++i) {
    const FrameInfo& f = m.frames[i];
    check(f.left_path, PixelKind::kGray8, frame_field(i, "left"));
    check(f.right_path, PixelKind::kGray8, frame_field(i, "right"));
    if (f.truth && !f.truth->disparity_path.empty()) {
      check(f.truth->disparity_path, PixelKind::kGray16, frame_field(i, "truth.disparity"));
    }
  }
  rec.content_hash_ = hasher.hex();
  return rec;
}

frame::StereoFrame Recording::load(size_t i) const {
  const Manifest& m = manifest_;
  if (i >= m.frames.size()) {
    throw RecordingError(manifest_where(m.dir) + ": frame " + std::to_string(i) +
                         " out of range (recording has " + std::to_string(m.frames.size()) + ")");
  }
  const FrameInfo& f = m.frames[i];
  const std::string where = manifest_where(m.dir);
  const auto read_gray = [&](const std::string& rel, const char* field) {
    const std::string at = where + ": " + frame_field(i, field);
    const auto bytes = detail::read_recording_file(m.dir, rel, at);
    const cv::Mat img = detail::decode_png_checked(bytes, PixelKind::kGray8, m.width, m.height, at, rel);
    return std::vector<uint8_t>(img.datastart, img.dataend);
  };
  frame::StereoFrame out;
  out.left = read_gray(f.left_path, "left");
  out.right = read_gray(f.right_path, "right");
  out.t_ns = f.t_ns;
  out.heading_rad = f.heading_rad;
  if (f.truth) out.truth = frame::FrameTruth{f.truth->doors, load_truth_disparity(i)};
  return out;
}

std::vector<uint16_t> Recording::load_truth_disparity(size_t i) const {
  const Manifest& m = manifest_;
  if (i >= m.frames.size()) {
    throw RecordingError(manifest_where(m.dir) + ": frame " + std::to_string(i) + " out of range");
  }
  const FrameInfo& f = m.frames[i];
  if (!f.truth || f.truth->disparity_path.empty()) return {};
  const std::string& rel = f.truth->disparity_path;
  const std::string at = manifest_where(m.dir) + ": " + frame_field(i, "truth.disparity");
  const auto bytes = detail::read_recording_file(m.dir, rel, at);
  const cv::Mat img = detail::decode_png_checked(bytes, PixelKind::kGray16, m.width, m.height, at, rel);
  std::vector<uint16_t> out(img.total());
  std::memcpy(out.data(), img.data, out.size() * sizeof(uint16_t));
  return out;
}

fs::path Recording::resolve(const std::string& relative) const { return manifest_.dir / relative; }

nlohmann::json delfly_camera() {
  return {
      {"model", "DelFly Explorer stereo board, 2 x TCM8230MD (nominal values, docs/DESIGN.md \"The board\")"},
      {"baseline_m", board::kBaselineM},
      {"fov_x_deg", board::kFovXDeg},
      {"fov_y_deg", board::kFovYDeg},
      {"focal_px", board::kFocalPx},
  };
}

}  // namespace stereohil::recording
