// `stereohil vision stereo|gates` on PNG files: the firmware core in-process, and its input checks.
#include <gtest/gtest.h>

#include <set>
#include <sstream>
#include <tuple>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "process.h"

namespace fs = std::filesystem;

namespace {

const std::string kBin = STEREOHIL_BIN;
const fs::path kAloe = fs::path(STEREOHIL_SOURCE_DIR) / "recordings" / "middlebury-aloe";

class Vision : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("stereohil-vision-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  stereohil::testing::ProcessResult vision(std::vector<std::string> args) {
    args.insert(args.begin(), {kBin, "vision"});
    return stereohil::testing::run(args);
  }
  // A textured bright wall with a dark three-sided door frame (posts + top), as on the DelFly's doors.
  std::string door_png() {
    cv::Mat img(96, 128, CV_8UC1);
    std::mt19937 rng(5);
    for (int y = 0; y < 96; ++y)
      for (int x = 0; x < 128; ++x) img.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(150 + rng() % 100);
    cv::rectangle(img, cv::Rect(50, 20, 4, 60), cv::Scalar(40), cv::FILLED);  // left post
    cv::rectangle(img, cv::Rect(76, 20, 4, 60), cv::Scalar(40), cv::FILLED);  // right post
    cv::rectangle(img, cv::Rect(50, 20, 30, 4), cv::Scalar(40), cv::FILLED);  // top
    const auto path = (dir_ / "door.png").string();
    cv::imwrite(path, img);
    return path;
  }
  fs::path dir_;
};

