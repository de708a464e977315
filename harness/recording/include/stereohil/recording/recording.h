// Reading stereohil recordings: a directory with manifest.json and 8-bit gray PNG pairs
// (format: recordings/README.md).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "stereohil/frame/stereo_frame.h"

namespace stereohil::recording {

// One line naming the file and field at fault, e.g.
// "recordings/x/manifest.json: frames[3].left: file not found: frames/000003_L.png".
// The CLI prints it as it is and exits 2 (bad input).
struct RecordingError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline constexpr std::string_view kFormatName = "stereohil-recording";
inline constexpr int kFormatVersion = 1;
// Names the algorithm behind Recording::content_hash(), for provenance records.
inline constexpr std::string_view kContentHashAlgorithm = "crc64-xz/stereohil-recording-v1";

// A frame's ground truth as the manifest names it: the disparity file and the doors. The doors'
// corners are kept at float precision, as the manifest stores them.
struct TruthEntry {
  std::string disparity_path;  // relative to the recording; empty = no disparity truth
  std::vector<frame::DoorTruth> doors;
};

struct FrameInfo {
  int64_t t_ns = 0;
  std::string left_path, right_path;  // relative to the recording, as written in the manifest
  std::optional<TruthEntry> truth;
  // The autopilot's (IMU) heading when the frame was taken, rad, + = left: replayed to the board
  // as FRAME_PAIR heading_rad, so the core's heading loop runs as it did in flight. nullopt: none.
  std::optional<float> heading_rad;
};

struct Manifest {
  std::string name, description, citation;
  double rate_hz = 0.0;
  int width = 0, height = 0;
  nlohmann::json camera;  // an object; see recordings/README.md for the known keys
  nlohmann::json source;  // optional provenance object (null when absent)
  std::vector<FrameInfo> frames;
  std::filesystem::path dir;
};

class Recording {
 public:
  // Parses the manifest and checks every referenced file (present, a PNG that decodes,
  // 8-bit gray for images, 16-bit gray for disparity truth, exactly width x height) before
  // returning, so a run never starts on a broken recording. Throws RecordingError.
  static Recording open(const std::filesystem::path& dir);

  const Manifest& manifest() const { return manifest_; }
  size_t size() const { return manifest_.frames.size(); }

  // Reads and decodes frame i from disk, with its ground truth (doors and disparity) when the
  // manifest has any; nothing is cached, so memory does not grow with the length of the
  // recording. Throws RecordingError if a file changed since open().
  frame::StereoFrame load(size_t i) const;

  // Frame i's disparity truth, d = value / 256, 0 = unknown; empty if the frame has none.
  std::vector<uint16_t> load_truth_disparity(size_t i) const;

  // Absolute location of a manifest-relative path.
  std::filesystem::path resolve(const std::string& relative) const;

  // 16 lowercase hex digits: CRC-64/XZ over the manifest's bytes and every referenced file's
  // bytes (see recordings/README.md). A content fingerprint, identical on every machine for the
  // same files; not a security hash.
  const std::string& content_hash() const { return content_hash_; }

 private:
  Recording() = default;
  Manifest manifest_;
  std::string content_hash_;
};

// The DelFly Explorer stereo board's nominal camera (docs/DESIGN.md "The board"), for recordings of that board.
nlohmann::json delfly_camera();

}  // namespace stereohil::recording
