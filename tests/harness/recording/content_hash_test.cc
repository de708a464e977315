#include <opencv2/imgcodecs.hpp>

#include "internal.h"
#include "test_util.h"

namespace stereohil::recording::test {
namespace {

namespace fs = std::filesystem;

TEST(ContentHash, Crc64XzKnownAnswer) {
  const std::string check = "123456789";
  EXPECT_EQ(detail::crc64_xz({reinterpret_cast<const uint8_t*>(check.data()), check.size()}),
            0x995DC9BBDF1939FAULL);
  EXPECT_EQ(detail::crc64_xz({}), 0u);
}

TEST(ContentHash, StableAcrossOpensAndLocations) {
  TempDir tmp;
  write_small_recording(tmp / "a");
  const std::string h1 = Recording::open(tmp / "a").content_hash();
  EXPECT_EQ(h1.size(), 16u);
  EXPECT_EQ(h1.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(Recording::open(tmp / "a").content_hash(), h1);
  // The fingerprint covers content, not where it lives.
  fs::create_directories(tmp / "elsewhere");
  fs::copy(tmp / "a", tmp / "elsewhere/b", fs::copy_options::recursive | fs::copy_options::create_hard_links);
  EXPECT_EQ(Recording::open(tmp / "elsewhere/b").content_hash(), h1);
  // The same frames written again give the same bytes, hence the same fingerprint.
  write_small_recording(tmp / "c");
  EXPECT_EQ(Recording::open(tmp / "c").content_hash(), h1);
}

TEST(ContentHash, ChangesWhenOnePixelChanges) {
  TempDir tmp;
  write_small_recording(tmp / "a");
  const std::string before = Recording::open(tmp / "a").content_hash();
  const fs::path png = tmp / "a/frames/000002_R.png";
  cv::Mat m = cv::imread(png.string(), cv::IMREAD_UNCHANGED);
  m.at<uint8_t>(50, 60) = static_cast<uint8_t>(m.at<uint8_t>(50, 60) ^ 1);
  fs::remove(png);
  write_png(png, m);
  const Recording after = Recording::open(tmp / "a");
  EXPECT_NE(after.content_hash(), before);
}

TEST(ContentHash, ChangesWithTruthAndManifest) {
  TempDir tmp;
  write_small_recording(tmp / "a");
  const std::string before = Recording::open(tmp / "a").content_hash();

  cv::Mat d = cv::imread((tmp / "a/truth/000000_disp16.png").string(), cv::IMREAD_UNCHANGED);
  d.at<uint16_t>(0, 0) = static_cast<uint16_t>(d.at<uint16_t>(0, 0) + 1);
  write_png(tmp / "a/truth/000000_disp16.png", d);
  const std::string after_truth = Recording::open(tmp / "a").content_hash();
  EXPECT_NE(after_truth, before);

  auto j = read_json(tmp / "a/manifest.json");
  j["description"] = "changed";
  write_text(tmp / "a/manifest.json", j.dump(1));
  EXPECT_NE(Recording::open(tmp / "a").content_hash(), after_truth);
}

TEST(ContentHash, SwappingFilesChangesIt) {
  TempDir tmp;
  write_small_recording(tmp / "a");
  const std::string before = Recording::open(tmp / "a").content_hash();
  fs::rename(tmp / "a/frames/000000_L.png", tmp / "a/frames/tmp.png");
  fs::rename(tmp / "a/frames/000000_R.png", tmp / "a/frames/000000_L.png");
  fs::rename(tmp / "a/frames/tmp.png", tmp / "a/frames/000000_R.png");
  EXPECT_NE(Recording::open(tmp / "a").content_hash(), before);
}

}  // namespace
}  // namespace stereohil::recording::test
