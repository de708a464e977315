// manifest.json parsing: every field checked, every error one line naming the field.
#include <cmath>
#include <limits>

#include "internal.h"
#include "stereohil/json_input/json_input.h"

namespace stereohil::recording::detail {

namespace {

using json = nlohmann::json;

// Largest image side accepted: far above the board's 128 x 96, small enough that a typo cannot
// make a reader allocate gigabytes.
constexpr int kMaxSide = 8192;

class Checker {
 public:
  explicit Checker(std::string where) : where_(std::move(where)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw RecordingError(where_ + ": " + field + ": " + what);
  }

  static std::string got(const json& v) { return std::string("got ") + v.type_name(); }

  const json& require(const json& obj, const char* key, const std::string& field,
                      const char* expected) const {
    const auto it = obj.find(key);
    if (it == obj.end()) fail(field, std::string("missing (required ") + expected + ")");
    return *it;
  }

  std::string string_field(const json& obj, const char* key, const std::string& field,
                           bool required) const {
    const auto it = obj.find(key);
    if (it == obj.end()) {
      if (required) fail(field, "missing (required string)");
      return {};
    }
    if (!it->is_string()) fail(field, "expected a string, " + got(*it));
    return it->get<std::string>();
  }

  double positive_number(const json& v, const std::string& field) const {
    if (!v.is_number()) fail(field, "expected a number, " + got(v));
    const double d = v.get<double>();
    if (!std::isfinite(d) || d <= 0.0) fail(field, "must be a positive number, got " + v.dump());
    return d;
  }

  int side(const json& v, const std::string& field) const {
    if (!v.is_number_integer()) fail(field, "expected an integer, " + got(v));
    const auto i = v.get<int64_t>();
    if (i < 1 || i > kMaxSide) {
      fail(field, "must be 1.." + std::to_string(kMaxSide) + ", got " + std::to_string(i));
    }
    return static_cast<int>(i);
  }

  std::string path_field(const json& obj, const char* key, const std::string& field) const {
    const std::string rel = string_field(obj, key, field, true);
    check_relative_path(rel, where_ + ": " + field);
    return rel;
  }

  frame::DoorTruth door(const json& v, const std::string& field) const {
    if (!v.is_object()) fail(field, "expected an object, " + got(v));
    frame::DoorTruth d;
    const json& corners = require(v, "corners", field + ".corners", "array of 4 [x, y] points");
    if (!corners.is_array() || corners.size() != 4) {
      fail(field + ".corners", "expected 4 [x, y] points (TL, TR, BR, BL), got " +
                                   (corners.is_array() ? std::to_string(corners.size()) + " items"
                                                       : std::string(corners.type_name())));
    }
    for (size_t k = 0; k < 4; ++k) {
      const std::string cf = field + ".corners[" + std::to_string(k) + "]";
      const json& c = corners[k];
      if (!c.is_array() || c.size() != 2 || !c[0].is_number() || !c[1].is_number()) {
        fail(cf, "expected [x, y] numbers, got " + c.dump());
      }
      for (size_t a = 0; a < 2; ++a) {
        const double x = c[a].get<double>();
        if (!std::isfinite(x) || std::fabs(x) > 1e6) fail(cf, "coordinate out of range: " + c.dump());
        d.corners[k][a] = static_cast<double>(static_cast<float>(x));
      }
    }
    if (const auto it = v.find("in_view"); it != v.end()) {
      if (!it->is_boolean()) fail(field + ".in_view", "expected a boolean, " + got(*it));
      d.must_detect = it->get<bool>();
    }
    return d;
  }

  TruthEntry truth(const json& v, const std::string& field) const {
    if (!v.is_object()) fail(field, "expected an object, " + got(v));
    TruthEntry t;
    if (v.contains("disparity")) t.disparity_path = path_field(v, "disparity", field + ".disparity");
    if (const auto it = v.find("doors"); it != v.end()) {
      if (!it->is_array()) fail(field + ".doors", "expected an array, " + got(*it));
      for (size_t k = 0; k < it->size(); ++k) {
        t.doors.push_back(door((*it)[k], field + ".doors[" + std::to_string(k) + "]"));
      }
    }
    return t;
  }

  const std::string& where() const { return where_; }

