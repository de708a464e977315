// Every kind of broken recording is refused at open(), with one line naming the file and field.
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "test_util.h"

namespace stereohil::recording::test {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

class BadRecording : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tmp_ / "rec";
    write_small_recording(dir_);
    where_ = (dir_ / "manifest.json").generic_string();
  }
  void edit(const std::function<void(json&)>& fn) {
    json j = read_json(dir_ / "manifest.json");
    fn(j);
    write_text(dir_ / "manifest.json", j.dump(2));
  }
  TempDir tmp_;
  fs::path dir_;
  std::string where_;
};

TEST_F(BadRecording, ValidOneOpens) {
  const Recording r = Recording::open(dir_);
  EXPECT_EQ(r.size(), 3u);
  EXPECT_EQ(r.manifest().frames[1].truth->doors.size(), 1u);
}

TEST_F(BadRecording, MissingDirectory) { expect_open_fails(tmp_ / "nope", {"nope", "no such directory"}); }

TEST_F(BadRecording, FileInsteadOfDirectory) {
  expect_open_fails(dir_ / "manifest.json", {"manifest.json", "not a directory"});
}

TEST_F(BadRecording, MissingManifest) {
  fs::remove(dir_ / "manifest.json");
  expect_open_fails(dir_, {where_, "file not found"});
}

TEST_F(BadRecording, BadJson) {
  write_text(dir_ / "manifest.json", "{\n  \"format\": \"stereohil-recording\",\n  \"version\": 1,,\n}");
  expect_open_fails(dir_, {where_, "invalid JSON", "line 3"});
}

TEST_F(BadRecording, TopLevelNotAnObject) {
  write_text(dir_ / "manifest.json", "[1, 2]");
  expect_open_fails(dir_, {where_, "object"});
}

TEST_F(BadRecording, MissingTopLevelFields) {
  for (const char* key : {"format", "version", "name", "rate_hz", "width", "height", "camera", "frames"}) {
    fs::remove_all(dir_);
    write_small_recording(dir_);
    edit([&](json& j) { j.erase(key); });
    SCOPED_TRACE(key);
    expect_open_fails(dir_, {where_, std::string(key) + ": missing"});
  }
}

TEST_F(BadRecording, MissingFrameFields) {
  edit([](json& j) { j["frames"][1].erase("left"); });
  expect_open_fails(dir_, {where_, "frames[1].left: missing"});
}

TEST_F(BadRecording, MissingTimestamp) {
  edit([](json& j) { j["frames"][2].erase("t_ns"); });
  expect_open_fails(dir_, {where_, "frames[2].t_ns: missing"});
}

TEST_F(BadRecording, WrongTypes) {
  struct Case {
    std::function<void(json&)> fn;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {[](json& j) { j["rate_hz"] = "26"; }, "rate_hz: expected a number, got string"},
      {[](json& j) { j["rate_hz"] = -1; }, "rate_hz: must be a positive number"},
      {[](json& j) { j["width"] = 128.5; }, "width: expected an integer, got number"},
      {[](json& j) { j["height"] = "96"; }, "height: expected an integer, got string"},
      {[](json& j) { j["name"] = 7; }, "name: expected a string, got number"},
      {[](json& j) { j["camera"] = json::array(); }, "camera: expected an object, got array"},
      {[](json& j) { j["camera"]["focal_px"] = "117"; }, "camera.focal_px: expected a number"},
      {[](json& j) { j["frames"] = json::object(); }, "frames: expected an array, got object"},
      {[](json& j) { j["frames"][0] = 5; }, "frames[0]: expected an object, got number"},
      {[](json& j) { j["frames"][1]["t_ns"] = "1"; }, "frames[1].t_ns: expected an integer, got string"},
      {[](json& j) { j["frames"][1]["right"] = true; }, "frames[1].right: expected a string, got boolean"},
      {[](json& j) { j["frames"][0]["truth"] = "x"; }, "frames[0].truth: expected an object, got string"},
      {[](json& j) { j["frames"][0]["truth"]["doors"] = json::object(); }, "frames[0].truth.doors: expected an array"},
      {[](json& j) { j["frames"][0]["truth"]["doors"][0]["corners"].erase(3); },
       "frames[0].truth.doors[0].corners: expected 4 [x, y] points"},
      {[](json& j) { j["frames"][0]["truth"]["doors"][0]["corners"][2] = json::array({1}); },
       "frames[0].truth.doors[0].corners[2]: expected [x, y] numbers"},
      {[](json& j) { j["frames"][0]["truth"]["doors"][0]["in_view"] = 1; },
       "frames[0].truth.doors[0].in_view: expected a boolean"},
      {[](json& j) { j["frames"][0]["truth"]["disparity"] = 3; }, "frames[0].truth.disparity: expected a string"},
      {[](json& j) { j["frames"][1]["heading_rad"] = "0.5"; },
       "frames[1].heading_rad: expected a finite number of radians, got string"},
      {[](json& j) { j["frames"][2]["heading_rad"] = 1e300; },
       "frames[2].heading_rad: expected a finite number of radians, got 1e+300"},
  };
  for (size_t k = 0; k < cases.size(); ++k) {
    fs::remove_all(dir_);
    write_small_recording(dir_);
    edit(cases[k].fn);
    SCOPED_TRACE(cases[k].needle);
    expect_open_fails(dir_, {where_, cases[k].needle});
  }
}

