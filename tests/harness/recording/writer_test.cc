#include <cstring>
#include <fstream>

#include "stereohil/recording/writer.h"
#include "test_util.h"

namespace stereohil::recording::test {
namespace {

namespace fs = std::filesystem;

TEST(Writer, RoundTrip) {
  TempDir tmp;
  RecordingInfo info;
  info.name = "round-trip";
  info.description = "d";
  info.citation = "c";
  info.rate_hz = 13.5;
  info.source = {{"kind", "test"}};
  RecordingWriter w(tmp / "r", info);
  std::vector<StereoFrame> in;
  std::vector<std::vector<uint16_t>> disp;
  for (int i = 0; i < 5; ++i) {
    StereoFrame f;
    f.left = pattern(128, 96, 10 + i);
    f.right = pattern(128, 96, 20 + i);
    f.t_ns = 1000 + int64_t{i} * 74074074;
    // The autopilot's heading where the source has one (frames 1 and 3 have none); values a
    // float holds only approximately must come back as the same float.
    if (i != 1 && i != 3) f.heading_rad = 0.1f * static_cast<float>(i) - 3.0f + 1e-7f;
    if (i % 2 == 0) {
      FrameTruth t;
      DoorTruth d;
      d.corners = {{{1.5f, 2.25f}, {30.f, 2.f}, {31.f, 80.5f}, {0.f, 81.f}}};
      d.must_detect = i != 2;
      t.doors.push_back(d);
      disp.push_back(disparity_pattern(128, 96, i));
      t.disparity = disp.back();
      f.truth = t;
      w.add(f);
    } else {
      disp.emplace_back();
      w.add(f);
    }
    in.push_back(f);
  }
  EXPECT_FALSE(fs::exists(tmp / "r/manifest.json")) << "manifest must appear only at finish()";
  const Recording r = w.finish();
  ASSERT_EQ(r.size(), 5u);
  const Manifest& m = r.manifest();
  EXPECT_EQ(m.name, "round-trip");
  EXPECT_EQ(m.description, "d");
  EXPECT_EQ(m.citation, "c");
  EXPECT_DOUBLE_EQ(m.rate_hz, 13.5);
  EXPECT_EQ(m.width, 128);
  EXPECT_EQ(m.height, 96);
  EXPECT_EQ(m.camera, delfly_camera());
  EXPECT_EQ(m.source["kind"], "test");
  for (size_t i = 0; i < 5; ++i) {
    const StereoFrame f = r.load(i);
    EXPECT_EQ(f.left, in[i].left);
    EXPECT_EQ(f.right, in[i].right);
    EXPECT_EQ(f.t_ns, in[i].t_ns);
    EXPECT_EQ(f.heading_rad, in[i].heading_rad) << "frame " << i;
    ASSERT_EQ(f.truth.has_value(), in[i].truth.has_value());
    EXPECT_EQ(r.load_truth_disparity(i), disp[i]);
    if (f.truth) {
      ASSERT_EQ(f.truth->doors.size(), 1u);
      EXPECT_EQ(f.truth->doors[0].corners, in[i].truth->doors[0].corners);
      EXPECT_EQ(f.truth->doors[0].must_detect, in[i].truth->doors[0].must_detect);
      EXPECT_EQ(f.truth->disparity, disp[i]) << "load() carries the disparity truth too";
    }
  }
  // One frame per manifest line keeps diffs readable.
  std::ifstream mf(tmp / "r/manifest.json");
  int frame_lines = 0;
  for (std::string line; std::getline(mf, line);) {
    if (line.find("\"t_ns\"") != std::string::npos) ++frame_lines;
  }
  EXPECT_EQ(frame_lines, 5);
  EXPECT_FALSE(fs::exists(tmp / "r/manifest.json.tmp"));
}

TEST(Writer, RefusesNonEmptyDirectory) {
  TempDir tmp;
  write_text(tmp / "file", "x");
  RecordingInfo info;
  info.name = "x";
  try {
    RecordingWriter w(tmp.path(), info);
    ADD_FAILURE() << "writer accepted a non-empty directory";
  } catch (const RecordingError& e) {
    EXPECT_NE(std::string(e.what()).find("not empty"), std::string::npos) << e.what();
  }
}

TEST(Writer, RefusesBadFrames) {
  TempDir tmp;
  RecordingInfo info;
  info.name = "x";
  RecordingWriter w(tmp / "r", info);
  StereoFrame f;
  f.left = pattern(128, 96, 1);
  f.right = pattern(128, 95, 1);
  EXPECT_THROW(w.add(f), RecordingError);
  f.right = pattern(128, 96, 2);
  f.t_ns = 100;
  f.truth = FrameTruth{{}, std::vector<uint16_t>(10)};
  EXPECT_THROW(w.add(f), RecordingError);
  f.truth.reset();
  w.add(f);
  EXPECT_THROW(w.add(f), RecordingError);  // same t_ns
  f.t_ns = 50;
  EXPECT_THROW(w.add(f), RecordingError);
  f.t_ns = 200;
  w.add(f);
  EXPECT_EQ(w.finish().size(), 2u);
  EXPECT_THROW(w.finish(), RecordingError);
}

TEST(Writer, NoFramesNoRecording) {
  TempDir tmp;
  RecordingInfo info;
  info.name = "x";
  RecordingWriter w(tmp / "r", info);
  EXPECT_THROW(w.finish(), RecordingError);
  EXPECT_FALSE(fs::exists(tmp / "r/manifest.json"));
  EXPECT_THROW(RecordingWriter(tmp / "q", RecordingInfo{}), RecordingError);  // no name
}

}  // namespace
}  // namespace stereohil::recording::test

