#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stereohil/recording/import.h"
#include "test_util.h"

namespace stereohil::recording::test {
namespace {

namespace fs = std::filesystem;

cv::Mat gray_mat(int seed) {
  const auto px = pattern(128, 96, seed);
  return cv::Mat(96, 128, CV_8UC1, const_cast<uint8_t*>(px.data())).clone();
}

std::vector<uint8_t> bytes_of(const cv::Mat& m) { return std::vector<uint8_t>(m.datastart, m.dataend); }

void expect_import_fails(const std::function<void()>& fn, const std::vector<std::string>& needles) {
  try {
    fn();
    ADD_FAILURE() << "import succeeded";
  } catch (const RecordingError& e) {
    for (const auto& n : needles) EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << e.what();
  }
}

TEST(ImportFolder, SuffixLayoutInNaturalOrderWithColour) {
  TempDir tmp;
  const fs::path src = tmp / "pairs";
  fs::create_directories(src);
  // Frame numbers 2 and 10 check the natural order; frame 10 is colour and must be gray-converted.
  write_png(src / "f2_L.png", gray_mat(1));
  write_png(src / "f2_R.png", gray_mat(2));
  cv::Mat colour(96, 128, CV_8UC3);
  cv::randu(colour, 0, 255);
  write_png(src / "f10_L.png", colour);
  write_png(src / "f10_R.png", gray_mat(3));
  write_png(src / "f1_L.png", gray_mat(4));
  write_png(src / "f1_R.png", gray_mat(5));
  write_text(src / "notes.txt", "ignored");
  write_png(src / "f1_disp.png", gray_mat(9));  // not _L/_R: ignored

  const Recording r = import_image_folder(src, tmp / "out", 26.0);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r.manifest().name, "pairs");
  EXPECT_EQ(r.load(0).left, bytes_of(gray_mat(4)));
  EXPECT_EQ(r.load(1).left, bytes_of(gray_mat(1)));
  cv::Mat expect;
  cv::cvtColor(colour, expect, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(r.load(2).left, bytes_of(expect));
  EXPECT_EQ(r.load(2).right, bytes_of(gray_mat(3)));
  EXPECT_EQ(r.load(1).t_ns, 38461538);
  EXPECT_EQ(r.manifest().source["kind"], "image-folder");
}

TEST(ImportFolder, LeftRightSubfolders) {
  TempDir tmp;
  const fs::path src = tmp / "lr";
  fs::create_directories(src / "left");
  fs::create_directories(src / "right");
  for (int i = 0; i < 4; ++i) {
    const std::string n = "img" + std::to_string(i) + ".png";
    write_png(src / "left" / n, gray_mat(10 + i));
    write_png(src / "right" / n, gray_mat(20 + i));
  }
  ImportOptions opt;
  opt.name = "named";
  opt.citation = "cite me";
  const Recording r = import_image_folder(src, tmp / "out", 10.0, opt);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r.manifest().name, "named");
  EXPECT_EQ(r.manifest().citation, "cite me");
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.load(i).left, bytes_of(gray_mat(10 + static_cast<int>(i))));
    EXPECT_EQ(r.load(i).right, bytes_of(gray_mat(20 + static_cast<int>(i))));
  }
  EXPECT_EQ(r.load(3).t_ns, 300000000);
}

TEST(ImportFolder, RefusesWrongSizeAndWritesNothing) {
  TempDir tmp;
  const fs::path src = tmp / "s";
  fs::create_directories(src);
  write_png(src / "a_L.png", gray_mat(1));
  write_png(src / "a_R.png", gray_mat(2));
  write_png(src / "b_L.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)));
  write_png(src / "b_R.png", gray_mat(3));
  expect_import_fails([&] { import_image_folder(src, tmp / "out", 26.0); },
                      {"b_L.png", "size 640x480, expected 128x96"});
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST(ImportFolder, RefusesUnpairedSixteenBitAndEmpty) {
  TempDir tmp;
  fs::create_directories(tmp / "u");
  write_png(tmp / "u/a_L.png", gray_mat(1));
  expect_import_fails([&] { import_image_folder(tmp / "u", tmp / "o1", 26.0); }, {"a_L.png", "no matching right"});

  fs::create_directories(tmp / "d");
  write_png(tmp / "d/a_L.png", cv::Mat(96, 128, CV_16UC1, cv::Scalar(1000)));
  write_png(tmp / "d/a_R.png", gray_mat(1));
  expect_import_fails([&] { import_image_folder(tmp / "d", tmp / "o2", 26.0); }, {"a_L.png", "16-bit"});

  fs::create_directories(tmp / "e");
  expect_import_fails([&] { import_image_folder(tmp / "e", tmp / "o3", 26.0); }, {"no stereo pairs"});
  expect_import_fails([&] { import_image_folder(tmp / "missing", tmp / "o4", 26.0); }, {"no such directory"});

  fs::create_directories(tmp / "lr/left");
  fs::create_directories(tmp / "lr/right");
  write_png(tmp / "lr/left/x.png", gray_mat(1));
  write_png(tmp / "lr/right/y.png", gray_mat(1));
  expect_import_fails([&] { import_image_folder(tmp / "lr", tmp / "o5", 26.0); }, {"x.png", "no matching right"});
}

}  // namespace
}  // namespace stereohil::recording::test