TEST_F(BadRecording, WrongFormat) {
  edit([](json& j) { j["format"] = "kitti"; });
  expect_open_fails(dir_, {where_, "format: expected \"stereohil-recording\", got \"kitti\""});
}

TEST_F(BadRecording, WrongVersion) {
  edit([](json& j) { j["version"] = 2; });
  expect_open_fails(dir_, {where_, "version: unsupported version 2"});
}

TEST_F(BadRecording, EmptyFrames) {
  edit([](json& j) { j["frames"] = json::array(); });
  expect_open_fails(dir_, {where_, "frames: empty"});
}

TEST_F(BadRecording, NonMonotonicTimestamps) {
  edit([](json& j) { j["frames"][2]["t_ns"] = 10; });
  expect_open_fails(dir_, {where_, "frames[2].t_ns: 10 is not after frames[1].t_ns"});
}

TEST_F(BadRecording, RepeatedTimestamp) {
  edit([](json& j) { j["frames"][1]["t_ns"] = j["frames"][0]["t_ns"]; });
  expect_open_fails(dir_, {where_, "frames[1].t_ns", "increase strictly"});
}

TEST_F(BadRecording, MissingPng) {
  fs::remove(dir_ / "frames/000001_R.png");
  expect_open_fails(dir_, {where_ + ": frames[1].right: file not found: frames/000001_R.png"});
}

TEST_F(BadRecording, MissingTruthPng) {
  fs::remove(dir_ / "truth/000002_disp16.png");
  expect_open_fails(dir_, {where_, "frames[2].truth.disparity: file not found: truth/000002_disp16.png"});
}

TEST_F(BadRecording, NotAPng) {
  write_text(dir_ / "frames/000000_L.png", "hello");
  expect_open_fails(dir_, {where_, "frames[0].left", "frames/000000_L.png: not a PNG file"});
}

TEST_F(BadRecording, JpegNamedPng) {
  cv::Mat m(96, 128, CV_8UC1, cv::Scalar(7));
  std::vector<uint8_t> jpg;
  ASSERT_TRUE(cv::imencode(".jpg", m, jpg));
  write_text(dir_ / "frames/000000_L.png", std::string(jpg.begin(), jpg.end()));
  expect_open_fails(dir_, {where_, "frames[0].left", "not a PNG file"});
}

TEST_F(BadRecording, TruncatedPng) {
  auto bytes = read_bytes(dir_ / "frames/000001_L.png");
  bytes.resize(bytes.size() / 2);
  write_text(dir_ / "frames/000001_L.png", std::string(bytes.begin(), bytes.end()));
  expect_open_fails(dir_, {where_, "frames[1].left", "cannot be decoded"});
}

TEST_F(BadRecording, WrongImageSize) {
  write_png(dir_ / "frames/000002_L.png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(1)));
  expect_open_fails(dir_, {where_, "frames[2].left", "size 64x48, expected 128x96"});
}

TEST_F(BadRecording, ColourPng) {
  write_png(dir_ / "frames/000000_R.png", cv::Mat(96, 128, CV_8UC3, cv::Scalar(1, 2, 3)));
  expect_open_fails(dir_, {where_, "frames[0].right", "is 8-bit RGB colour, expected 8-bit grayscale"});
}

TEST_F(BadRecording, SixteenBitWhereEightExpected) {
  write_png(dir_ / "frames/000000_L.png", cv::Mat(96, 128, CV_16UC1, cv::Scalar(300)));
  expect_open_fails(dir_, {where_, "frames[0].left", "is 16-bit grayscale, expected 8-bit grayscale"});
}

TEST_F(BadRecording, EightBitTruthWhereSixteenExpected) {
  write_png(dir_ / "truth/000001_disp16.png", cv::Mat(96, 128, CV_8UC1, cv::Scalar(3)));
  expect_open_fails(dir_, {where_, "frames[1].truth.disparity", "is 8-bit grayscale, expected 16-bit"});
}

TEST_F(BadRecording, TruthDisparityWrongSize) {
  write_png(dir_ / "truth/000001_disp16.png", cv::Mat(96, 127, CV_16UC1, cv::Scalar(3)));
  expect_open_fails(dir_, {where_, "frames[1].truth.disparity", "truth/000001_disp16.png: size 127x96"});
}

TEST_F(BadRecording, PathsMustStayInside) {
  edit([](json& j) { j["frames"][0]["left"] = "../elsewhere.png"; });
  expect_open_fails(dir_, {where_, "frames[0].left", "stay inside the recording"});
  edit([](json& j) { j["frames"][0]["left"] = "/etc/passwd"; });
  expect_open_fails(dir_, {where_, "frames[0].left", "relative"});
}

TEST_F(BadRecording, LoadNoticesAFileChangedAfterOpen) {
  const Recording r = Recording::open(dir_);
  write_png(dir_ / "frames/000001_L.png", cv::Mat(96, 128, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_NO_THROW((void)r.load(0));
  try {
    (void)r.load(1);
    ADD_FAILURE() << "load succeeded";
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find("frames[1].left"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)r.load(3), RecordingError);
}

TEST_F(BadRecording, UnknownKeysAreIgnored) {
  edit([](json& j) {
    j["x_future"] = 1;
    j["frames"][0]["x_note"] = "hi";
  });
  EXPECT_NO_THROW((void)Recording::open(dir_));
}

}  // namespace
}  // namespace stereohil::recording::test
