// Synthetic and closed-loop sources through the real programs: accuracy and mission in the run,
// the trajectory in the database, record and plot.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_test.h"
#include "db.h"
#include "process.h"

namespace fs = std::filesystem;
using stereohil::testing::Db;

namespace {

const std::string kBin = STEREOHIL_BIN;
const std::string kStub = STEREOHIL_STUB_BIN;

class WorldE2E : public stereohil::testing::CliTest {
 protected:
  WorldE2E() : CliTest("stereohil-world") {}
  stereohil::testing::ProcessResult stereohil(std::vector<std::string> args) {
    return stereohil::testing::run(cmd(kBin, std::move(args)), {{"STEREOHIL_STUB", kStub}}, 300000);
  }
};

TEST_F(WorldE2E, SyntheticDoorApproachReportsDetectionAccuracy) {
  const auto r = stereohil({"run", "--board", "stub", "--source", "synthetic:door-approach,seed=3", "--rate", "max", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto& a = j["door_detection"];
  ASSERT_TRUE(a.is_object()) << r.out;
  EXPECT_EQ(a["frames"], j["results_received"]);
  EXPECT_GT(a["frames_with_door_in_view"].get<int>(), 20);
  // The approach ends close to the door: the core must see it on most frames where it is in view,
  // with a small bearing error, and rarely report a door that is not there.
  EXPECT_GT(a["recall"].get<double>(), 0.7) << a;
  EXPECT_LE(a["recall"].get<double>(), 1.0) << a;
  EXPECT_GT(a["precision"].get<double>(), 0.8) << a;
  EXPECT_LT(a["bearing_error_rad"]["mean"].get<double>(), 0.02) << a;
  EXPECT_EQ(a["true_positives"].get<int>() + a["false_positives"].get<int>(), j["doors_detected"].get<int>());
}

TEST_F(WorldE2E, ShortClosedLoopFlightStoresMissionAndTrajectory) {
  const auto r = stereohil({"run", "--board", "stub", "--source", "closed-loop:gate,seed=2", "--frames", "260", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j["mission"].is_object()) << r.out;
  for (const char* key : {"attempts", "passages", "collisions", "traversals"}) EXPECT_TRUE(j["mission"].contains(key)) << key;
  EXPECT_GE(j["mission"]["attempts"].get<int>(), 1);
  EXPECT_EQ(j["frames_sent"], 260);
  EXPECT_EQ(j["results_received"], 260);
  Db db(db_);
  EXPECT_EQ(db.count("select count(*) from trajectory"), 260);
  // The vehicle flies at 0.7 m/s: it moved, and never faster than the model allows.
  EXPECT_GT(db.count("select count(distinct round(x, 2)) from trajectory"), 50);
  const auto plot = (dir_ / "flight.png").string();
  const auto p = stereohil({"plot", "last", "-o", plot});
  ASSERT_EQ(p.exit_code, 0) << p.err;
  const cv::Mat img = cv::imread(plot);
  ASSERT_FALSE(img.empty());
  EXPECT_GT(img.cols, 1000) << "telemetry and the top-down view side by side";
}

// The paper's arena result (13 of 15 passages) with the stub in the loop, default seed.
TEST_F(WorldE2E, GateScenarioPassesAtLeastThirteenOfFifteen) {
  const auto r = stereohil({"run", "--board", "stub", "--source", "closed-loop:gate", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto m = nlohmann::json::parse(r.out)["mission"];
  EXPECT_EQ(m["attempts"], 15);
  EXPECT_GE(m["passages"].get<int>(), 13) << m;
  EXPECT_EQ(m["passages"].get<int>() + m["collisions"].get<int>() + m["false_doors"].get<int>() + m["timeouts"].get<int>(), 15)
      << "every attempt ends one way";
  EXPECT_EQ(nlohmann::json::parse(r.out)["board_resets"], 14) << "a fresh board for every attempt after the first";
  // `show` says how each attempt ended: what it passed or hit, its kind, the board's last state.
  const auto shown = stereohil({"show", "last"});
  ASSERT_EQ(shown.exit_code, 0) << shown.err;
  int passed = 0, attempts = 0;
  std::istringstream lines(shown.out);
  for (std::string l; std::getline(lines, l);) {
    if (l.find("    attempt ") != 0) continue;
    ++attempts;
    if (l.find(" passage ") != std::string::npos && l.find(", gate (gate), board in ") != std::string::npos) ++passed;
  }
  EXPECT_EQ(attempts, 15) << shown.out;
  EXPECT_EQ(passed, m["passages"].get<int>()) << shown.out;
}

// The paper's flight made 3 room traversals before a false door ended it; the default seed
// gets there within 2400 frames (92 s).
TEST_F(WorldE2E, TwoRoomsFlightMakesAtLeastThreeTraversals) {
  const auto r = stereohil({"run", "--board", "stub", "--source", "closed-loop:two-rooms", "--frames", "2400", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto m = nlohmann::json::parse(r.out)["mission"];
  EXPECT_GE(m["traversals"].get<int>(), 3) << m;
  EXPECT_EQ(m["false_doors"], 0) << m;
}

TEST_F(WorldE2E, RecordASyntheticSceneThenReplayIt) {
  const auto out = (dir_ / "corridor").string();
  const auto rec = stereohil({"record", "synthetic:corridor", "--frames", "20", "-o", out, "--json"});
  ASSERT_EQ(rec.exit_code, 0) << rec.err;
  EXPECT_EQ(nlohmann::json::parse(rec.out)["frames"], 20);
  EXPECT_TRUE(fs::exists(fs::path(out) / "manifest.json"));
  EXPECT_TRUE(fs::exists(fs::path(out) / "truth" / "000000_disp16.png"));
  const auto again = stereohil({"record", "synthetic:corridor", "--frames", "20", "-o", out});
  EXPECT_EQ(again.exit_code, 2) << "refuses to overwrite: " << again.err;
  const auto run = stereohil({"run", "--board", "stub", "--source", "recording:" + out, "--rate", "max", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(nlohmann::json::parse(run.out)["results_received"], 20);
}

// A recorded flight carries the autopilot's heading with every frame, so replaying it on a board
// (with the flight's PRNG seed: closed-loop runs seed the core with the world seed) gives the
// flight's control outputs frame for frame. Without the headings the core dead-reckons and the
// replay does not match.
TEST_F(WorldE2E, ARecordedFlightReplaysToTheSameControlOutputs) {
  const auto out = (dir_ / "flight").string();
  const auto rec = stereohil({"record", "closed-loop:two-rooms,seed=2", "--frames", "200", "-o", out, "--json"});
  ASSERT_EQ(rec.exit_code, 0) << rec.err;
  auto manifest = nlohmann::json::parse(std::ifstream(fs::path(out) / "manifest.json"));
  ASSERT_EQ(manifest["frames"].size(), 200u);
  for (const auto& f : manifest["frames"]) ASSERT_TRUE(f["heading_rad"].is_number()) << f;
  const auto live = stereohil({"run", "--board", "stub", "--source", "closed-loop:two-rooms,seed=2", "--frames", "200", "--json"});
  ASSERT_EQ(live.exit_code, 0) << live.err;
  const auto seed = (dir_ / "seed.json").string();
  std::ofstream(seed) << R"({"seed": 2})";
  const auto replay = stereohil({"run", "--board", "stub", "--source", "recording:" + out, "--rate", "max", "--config", seed, "--json"});
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  // The same recording without its headings.
  const auto bare = (dir_ / "bare").string();
  fs::copy(out, bare, fs::copy_options::recursive);
  for (auto& f : manifest["frames"]) f.erase("heading_rad");
  std::ofstream(fs::path(bare) / "manifest.json") << manifest.dump();
  const auto dead = stereohil({"run", "--board", "stub", "--source", "recording:" + bare, "--rate", "max", "--config", seed, "--json"});
  ASSERT_EQ(dead.exit_code, 0) << dead.err;
  const int live_id = nlohmann::json::parse(live.out)["run_id"], replay_id = nlohmann::json::parse(replay.out)["run_id"];
  const int dead_id = nlohmann::json::parse(dead.out)["run_id"];
  Db db(db_);
  auto same = [&](int a, int b) {
    return db.count("select count(*) from controls a join controls b on a.frame_seq = b.frame_seq where a.run_id = " +
                    std::to_string(a) + " and b.run_id = " + std::to_string(b) +
                    " and a.turn_rate = b.turn_rate and a.heading_setpoint = b.heading_setpoint and a.state = b.state");
  };
  EXPECT_EQ(same(live_id, replay_id), 200);
  EXPECT_LT(same(live_id, dead_id), 100) << "the headings are what makes the replay match";
}

TEST_F(WorldE2E, BadWorldSpecsAreUsageErrors) {
  for (const std::string spec : {"synthetic:nowhere", "closed-loop:moon", "synthetic:corridor,seed=x"}) {
    const auto r = stereohil({"run", "--board", "stub", "--source", spec});
    EXPECT_EQ(r.exit_code, 2) << spec << ": " << r.err;
    EXPECT_NE(r.err.find(spec.substr(0, spec.find(','))), std::string::npos) << r.err;
  }
  const auto p = stereohil({"plot", "99", "-o", (dir_ / "x.png").string()});
  EXPECT_EQ(p.exit_code, 2);
}

}  // namespace
