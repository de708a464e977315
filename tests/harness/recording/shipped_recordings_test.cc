// The recordings checked in under recordings/ open, and their ground truth is right.
#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "test_util.h"

namespace stereohil::recording::test {
namespace {

namespace fs = std::filesystem;

const fs::path kRecordings = STEREOHIL_RECORDINGS_DIR;
// The raw Aloe data: the copy in the repository, else the shared data folder beside it.
const fs::path kAloe = fs::exists(kRecordings / "middlebury-aloe/aloeGT.png") ? kRecordings / "middlebury-aloe"
                                                                             : fs::path(STEREOHIL_ALOE_DIR);

class Shipped : public ::testing::TestWithParam<const char*> {};

TEST_P(Shipped, OpensAndEveryFrameLoads) {
  const Recording r = Recording::open(kRecordings / GetParam());
  const Manifest& m = r.manifest();
  EXPECT_EQ(m.name, GetParam());
  EXPECT_EQ(m.width, 128);
  EXPECT_EQ(m.height, 96);
  EXPECT_DOUBLE_EQ(m.rate_hz, 26.0);
  EXPECT_GE(r.size(), 10u);
  EXPECT_NE(m.citation.find("Hirschm"), std::string::npos);
  EXPECT_NE(m.citation.find("CVPR 2007"), std::string::npos);
  EXPECT_TRUE(fs::exists(kRecordings / GetParam() / "README.md"));
  ASSERT_EQ(m.source["frames"].size(), r.size());
  for (size_t i = 0; i < r.size(); ++i) {
    const StereoFrame f = r.load(i);
    EXPECT_EQ(f.left.size(), 128u * 96u);
    ASSERT_TRUE(f.truth.has_value());
    EXPECT_TRUE(f.truth->doors.empty());
    const auto d = r.load_truth_disparity(i);
    EXPECT_GT(std::count_if(d.begin(), d.end(), [](uint16_t v) { return v != 0; }), 11000);
  }
  EXPECT_EQ(Recording::open(kRecordings / GetParam()).content_hash(), r.content_hash());
}

// Sub-pixel SAD (5 x 5, parabola) at textured pixels, against the truth scaled by `factor`:
// returns {median |error|, share within 1 px}. The truth is right only if this agrees at factor 1
// and clearly disagrees when the truth is mis-scaled.
std::pair<double, double> agreement(const StereoFrame& f, const std::vector<uint16_t>& truth, double factor) {
  auto L = [&](int x, int y) { return int{f.left[static_cast<size_t>(y * 128 + x)]}; };
  auto R = [&](int x, int y) { return int{f.right[static_cast<size_t>(y * 128 + x)]}; };
  std::vector<double> err;
  constexpr int kMaxD = 40;
  for (int y = 2; y < 94; ++y) {
    for (int x = kMaxD + 2; x < 126; ++x) {
      const uint16_t t = truth[static_cast<size_t>(y * 128 + x)];
      if (t == 0 || std::abs(L(x + 1, y) - L(x - 1, y)) < 20) continue;
      long cost[kMaxD];
      for (int d = 0; d < kMaxD; ++d) {
        long s = 0;
        for (int j = -2; j <= 2; ++j) {
          for (int i = -2; i <= 2; ++i) s += std::abs(L(x + i, y + j) - R(x + i - d, y + j));
        }
        cost[d] = s;
      }
      const int b = static_cast<int>(std::min_element(cost, cost + kMaxD) - cost);
      if (b == 0 || b == kMaxD - 1) continue;
      const double den = double(cost[b - 1]) - 2.0 * double(cost[b]) + double(cost[b + 1]);
      const double sub = b + (den > 0 ? 0.5 * double(cost[b - 1] - cost[b + 1]) / den : 0.0);
      err.push_back(std::fabs(sub - factor * t / 256.0));
    }
  }
  if (err.empty()) return {1e9, 0};
  std::sort(err.begin(), err.end());
  const double within = double(std::count_if(err.begin(), err.end(), [](double e) { return e <= 1.0; })) /
                        double(err.size());
  return {err[err.size() / 2], within};
}

TEST_P(Shipped, TruthAgreesWithTheImagesInEveryFrame) {
  const Recording r = Recording::open(kRecordings / GetParam());
  for (size_t i = 0; i < r.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const StereoFrame f = r.load(i);
    const auto truth = r.load_truth_disparity(i);
    const auto [median, within] = agreement(f, truth, 1.0);
    // Measured: median 0.20 .. 0.27 px, 72 .. 77 % within 1 px.
    EXPECT_LT(median, 0.35);
    EXPECT_GT(within, 0.65);
    // A truth scaled 15 % off either way must fail the same test: the check has teeth (measured:
    // median >= 1.2 px, <= 42 % within 1 px).
    for (const double off : {1.15, 1 / 1.15}) {
      const auto [median_off, within_off] = agreement(f, truth, off);
      EXPECT_GT(median_off, median + 0.8) << "factor " << off;
      EXPECT_LT(within_off, within - 0.25) << "factor " << off;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Recordings, Shipped, ::testing::Values("aloe-pan", "aloe-approach"));

bool have_aloe() { return fs::exists(kAloe / "aloeGT.png") && fs::exists(kAloe / "gt_disp16.png"); }

std::vector<uint8_t> png8(const fs::path& p) {
  const cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  return std::vector<uint8_t>(m.datastart, m.dataend);
}

TEST(ShippedAloe, ApproachFrame0IsTheReferencePair) {
  if (!have_aloe()) GTEST_SKIP() << "shared data not at " << kAloe;
  const Recording r = Recording::open(kRecordings / "aloe-approach");
  const StereoFrame f = r.load(0);
  EXPECT_EQ(f.left, png8(kAloe / "left.png"));
  EXPECT_EQ(f.right, png8(kAloe / "right.png"));
  const cv::Mat ref = cv::imread((kAloe / "gt_disp16.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(ref.type(), CV_16UC1);
  EXPECT_EQ(r.load_truth_disparity(0), std::vector<uint16_t>(ref.ptr<uint16_t>(), ref.ptr<uint16_t>() + ref.total()));
}

// Every frame's truth equals the full-size Middlebury ground truth (aloeGT.png, disparities in
// full-size pixels) sampled at the frame's window and multiplied by its horizontal scale.
TEST(ShippedAloe, TruthIsFullSizeTruthTimesScale) {
  if (!have_aloe()) GTEST_SKIP() << "shared data not at " << kAloe;
  const cv::Mat gt = cv::imread((kAloe / "aloeGT.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(gt.type(), CV_8UC1);
  for (const char* name : {"aloe-pan", "aloe-approach"}) {
    const Recording r = Recording::open(kRecordings / name);
    for (size_t i = 0; i < r.size(); ++i) {
      const auto& fr = r.manifest().source["frames"][i];
      const auto w = fr["window"].get<std::vector<int>>();
      const double scale = fr["scale"].get<double>();
      EXPECT_DOUBLE_EQ(scale, 128.0 / w[2]);
      const auto truth = r.load_truth_disparity(i);
      int mismatches = 0;
      for (int y = 0; y < 96; ++y) {
        for (int x = 0; x < 128; ++x) {
          // cv::INTER_NEAREST's sampling, its rounding included: floor(dst * (1 / (dst_size / src_size))).
          const double ifx = 1.0 / (128.0 / w[2]), ify = 1.0 / (96.0 / w[3]);
          const int sx = w[0] + std::min(w[2] - 1, static_cast<int>(std::floor(x * ifx)));
          const int sy = w[1] + std::min(w[3] - 1, static_cast<int>(std::floor(y * ify)));
          const double expect = gt.at<uint8_t>(sy, sx) * scale;
          const double got = truth[static_cast<size_t>(y * 128 + x)] / 256.0;
          if (std::fabs(got - expect) > 0.5 / 256.0 + 1e-9) ++mismatches;
        }
      }
      EXPECT_EQ(mismatches, 0) << name << " frame " << i;
    }
  }
}

// Independent of the shared data: the pan's frame 0 sees the same scene points as the approach's
// frame 0 (the reference pair) at 1.2 x the scale, so its disparities are 1.2 x larger.
TEST(ShippedAloe, PanDisparitiesScaleAgainstTheReference) {
  const Recording pan = Recording::open(kRecordings / "aloe-pan");
  const Recording ref = Recording::open(kRecordings / "aloe-approach");
  const auto wp = pan.manifest().source["frames"][0]["window"].get<std::vector<double>>();
  const auto wr = ref.manifest().source["frames"][0]["window"].get<std::vector<double>>();
  const auto dp = pan.load_truth_disparity(0);
  const auto dr = ref.load_truth_disparity(0);
  std::vector<double> ratio;
  for (int y = 0; y < 96; ++y) {
    for (int x = 0; x < 128; ++x) {
      const double fx = wp[0] + (x + 0.5) * wp[2] / 128.0, fy = wp[1] + (y + 0.5) * wp[3] / 96.0;
      const int rx = static_cast<int>((fx - wr[0]) * 128.0 / wr[2]), ry = static_cast<int>((fy - wr[1]) * 96.0 / wr[3]);
      if (rx < 0 || rx >= 128 || ry < 0 || ry >= 96) continue;
      const uint16_t a = dp[static_cast<size_t>(y * 128 + x)], b = dr[static_cast<size_t>(ry * 128 + rx)];
      if (a && b) ratio.push_back(double(a) / double(b));
    }
  }
  ASSERT_GT(ratio.size(), 5000u);
  std::nth_element(ratio.begin(), ratio.begin() + static_cast<long>(ratio.size() / 2), ratio.end());
  EXPECT_NEAR(ratio[ratio.size() / 2], wr[2] / wp[2], 0.01);
}

}  // namespace
}  // namespace stereohil::recording::test
