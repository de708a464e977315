// The ground tool's views through the real program: figures (gnuplot), overlays, exports (MCAP
// read back by the independent @mcap/core reader), show, runs and the stored ground truth.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "cli_test.h"
#include "db.h"
#include "process.h"
#include "svg_plot.h"

namespace fs = std::filesystem;
using stereohil::testing::Db;
using stereohil::testing::svg_plot;

namespace {

const std::string kBin = STEREOHIL_BIN;
const std::string kStub = STEREOHIL_STUB_BIN;
const fs::path kSource = STEREOHIL_SOURCE_DIR;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Rows of a CSV (header excluded) whose named columns all hold a finite number.
std::size_t finite_rows(const fs::path& csv, const std::vector<std::string>& columns) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream h(line);
    for (std::string c; std::getline(h, c, ',');) header.push_back(c);
  }
  std::vector<std::size_t> idx;
  for (const auto& c : columns) {
    const auto it = std::find(header.begin(), header.end(), c);
    if (it == header.end()) ADD_FAILURE() << csv << " has no column " << c;
    idx.push_back(static_cast<std::size_t>(it - header.begin()));
  }
  std::size_t n = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream r(line);
    for (std::string c; std::getline(r, c, ',');) cells.push_back(c);
    bool ok = true;
    for (std::size_t i : idx) {
      ok = ok && i < cells.size() && !cells[i].empty() && cells[i] != "NaN" && std::isfinite(std::stod(cells[i]));
    }
    n += ok ? 1 : 0;
  }
  return n;
}

