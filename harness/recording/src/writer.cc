#include <cstdio>

#include "stereohil/recording/writer.h"

#include "internal.h"

namespace stereohil::recording {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

std::string frame_stem(size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu", i);
  return buf;
}

// nlohmann throws type_error 316 on invalid UTF-8; say which field it was.
std::string dump_checked(const ojson& v, const std::string& what) {
  try {
    return v.dump();
  } catch (const nlohmann::json::exception&) {
    throw RecordingError(what + ": cannot be written as JSON (invalid UTF-8?)");
  }
}

}  // namespace

RecordingWriter::RecordingWriter(fs::path dir, RecordingInfo info)
    : dir_(std::move(dir)), info_(std::move(info)) {
  const std::string at = detail::shown(dir_);
  if (info_.name.empty()) throw RecordingError(at + ": recording name must not be empty");
  if (!(info_.rate_hz > 0.0) || info_.rate_hz > 10000.0) {
    throw RecordingError(at + ": rate must be a positive number of Hz");
  }
  if (info_.width < 1 || info_.height < 1 || info_.width > 8192 || info_.height > 8192) {
    throw RecordingError(at + ": image size out of range");
  }
  if (!info_.camera.is_object()) throw RecordingError(at + ": camera must be a JSON object");
  if (!info_.source.is_null() && !info_.source.is_object()) {
    throw RecordingError(at + ": source must be a JSON object");
  }
  std::error_code ec;
  if (fs::exists(dir_, ec)) {
    if (!fs::is_directory(dir_, ec)) throw RecordingError(at + ": exists and is not a directory");
    if (!fs::is_empty(dir_, ec)) {
      throw RecordingError(at + ": output directory is not empty (refusing to overwrite)");
    }
  }
  fs::create_directories(dir_ / "frames", ec);
  if (ec) throw RecordingError(at + ": cannot create directory: " + ec.message());
}

void RecordingWriter::add(const frame::StereoFrame& frame) {
  static const std::vector<uint16_t> kNoDisparity;
  const std::vector<uint16_t>& truth_disparity = frame.truth ? frame.truth->disparity : kNoDisparity;
  const std::string at = detail::shown(dir_);
  if (finished_) throw RecordingError(at + ": add() after finish()");
  const size_t i = frames_.size();
  const size_t n = static_cast<size_t>(info_.width) * static_cast<size_t>(info_.height);
  const std::string fi = at + ": frame " + std::to_string(i);
  if (frame.left.size() != n || frame.right.size() != n) {
    throw RecordingError(fi + ": image size " + std::to_string(frame.left.size()) + "/" +
                         std::to_string(frame.right.size()) + " bytes, expected " + std::to_string(n));
  }
  if (!truth_disparity.empty() && truth_disparity.size() != n) {
    throw RecordingError(fi + ": disparity truth has " + std::to_string(truth_disparity.size()) +
                         " values, expected " + std::to_string(n));
  }
  if (i == 0 && frame.t_ns < 0) throw RecordingError(fi + ": t_ns must not be negative");
  if (i > 0 && frame.t_ns <= frames_.back()["t_ns"].get<int64_t>()) {
    throw RecordingError(fi + ": t_ns " + std::to_string(frame.t_ns) +
                         " does not increase on the previous frame");
  }

  const std::string stem = frame_stem(i);
  const std::string left = "frames/" + stem + "_L.png";
  const std::string right = "frames/" + stem + "_R.png";
  const auto write_gray = [&](const std::vector<uint8_t>& px, const std::string& rel) {
    const cv::Mat img(info_.height, info_.width, CV_8UC1, const_cast<uint8_t*>(px.data()));
    detail::write_file(dir_ / rel, detail::encode_png(img));
  };
  write_gray(frame.left, left);
  write_gray(frame.right, right);

  ojson entry = {{"t_ns", frame.t_ns}, {"left", left}, {"right", right}};
  // The float the board is sent, written as a double: it reads back to the same float.
  if (frame.heading_rad) entry["heading_rad"] = static_cast<double>(*frame.heading_rad);
  if (frame.truth) {
    ojson truth = ojson::object();
    if (!truth_disparity.empty()) {
      const std::string rel = "truth/" + stem + "_disp16.png";
      std::error_code ec;
      fs::create_directories(dir_ / "truth", ec);
      if (ec) throw RecordingError(at + "/truth: cannot create directory: " + ec.message());
      const cv::Mat d(info_.height, info_.width, CV_16UC1, const_cast<uint16_t*>(truth_disparity.data()));
      detail::write_file(dir_ / rel, detail::encode_png(d));
      truth["disparity"] = rel;
    }
    ojson doors = ojson::array();
    for (const frame::DoorTruth& door : frame.truth->doors) {
      ojson corners = ojson::array();
      // Float precision, as the format stores corners (and the reader rounds them).
      for (const auto& c : door.corners) corners.push_back({static_cast<float>(c[0]), static_cast<float>(c[1])});
      doors.push_back({{"corners", corners}, {"in_view", door.must_detect}});
    }
    truth["doors"] = doors;
    entry["truth"] = truth;
  }
  frames_.push_back(std::move(entry));
}

Recording RecordingWriter::finish() {
  const std::string at = detail::shown(dir_);
  if (finished_) throw RecordingError(at + ": finish() called twice");
  if (frames_.empty()) throw RecordingError(at + ": no frames were added");

  ojson head = {
      {"format", kFormatName},
      {"version", kFormatVersion},
      {"name", info_.name},
      {"description", info_.description},
      {"citation", info_.citation},
      {"rate_hz", info_.rate_hz},
      {"width", info_.width},
      {"height", info_.height},
      {"camera", ojson(info_.camera)},
  };
  if (!info_.source.is_null()) head["source"] = ojson(info_.source);

  // One top-level key per line and one frame per line: readable, and a diff of two recordings
  // shows which frames changed.
  std::string text = "{\n";
  for (const auto& [key, value] : head.items()) {
    text += "  " + ojson(key).dump() + ": " + dump_checked(value, at + ": " + key) + ",\n";
  }
  text += "  \"frames\": [\n";
  for (size_t i = 0; i < frames_.size(); ++i) {
    text += "    " + dump_checked(frames_[i], at + ": frame " + std::to_string(i));
    text += i + 1 < frames_.size() ? ",\n" : "\n";
  }
  text += "  ]\n}\n";

  // The images are not fsynced one by one (costly at 26 Hz on a busy disk): after a power cut a
  // manifest may name an image that never reached the disk, and open() refuses such a recording
  // because it decodes every file. The manifest itself is replaced atomically.
  detail::write_file_atomic(dir_ / "manifest.json", text);
  finished_ = true;
  return Recording::open(dir_);
}

}  // namespace stereohil::recording