 private:
  std::string where_;
};

// One element of "frames", checked; `previous` is the frame before it (nullptr for the first).
FrameInfo frame_info(const Checker& ck, const json& fr, size_t i, const FrameInfo* previous) {
  const std::string f = "frames[" + std::to_string(i) + "]";
  if (!fr.is_object()) ck.fail(f, "expected an object, " + Checker::got(fr));
  FrameInfo info;
  const json& t = ck.require(fr, "t_ns", f + ".t_ns", "integer");
  if (!t.is_number_integer()) ck.fail(f + ".t_ns", "expected an integer, " + Checker::got(t));
  if (t.is_number_unsigned() && t.get<uint64_t>() > uint64_t(std::numeric_limits<int64_t>::max())) {
    ck.fail(f + ".t_ns", "out of range: " + t.dump());
  }
  info.t_ns = t.get<int64_t>();
  if (previous == nullptr && info.t_ns < 0) ck.fail(f + ".t_ns", "must not be negative, got " + t.dump());
  if (previous != nullptr && info.t_ns <= previous->t_ns) {
    ck.fail(f + ".t_ns", std::to_string(info.t_ns) + " is not after frames[" + std::to_string(i - 1) +
                             "].t_ns = " + std::to_string(previous->t_ns) + " (timestamps must increase strictly)");
  }
  info.left_path = ck.path_field(fr, "left", f + ".left");
  info.right_path = ck.path_field(fr, "right", f + ".right");
  if (const auto it = fr.find("truth"); it != fr.end() && !it->is_null()) info.truth = ck.truth(*it, f + ".truth");
  if (const auto it = fr.find("heading_rad"); it != fr.end() && !it->is_null()) {
    // Sent as a float; a heading beyond +-1e6 rad (and NaN or infinity) is no measurement.
    const double h = it->is_number() ? it->get<double>() : 0.0;
    if (!it->is_number() || !std::isfinite(h) || std::fabs(h) > 1e6) {
      ck.fail(f + ".heading_rad", "expected a finite number of radians, " +
                                      (it->is_number() ? "got " + it->dump() : Checker::got(*it)));
    }
    info.heading_rad = static_cast<float>(h);
  }
  return info;
}

}  // namespace

void check_relative_path(const std::string& rel, const std::string& where) {
  if (rel.empty()) throw RecordingError(where + ": empty path");
  if (rel.find('\\') != std::string::npos || rel.find('\0') != std::string::npos) {
    throw RecordingError(where + ": path must use '/' separators: " + rel);
  }
  const std::filesystem::path p(rel);
  if (p.is_absolute() || p.has_root_name() || rel.front() == '/') {
    throw RecordingError(where + ": path must be relative to the recording: " + rel);
  }
  for (const auto& part : p) {
    if (part == "..") throw RecordingError(where + ": path must stay inside the recording: " + rel);
  }
}

Manifest parse_manifest(const std::string& text, const std::string& where) {
  const Checker ck(where);
  Manifest m;
  json root;
  // Frames are checked as the parser completes each one and kept as FrameInfo only: the JSON of
  // a long recording's frames never exists all at once.
  const auto on_frame = [&](size_t i, json&& fr) {
    if (i == 0 && !m.frames.empty()) ck.fail("frames", "given twice");
    m.frames.push_back(frame_info(ck, fr, i, m.frames.empty() ? nullptr : &m.frames.back()));
  };
  try {
    root = json_input::parse_streaming(text, where, "frames", on_frame);
  } catch (const json_input::JsonInputError& e) {
    throw RecordingError(e.what());
  }
  if (!root.is_object()) throw RecordingError(where + ": expected a JSON object at the top, got " +
                                              std::string(root.type_name()));

  const std::string format = ck.string_field(root, "format", "format", true);
  if (format != kFormatName) {
    ck.fail("format", "expected \"" + std::string(kFormatName) + "\", got \"" + format + "\"");
  }
  const json& version = ck.require(root, "version", "version", "integer");
  if (!version.is_number_integer()) ck.fail("version", "expected an integer, " + Checker::got(version));
  if (version.get<int64_t>() != kFormatVersion) {
    ck.fail("version", "unsupported version " + version.dump() + " (this build reads version " +
                           std::to_string(kFormatVersion) + ")");
  }

  m.name = ck.string_field(root, "name", "name", true);
  if (m.name.empty()) ck.fail("name", "must not be empty");
  m.description = ck.string_field(root, "description", "description", false);
  m.citation = ck.string_field(root, "citation", "citation", false);
  m.rate_hz = ck.positive_number(ck.require(root, "rate_hz", "rate_hz", "number"), "rate_hz");
  if (m.rate_hz > 10000.0) ck.fail("rate_hz", "implausible rate " + root["rate_hz"].dump());
  m.width = ck.side(ck.require(root, "width", "width", "integer"), "width");
  m.height = ck.side(ck.require(root, "height", "height", "integer"), "height");

  const json& camera = ck.require(root, "camera", "camera", "object");
  if (!camera.is_object()) ck.fail("camera", "expected an object, " + Checker::got(camera));
  // Known keys are checked when present and not null; null says "not known for these images".
  for (const char* key : {"baseline_m", "fov_x_deg", "fov_y_deg", "focal_px"}) {
    if (const auto it = camera.find(key); it != camera.end() && !it->is_null()) {
      ck.positive_number(*it, std::string("camera.") + key);
    }
  }
  m.camera = camera;

  if (const auto it = root.find("source"); it != root.end() && !it->is_null()) {
    if (!it->is_object()) ck.fail("source", "expected an object, " + Checker::got(*it));
    m.source = *it;
  }

  const json& frames = ck.require(root, "frames", "frames", "array");
  if (!frames.is_array()) ck.fail("frames", "expected an array, " + Checker::got(frames));
  if (m.frames.empty()) ck.fail("frames", "empty (a recording needs at least one frame)");
  return m;
}

}  // namespace stereohil::recording::detail