TEST_F(Vision, StereoOnTheAloePairWritesAKittiDisparityMap) {
  const auto out = (dir_ / "disp16.png").string();
  const auto r = vision({"stereo", (kAloe / "left.png").string(), (kAloe / "right.png").string(), "--out", out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["width"], 128);
  EXPECT_EQ(j["height"], 96);
  EXPECT_GT(j["evaluated"].get<int>(), j["matched"].get<int>());
  EXPECT_GT(j["matched"].get<int>(), 1000);
  const cv::Mat disp = cv::imread(out, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(disp.type(), CV_16UC1);
  const cv::Mat gt = cv::imread((kAloe / "gt_disp16.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(gt.type(), CV_16UC1);
  int nonzero = 0, close = 0, both = 0;
  for (int y = 0; y < 96; ++y) {
    for (int x = 0; x < 128; ++x) {
      const int d = disp.at<std::uint16_t>(y, x);
      if (d == 0) continue;
      ++nonzero;
      const int g = gt.at<std::uint16_t>(y, x);
      if (g == 0) continue;
      ++both;
      // Same convention as the ground truth: value / 256 = px.
      if (std::abs(d - g) <= 2 * 256) ++close;
    }
  }
  EXPECT_EQ(nonzero, j["matched"].get<int>());
  ASSERT_GT(both, 500);
  EXPECT_GT(static_cast<double>(close) / both, 0.9);
}

TEST_F(Vision, GatesFindsTheDoorAndDrawsAnOverlay) {
  const auto overlay = (dir_ / "overlay.png").string();
  const auto r = vision({"gates", door_png(), "--overlay", overlay, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j["door"].is_object()) << r.out;
  EXPECT_NEAR(j["door"]["cx"].get<double>(), 64.5, 1.0);
  EXPECT_NEAR(j["door"]["cy"].get<double>(), 49.5, 3.0);
  EXPECT_EQ(j["door"]["sides"], 3);
  for (const char* key : {"cx", "cy", "half_width", "half_height", "theta", "fitness", "sides", "bearing_rad", "elevation_rad"}) {
    EXPECT_TRUE(j["door"].contains(key)) << key;
  }
  EXPECT_GE(j["gates"].size(), 1u);
  const cv::Mat o = cv::imread(overlay, cv::IMREAD_UNCHANGED);
  EXPECT_EQ(o.cols, 512);
  EXPECT_EQ(o.channels(), 3);
}

TEST_F(Vision, StereoPreviewIsColourMappedWithAScaleBar) {
  const auto preview = (dir_ / "preview.png").string();
  const auto r = vision({"stereo", (kAloe / "left.png").string(), (kAloe / "right.png").string(), "--preview", preview});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat p = cv::imread(preview, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(p.type(), CV_8UC3);
  EXPECT_EQ(p.cols, 512);
  EXPECT_GT(p.rows, 384) << "the scale bar under the 4x map";
  // Not black: matched pixels take many colours, unmatched ones one dark gray.
  std::set<std::tuple<int, int, int>> colours;
  for (int y = 0; y < 384; y += 4) {
    for (int x = 0; x < 512; x += 4) {
      const auto c = p.at<cv::Vec3b>(y, x);
      colours.insert({c[0], c[1], c[2]});
    }
  }
  EXPECT_GT(colours.size(), 20u);
}

TEST_F(Vision, ConfigFileChangesTheCoreAndBadOnesAreRefused) {
  const auto cfg = (dir_ / "few.json").string();
  std::ofstream(cfg) << R"({"gradient_threshold": 200})";
  const auto def = vision({"stereo", (kAloe / "left.png").string(), (kAloe / "right.png").string(), "--json"});
  const auto few = vision({"stereo", (kAloe / "left.png").string(), (kAloe / "right.png").string(), "--config", cfg, "--json"});
  ASSERT_EQ(few.exit_code, 0) << few.err;
  EXPECT_LT(nlohmann::json::parse(few.out)["evaluated"].get<int>(), nlohmann::json::parse(def.out)["evaluated"].get<int>() / 4);
  // The same flag before the subcommand.
  const auto before = vision({"--config", cfg, "stereo", (kAloe / "left.png").string(), (kAloe / "right.png").string(), "--json"});
  EXPECT_EQ(before.out, few.out);
  const auto bad = (dir_ / "bad.json").string();
  std::ofstream(bad) << R"({"no_such_parameter": 1})";
  const auto r = vision({"gates", door_png(), "--config", bad});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no_such_parameter"), std::string::npos) << r.err;
}

TEST_F(Vision, TheReadmeExamplesUseFilesThatExist) {
  const std::string readme = [] {
    std::ifstream in(fs::path(STEREOHIL_SOURCE_DIR) / "README.md");
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }();
  std::size_t at = 0, examples = 0;
  while ((at = readme.find("$S vision ", at)) != std::string::npos) {
    const std::string line = readme.substr(at, readme.find('\n', at) - at);
    std::stringstream words(line);
    for (std::string w; words >> w;) {
      if (w.size() > 4 && w.compare(w.size() - 4, 4, ".png") == 0 && w.rfind("recordings/", 0) == 0) {
        EXPECT_TRUE(fs::exists(fs::path(STEREOHIL_SOURCE_DIR) / w)) << w << " in: " << line;
        ++examples;
      }
    }
    ++at;
  }
  EXPECT_GE(examples, 3u);
}

TEST_F(Vision, BadInputIsOneLineAndExitTwo) {
  cv::imwrite((dir_ / "big.png").string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(9)));
  cv::imwrite((dir_ / "deep.png").string(), cv::Mat(96, 128, CV_16UC1, cv::Scalar(9)));
  std::ofstream(dir_ / "text.png") << "not an image";
  // A real PNG whose header claims 30000 x 30000: refused from the header (decoding it would
  // allocate ~900 MB first).
  {
    std::vector<uchar> png;
    cv::imencode(".png", cv::Mat(96, 128, CV_8UC1, cv::Scalar(9)), png);
    for (int k = 0; k < 2; ++k) {
      const std::uint32_t v = 30000;
      for (int b = 0; b < 4; ++b) png[16 + 4 * k + b] = static_cast<uchar>(v >> (24 - 8 * b));
    }
    std::ofstream(dir_ / "huge.png", std::ios::binary).write(reinterpret_cast<const char*>(png.data()),
                                                             static_cast<std::streamsize>(png.size()));
  }
  struct Case {
    std::vector<std::string> args;
    std::string names;
  } cases[] = {
      {{"stereo", (dir_ / "big.png").string(), (kAloe / "right.png").string()}, "640x480"},
      {{"stereo", (dir_ / "deep.png").string(), (kAloe / "right.png").string()}, "16-bit"},
      {{"gates", (dir_ / "text.png").string()}, "text.png"},
      {{"gates", (dir_ / "missing.png").string()}, "missing.png"},
      {{"stereo", (kAloe / "left.png").string()}, "RIGHT"},
      {{"gates", (dir_ / "huge.png").string()}, "30000x30000"},
      {{"stereo", (kAloe / "left.png").string(), (kAloe / "right.png").string(), "--out", (dir_ / "x.xyz").string()},
       "--out " + (dir_ / "x.xyz").string() + ": the file is written as PNG"},
      {{"gates", (kAloe / "left.png").string(), "--overlay", (dir_ / "no-such-dir" / "o.png").string()},
       "cannot write"},
  };
  for (const auto& c : cases) {
    const auto r = vision(c.args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.find("libpng"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal"), std::string::npos) << r.err;
  }
}

TEST_F(Vision, ColourImagesAreConvertedToGray) {
  cv::Mat gray = cv::imread(door_png(), cv::IMREAD_GRAYSCALE);
  cv::Mat bgr;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  const auto path = (dir_ / "colour.png").string();
  cv::imwrite(path, bgr);
  const auto r = vision({"gates", path, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["door"].is_object());
}

}  // namespace

namespace {

// `vision doorset`: the whole path from the generated set to the report and the written files.
TEST_F(Vision, DoorsetReportsEveryConditionAndWritesTheSet) {
  const auto out = dir_ / "set";
  const auto r = vision({"doorset", "--per-condition", "1", "--json", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  // 17 conditions, one image each, three of "combined".
  EXPECT_EQ(j["overall"]["images"], 19);
  EXPECT_EQ(j["conditions"].size(), 17u);
  EXPECT_EQ(j["door_images"]["images"], 13);
  EXPECT_TRUE(j["non_door_images"]["recall"].is_null()) << "no doors: no recall, not a made-up 0";
  std::ifstream in(out / "labels.json");
  ASSERT_TRUE(in.good());
  const auto labels = nlohmann::json::parse(in);
  ASSERT_EQ(labels["items"].size(), 19u);
  for (const auto& it : labels["items"]) {
    const cv::Mat left = cv::imread((out / it["left"].get<std::string>()).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(left.type(), CV_8UC1) << it["id"];
    EXPECT_EQ(left.cols, 128);
    EXPECT_EQ(left.rows, 96);
    EXPECT_EQ(it["doors"].size(), it["condition"] == "window" || it["condition"] == "picture" ||
                                          it["condition"] == "closed-door" || it["condition"] == "u-shape" ||
                                          it["condition"] == "blank-wall" || it["condition"] == "clutter-only"
                                      ? 0u
                                      : 1u)
        << it["id"];
  }
  // The same seed gives the same report.
  const auto again = vision({"doorset", "--per-condition", "1", "--json"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(nlohmann::json::parse(again.out)["overall"], j["overall"]);
}

TEST_F(Vision, DoorsetRefusesBadInputWithAReason) {
  const auto zero = vision({"doorset", "--per-condition", "0"});
  EXPECT_EQ(zero.exit_code, 2);
  const auto cfg = dir_ / "bad.json";
  std::ofstream(cfg) << "{\"gray_ratio_q8\": 300}";
  const auto bad = vision({"doorset", "--config", cfg.string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("gray_ratio_q8"), std::string::npos) << bad.err;
}

}  // namespace