namespace stereohil::recording::test {
namespace {

size_t status_kb(const char* key) {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(key, 0) == 0) return std::stoul(line.substr(std::strlen(key)));
  }
  return 0;
}

// A long recording is validated and streamed one file at a time: memory does not grow with it.
TEST(Writer, ThousandFramesStayWithinFiftyMegabytes) {
  TempDir tmp;
  {
    RecordingInfo info;
    info.name = "long";
    RecordingWriter w(tmp / "r", info);
    StereoFrame f;
    f.left.resize(128 * 96);
    f.right.resize(128 * 96);
    for (int i = 0; i < 1000; ++i) {
      for (size_t p = 0; p < f.left.size(); ++p) {
        f.left[p] = static_cast<uint8_t>(p + static_cast<size_t>(i));
        f.right[p] = static_cast<uint8_t>(p + static_cast<size_t>(2 * i));
      }
      f.t_ns = int64_t{i} * 38461538;
      w.add(f);
    }
    w.finish();
  }
  {
    std::ofstream reset("/proc/self/clear_refs");
    reset << "5";  // resets the peak-RSS counter (VmHWM)
  }
  const size_t base_kb = status_kb("VmRSS:");
  const Recording r = Recording::open(tmp / "r");
  ASSERT_EQ(r.size(), 1000u);
  size_t checksum = 0;
  for (size_t i = 0; i < r.size(); ++i) checksum += r.load(i).left[i % 100];
  EXPECT_GT(checksum, 0u);
  const size_t peak_kb = status_kb("VmHWM:");
  RecordProperty("rss_base_kb", static_cast<int>(base_kb));
  RecordProperty("rss_peak_kb", static_cast<int>(peak_kb));
#if defined(__SANITIZE_ADDRESS__)
  (void)base_kb;
  GTEST_SKIP() << "ASan's quarantine holds freed memory; peak " << peak_kb << " kB";
#else
  EXPECT_LT(peak_kb - std::min(peak_kb, base_kb), 50u * 1024u) << "peak " << peak_kb << " kB, base " << base_kb;
#endif
}

}  // namespace
}  // namespace stereohil::recording::test
