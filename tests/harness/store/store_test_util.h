#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "stereohil/store/store.h"

namespace stereohil::store::testing {

// Each test gets a fresh directory, removed afterwards, so tests never share a database.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (std::filesystem::temp_directory_path() / "stereohil-store-XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string db_path(const std::string& name = "runs.db") const { return (dir_ / name).string(); }

  static RunMeta sample_meta(std::string label = "test") {
    RunMeta m;
    m.label = std::move(label);
    m.stereohil_version = "0.1.0";
    m.git_sha = "abc123def456";
    m.board = {{"firmware", "stub-1"}, {"cpu_hz", 168000000}};
    m.transport = "stub";
    m.transport_settings = {{"path", "/dev/pts/3"}, {"baud", 921600}};
    m.source = "recording:recordings/aloe";
    m.source_hash = "deadbeef";
    m.config = {{"seed", 42}, {"stereo", {{"threshold", 20}}}};
    m.rate = "26";
    m.deadline_ms = 1000.0 / 26.0;
    m.board_time_unit = "ns";
    m.budget_per_frame = 38461538;
    return m;
  }

  static FrameRow frame(int64_t seq, std::optional<double> latency_ms = 5.0) {
    FrameRow f;
    f.frame_seq = seq;
    f.source_index = seq % 7;
    f.t_send_start_ns = 1'000'000'000 + seq * 38'461'538;
    f.t_send_end_ns = f.t_send_start_ns + 120'000;
    if (latency_ms) f.t_result_ns = f.t_send_start_ns + static_cast<int64_t>(*latency_ms * 1e6 + 0.5);
    f.board_rx = 1000 + seq;
    f.board_done = 2000 + seq;
    f.stage_time = {std::optional<int64_t>(10 + seq), std::optional<int64_t>(20), std::nullopt,
                    std::optional<int64_t>(40)};
    f.stack_high_water_bytes = 3072;
    f.evaluated = 900;
    f.matched = 400;
    f.gate_count = 2;
    f.pacing_error_ms = 0.25;
    return f;
  }

  std::filesystem::path dir_;
};

}  // namespace stereohil::store::testing