class Views : public stereohil::testing::CliTest {
 protected:
  Views() : CliTest("stereohil-views") {}
  stereohil::testing::ProcessResult stereohil(std::vector<std::string> args) {
    return stereohil::testing::run(cmd(kBin, std::move(args)), {{"STEREOHIL_STUB", kStub}}, 300000);
  }
  nlohmann::json json_of(std::vector<std::string> args) {
    const auto r = stereohil(std::move(args));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out);
  }

  // Draws the figure as SVG and PNG and checks, panel by panel, that every series drew exactly
  // the points its CSV table holds, and that the PNG has the figure's size. Returns the manifest.
  nlohmann::json check_figure(const std::string& run, const std::string& kind, std::size_t min_panels) {
    const fs::path data = dir_ / (kind + "-data"), svg = dir_ / (kind + ".svg"), png = dir_ / (kind + ".png");
    auto r = stereohil({"plot", run, "--kind", kind, "-o", svg.string(), "--data", data.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    r = stereohil({"plot", run, "--kind", kind, "-o", png.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto manifest = nlohmann::json::parse(slurp(data / "figure.json"));
    const cv::Mat img = cv::imread(png.string());
    EXPECT_EQ(img.cols, manifest["width"].get<int>());
    EXPECT_EQ(img.rows, manifest["height"].get<int>());
    EXPECT_GT(img.cols, 800);
    EXPECT_TRUE(fs::exists(data / "plot.gp"));
    const std::string text = slurp(svg);
    EXPECT_GE(manifest["panels"].size(), min_panels) << kind;
    for (const auto& panel : manifest["panels"]) {
      std::size_t k = 0, drawn = 0;
      for (const auto& s : panel["series"]) {
        ++k;
        const std::string id = "gnuplot_plot_" + std::to_string(k) + panel["svg_suffix"].get<std::string>();
        const auto g = svg_plot(text, id);
        EXPECT_TRUE(g.found) << kind << ": no " << id << " (" << s["title"] << ") in the SVG";
        if (!g.found) continue;
        const std::string style = s["style"];
        if (style == "function") continue;
        // The expected count comes from the CSV file itself, not from the manifest's claim.
        std::vector<std::string> cols = s["columns"];
        const std::size_t n = finite_rows(data / s["table"].get<std::string>(), cols);
        EXPECT_EQ(n, s["points"].get<std::size_t>()) << id;
        const bool titled = g.has_key(s["title"].get<std::string>());
        std::size_t got = 0;
        if (style == "lines") got = g.vertices - (titled ? 2 : 0);
        if (style == "points") got = g.uses - (titled ? 1 : 0);
        if (style == "labels") got = g.texts - (titled ? 1 : 0);
        if (style == "vectors") got = g.line_tos - (titled ? 1 : 0);
        if (style == "boxes") got = g.polygons - (titled ? 1 : 0);
        EXPECT_EQ(got, n) << kind << " panel '" << panel["title"] << "' series '" << s["title"] << "' (" << style << ")";
        EXPECT_GT(n, 0u) << "series without data are dropped before plotting: " << s["title"];
        drawn += n;
      }
      EXPECT_GT(drawn, 0u) << panel["title"];
    }
    return manifest;
  }
};

TEST_F(Views, SyntheticRunTelemetryAndTimingFiguresDrawEveryPanelsData) {
  const auto run = json_of({"run", "--board", "stub", "--source", "synthetic:door-approach,seed=3", "--rate", "max",
                            "--label", "views test", "--json"});
  const auto telemetry = check_figure("last", "telemetry", 7);
  const auto timing = check_figure("last", "timing", 4);
  // The timing figure's latency series has one point per answered frame.
  EXPECT_EQ(timing["panels"][0]["series"][0]["points"], run["results_received"]);
  // The detection panel is there because the source has ground truth.
  bool truth_panel = false;
  for (const auto& p : telemetry["panels"]) truth_panel = truth_panel || p["title"] == "Detection against the ground truth";
  EXPECT_TRUE(truth_panel);
  // Without a trajectory there is no map to draw: exit 2, one line.
  const auto r = stereohil({"plot", "last", "--kind", "trajectory", "-o", (dir_ / "t.png").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a closed-loop flight"), std::string::npos) << r.err;
  EXPECT_EQ(stereohil({"plot", "last", "--kind", "nonsense", "-o", (dir_ / "t.png").string()}).exit_code, 2);
  EXPECT_EQ(stereohil({"plot", "last", "-o", (dir_ / "t.jpg").string()}).exit_code, 2);
}

TEST_F(Views, GroundTruthPerFrameIsStoredAndAddsUp) {
  const auto run = json_of({"run", "--board", "stub", "--source", "synthetic:door-approach,seed=3", "--rate", "max", "--json"});
  const auto& a = run["door_detection"];
  Db db(db_);
  EXPECT_EQ(db.count("select count(*) from frame_truth"), run["frames_sent"].get<long long>());
  EXPECT_EQ(db.count("select count(*) from frame_truth where door_in_view = 1"), a["frames_with_door_in_view"].get<long long>());
  EXPECT_EQ(db.count("select count(*) from frame_truth where hit = 1"), a["true_positives"].get<long long>());
  EXPECT_EQ(db.count("select count(*) from frame_truth where false_door = 1"), a["false_positives"].get<long long>());
  EXPECT_EQ(db.count("select count(*) from frame_truth where miss = 1"), a["misses"].get<long long>());
  EXPECT_EQ(db.count("select count(*) from frame_truth where hit = 1 and door_in_view = 1"), a["detected_in_view"].get<long long>());
  EXPECT_EQ(a["detected_in_view"].get<long long>() + a["misses"].get<long long>(), a["frames_with_door_in_view"].get<long long>());
  EXPECT_EQ(db.count("select count(*) from frame_truth t join frames f using (run_id, frame_seq) where t.detected != f.door"), 0);
  EXPECT_GT(db.count("select count(*) from door_truth where must_detect = 1"), 0);
  // Provenance: the command line, the build, the source's seed.
  const auto show = json_of({"show", "last", "--json"});
  const auto& p = show["provenance"];
  EXPECT_NE(p["command_line"].get<std::string>().find("synthetic:door-approach,seed=3"), std::string::npos);
  EXPECT_FALSE(p["build_type"].get<std::string>().empty());
  EXPECT_FALSE(p["compiler"].get<std::string>().empty());
  EXPECT_TRUE(p["git_dirty"].is_boolean() || p["git_dirty"].is_null());
  EXPECT_EQ(p["source_seed"], 3);
  EXPECT_EQ(p["rate_effective"], "max");
}

TEST_F(Views, RunAndShowPrintTheSameSummary) {
  const auto r = stereohil({"run", "--board", "stub", "--source", "synthetic:door-approach,seed=3", "--rate", "max"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = stereohil({"show", "last"});
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(r.out, s.out);
  for (const char* want : {"accuracy", "mrad", "recall", "memory", "link", "build", "command"}) {
    EXPECT_NE(s.out.find(want), std::string::npos) << want << " missing from\n" << s.out;
  }
}

TEST_F(Views, ClosedLoopTrajectoryOverlayAndMcapExport) {
  const auto run = json_of({"run", "--board", "stub", "--source", "closed-loop:gate,seed=2", "--frames", "400", "--json"});
  const auto manifest = check_figure("last", "trajectory", 1);
  EXPECT_EQ(manifest["tables"]["path.csv"]["rows"].get<int>() >= 300, true);
  Db db(db_);
  EXPECT_EQ(db.rows("select rate from runs")[0], "lockstep") << "closed-loop runs store the rate they ran at";

  // Overlays: the frames are reconstructed, the recomputed stereo agrees with the board (exit 0).
  const fs::path ov = dir_ / "overlay";
  const auto o = json_of({"overlay", "last", "-o", ov.string(), "--frames", "180..183", "--json"});
  ASSERT_EQ(o["frames"].size(), 4u);
  EXPECT_EQ(o["disagreements"], 0);
  EXPECT_NE(o["method"].get<std::string>().find("reconstructed"), std::string::npos);
  for (const auto& f : o["frames"]) {
    const cv::Mat img = cv::imread(f["file"].get<std::string>());
    ASSERT_FALSE(img.empty());
    EXPECT_GT(img.cols, 2 * 128 * 4) << "frame and disparity side by side";
    EXPECT_EQ(f["matched"], f["board_matched"]);
  }
  EXPECT_EQ(stereohil({"overlay", "last", "-o", ov.string(), "--frames", "9..3"}).exit_code, 2);

  // MCAP, read back by @mcap/core: every channel with the count the database implies.
  const fs::path mcap = dir_ / "run.mcap";
  const auto e = json_of({"export", "last", "--format", "mcap", "-o", mcap.string(), "--json"});
  const fs::path reader = kSource / "tests" / "mcap" / "read_mcap.mjs";
  if (!fs::exists(kSource / "tests" / "node_modules" / "@mcap" / "core")) {
    GTEST_SKIP() << "@mcap/core not installed (scripts/setup.sh runs npm ci in tests/)";
  }
  std::string node;
  for (const char* dir : {"/usr/bin", "/usr/local/bin", "/bin"}) {
    if (fs::exists(fs::path(dir) / "node")) node = (fs::path(dir) / "node").string();
  }
  ASSERT_FALSE(node.empty()) << "Node.js not found";
  const auto n = stereohil::testing::run({node, reader.string(), mcap.string()}, {}, 120000);
  ASSERT_EQ(n.exit_code, 0) << n.err;
  const auto m = nlohmann::json::parse(n.out);
  const long long frames = run["frames_sent"];
  const std::map<std::string, std::pair<std::string, long long>> want = {
      {"/camera/left", {"foxglove.RawImage", frames}},
      {"/board/annotations", {"foxglove.ImageAnnotations", run["results_received"].get<long long>()}},
      {"/board/result", {"stereohil.Result", frames}},
      {"/board/control", {"stereohil.Control", db.count("select count(*) from controls")}},
      {"/truth/door", {"stereohil.DoorTruth", db.count("select count(*) from frame_truth")}},
      {"/tf", {"foxglove.FrameTransform", db.count("select count(*) from trajectory")}},
      {"/events", {"foxglove.Log", db.count("select count(*) from events")}}};
  ASSERT_EQ(m["channels"].size(), want.size()) << n.out.substr(0, 400);
  long long total = 0;
  for (const auto& [topic, w] : want) {
    ASSERT_TRUE(m["channels"].contains(topic)) << topic;
    const auto& c = m["channels"][topic];
    EXPECT_EQ(c["schema"], w.first) << topic;
    EXPECT_EQ(c["schema_encoding"], "jsonschema") << topic;
    EXPECT_EQ(c["message_encoding"], "json") << topic;
    EXPECT_EQ(c["messages"].get<long long>(), w.second) << topic;
    EXPECT_EQ(e["counts"][topic].get<long long>(), w.second) << topic;
    total += w.second;
  }
  EXPECT_EQ(m["statistics"]["message_count"].get<long long>(), total);
  EXPECT_GT(m["chunk_indexes"].get<int>(), 0);
  const auto& image = m["channels"]["/camera/left"]["first"];
  EXPECT_EQ(image["width"], 128);
  EXPECT_EQ(image["height"], 96);
  EXPECT_EQ(image["encoding"], "mono8");
  EXPECT_EQ(image["data"].get<std::string>().size(), 12288u / 3 * 4);
  const auto& tf = m["channels"]["/tf"]["first"];
  EXPECT_EQ(tf["parent_frame_id"], "world");
  EXPECT_DOUBLE_EQ(tf["translation"]["x"].get<double>(),
                   std::stod(db.rows("select x from trajectory order by frame_seq limit 1").at(0)));
}

TEST_F(Views, CsvAndJsonExportsHoldEveryRow) {
  ASSERT_EQ(stereohil({"run", "--board", "stub", "--source", "synthetic:door-approach,seed=3", "--rate", "max"}).exit_code, 0);
  const fs::path csv = dir_ / "csv";
  const auto e = json_of({"export", "last", "--format", "csv", "-o", csv.string(), "--json"});
  Db db(db_);
  for (const auto& [file, table] : std::map<std::string, std::string>{{"frames.csv", "frames"}, {"gates.csv", "gates"},
                                                                       {"controls.csv", "controls"},
                                                                       {"frame_truth.csv", "frame_truth"},
                                                                       {"door_truth.csv", "door_truth"},
                                                                       {"events.csv", "events"}}) {
    const long long rows = db.count("select count(*) from " + table);
    EXPECT_EQ(e["counts"][file].get<long long>(), rows) << file;
    std::ifstream in(csv / file);
    long long lines = -1;  // the header
    for (std::string l; std::getline(in, l);) ++lines;
    EXPECT_EQ(lines, rows) << file;
  }
  const fs::path js = dir_ / "run.json";
  json_of({"export", "last", "--format", "json", "-o", js.string(), "--json"});
  const auto j = nlohmann::json::parse(slurp(js));
  EXPECT_EQ(j["frames"].size(), static_cast<std::size_t>(db.count("select count(*) from frames")));
  EXPECT_EQ(j["run"]["run_id"], 1);
  EXPECT_EQ(stereohil({"export", "last", "--format", "xml"}).exit_code, 2);
}

TEST_F(Views, OverlayDrawsTheFreeGapTheBoardSteeredAt) {
  // Building seed 9 meets a door post beside a far wall within its first 3 s: the droplet is
  // occupied and steers at the free gap beyond (docs/DESIGN.md "Droplet").
  ASSERT_EQ(stereohil({"run", "--board", "stub", "--source", "closed-loop:building,seed=9", "--frames", "80"}).exit_code, 0);
  const auto o = json_of({"overlay", "last", "-o", (dir_ / "gap").string(), "--frames", "0..79", "--json"});
  ASSERT_EQ(o["frames"].size(), 80u);
  // The recomputed gap gives the turn rate the board reported on every frame it steered at one.
  EXPECT_EQ(o["disagreements"], 0);
  int gap_frames = 0;
  for (const auto& f : o["frames"]) {
    if (f["free_gap_column"].is_null()) continue;
    ++gap_frames;
    const double u = f["free_gap_column"].get<double>();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 128.0);
    // The gap's line in the frame (below the two header lines): the overlay's blue, down the column.
    const cv::Mat img = cv::imread(f["file"].get<std::string>());
    ASSERT_FALSE(img.empty());
    const int x = static_cast<int>(std::lround((u + 0.5) * 4)), header = 2 * 20 + 8;
    int blue = 0;
    for (int y = header + 40; y < header + 96 * 4; ++y) {
      const cv::Vec3b c = img.at<cv::Vec3b>(y, x);
      blue += std::abs(c[0] - 178) + std::abs(c[1] - 114) + std::abs(c[2] - 0) < 30;
    }
    EXPECT_GT(blue, 300) << "frame " << f["frame_seq"] << " column " << x;
  }
  EXPECT_GE(gap_frames, 5);
}

TEST_F(Views, OverlayRefusesARecordingThatChangedSinceTheRun) {
  const fs::path rec = dir_ / "rec";
  fs::copy(kSource / "recordings" / "aloe-pan", rec, fs::copy_options::recursive);
  ASSERT_EQ(stereohil({"run", "--board", "stub", "--source", "recording:" + rec.string(), "--rate", "max", "--frames", "5"}).exit_code, 0);
  const auto ok = json_of({"overlay", "last", "-o", (dir_ / "ov").string(), "--frames", "0..1", "--json"});
  EXPECT_EQ(ok["frames"].size(), 2u);
  EXPECT_NE(ok["method"].get<std::string>().find("re-opened"), std::string::npos);
  // Change one pixel of one frame: the content hash no longer matches.
  fs::path png;
  for (const auto& f : fs::recursive_directory_iterator(rec)) {
    if (f.path().extension() == ".png") {
      png = f.path();
      break;
    }
  }
  ASSERT_FALSE(png.empty());
  cv::Mat img = cv::imread(png.string(), cv::IMREAD_UNCHANGED);
  img.at<std::uint8_t>(0, 0) = static_cast<std::uint8_t>(img.at<std::uint8_t>(0, 0) ^ 1);
  ASSERT_TRUE(cv::imwrite(png.string(), img));
  const auto r = stereohil({"overlay", "last", "-o", (dir_ / "ov2").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("has changed since the run"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  // The MCAP export without images needs no source.
  EXPECT_EQ(stereohil({"export", "last", "--format", "mcap", "--no-images", "-o", (dir_ / "x.mcap").string()}).exit_code, 0);
}

TEST_F(Views, RunsFiltersDeleteAndPrune) {
  ASSERT_EQ(stereohil({"run", "--board", "stub", "--source", "synthetic:door-approach,seed=3", "--rate", "max", "--label", "alpha"}).exit_code, 0);
  ASSERT_EQ(stereohil({"run", "--board", "stub", "--source", "synthetic:corridor", "--rate", "max", "--frames", "20", "--label", "beta"}).exit_code, 0);
  ASSERT_EQ(stereohil({"run", "--board", "stub", "--source", "closed-loop:gate", "--frames", "60", "--label", "gamma"}).exit_code, 0);
  auto ids = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "runs");
    args.push_back("--json");
    std::vector<int> out;
    const auto listed = json_of(args);  // kept alive: the loop walks into it
    for (const auto& r : listed["runs"]) out.push_back(r["run_id"]);
    return out;
  };
  EXPECT_EQ(ids({}), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(ids({"--label", "bet"}), (std::vector<int>{2}));
  EXPECT_EQ(ids({"--source", "closed-loop"}), (std::vector<int>{3}));
  EXPECT_EQ(ids({"--status", "completed", "--limit", "2"}), (std::vector<int>{2, 3}));
  EXPECT_EQ(ids({"--since", "1h"}), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(ids({"--since", "2200-01-01T00:00Z"}), (std::vector<int>{}));
  EXPECT_EQ(ids({"--since", "2020-01-01"}), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(stereohil({"runs", "--status", "done"}).exit_code, 2);
  EXPECT_EQ(stereohil({"runs", "--since", "yesterday"}).exit_code, 2);
  EXPECT_EQ(stereohil({"runs", "--since", "2999-01-01"}).exit_code, 2);
  const auto listed = json_of({"runs", "--json"});
  EXPECT_TRUE(listed["runs"][2]["mission"].is_object());
  EXPECT_TRUE(listed["runs"][0]["mission"].is_null());
  const auto text = stereohil({"runs"});
  EXPECT_NE(text.out.find("gate: "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(listed["runs"][0]["started_at"].get<std::string>()), std::string::npos) << "full timestamps";

  EXPECT_EQ(stereohil({"runs", "delete", "2"}).exit_code, 0);
  EXPECT_EQ(ids({}), (std::vector<int>{1, 3}));
  Db db(db_);
  EXPECT_EQ(db.count("select count(*) from frames where run_id = 2"), 0) << "rows go with the run";
  EXPECT_EQ(stereohil({"runs", "delete", "2"}).exit_code, 2);
  EXPECT_EQ(json_of({"runs", "prune", "--older-than", "1h", "--json"})["deleted"].size(), 0u);
  EXPECT_EQ(json_of({"runs", "prune", "--older-than", "0s", "--dry-run", "--json"})["would_delete"].size(), 2u);
  EXPECT_EQ(json_of({"runs", "prune", "--older-than", "0s", "--json"})["deleted"].size(), 2u);
  EXPECT_EQ(ids({}), (std::vector<int>{}));
  EXPECT_EQ(db.count("select count(*) from frames"), 0);
  EXPECT_EQ(stereohil({"runs", "prune", "--older-than", "soon"}).exit_code, 2);
}

TEST_F(Views, UnknownSubcommandSaysSo) {
  const auto r = stereohil({"frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown subcommand 'frobnicate'"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace
