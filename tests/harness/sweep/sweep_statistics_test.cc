// A sweep's statistics over its runs' summaries: the per-figure distribution and the tally of how
// the attempts ended, and how `show sweep:ID` prints that tally.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "stereohil/report/report.h"
#include "stereohil/sweep/sweep.h"

namespace stereohil::sweep {
namespace {

using nlohmann::json;

json attempt(const std::string& reason, const std::string& kind, const std::string& state) {
  return {{"reason", reason}, {"object", kind + " 1"}, {"object_kind", kind}, {"board_state", state}};
}

json flight(int traversals, std::vector<json> log) {
  return {{"mission", {{"seed", 7}, {"traversals", traversals}, {"attempt_log", log}}}};
}

TEST(SweepStatistics, TalliesHowEveryAttemptEndedMostFrequentFirst) {
  const std::vector<json> runs = {
      flight(1, {attempt("collision", "wall", "EXPLORE")}),
      flight(3, {attempt("false_door", "closed_door", "TRACK_DOOR")}),
      flight(0, {attempt("passage", "gate", "TRAVERSE")}),
      // A multi-attempt mission: every attempt counts, not only the last.
      flight(2, {attempt("passage", "gate", "TRAVERSE"), attempt("passage", "gate", "TRAVERSE"),
                 attempt("collision", "wall", "TRAVERSE")}),
      // A run stored before attempts recorded kind and state: counted, with empty fields.
      {{"mission", {{"traversals", 0}, {"attempt_log", {{{"reason", "timeout"}, {"object", ""}}}}}}},
      // A replay has no mission: nothing to tally.
      {{"frames_sent", 10}},
  };
  const json s = sweep_statistics(runs);
  EXPECT_EQ(s["runs"], 6);
  EXPECT_DOUBLE_EQ(s["figures"]["mission.traversals"]["mean"].get<double>(), 6.0 / 5.0);
  EXPECT_FALSE(s["figures"].contains("mission.seed"));

  const json& ends = s["ends"];
  ASSERT_EQ(ends.size(), 5u) << ends.dump();
  // The most frequent first, although it is not first in the key's order.
  EXPECT_EQ(ends[0], (json{{"reason", "passage"}, {"object_kind", "gate"}, {"board_state", "TRAVERSE"}, {"count", 3}}));
  int total = 0;
  for (const json& e : ends) {
    total += e["count"].get<int>();
    if (&e != &ends[0]) {
      EXPECT_EQ(e["count"], 1) << e.dump();
    }
  }
  EXPECT_EQ(total, 7);  // every attempt of every run with a mission
  // Ties keep the key's order: reason, then kind, then state.
  EXPECT_EQ(ends[1], (json{{"reason", "collision"}, {"object_kind", "wall"}, {"board_state", "EXPLORE"}, {"count", 1}}));
  EXPECT_EQ(ends[2]["board_state"], "TRAVERSE");
  EXPECT_EQ(ends[3]["reason"], "false_door");
  EXPECT_EQ(ends[4], (json{{"reason", "timeout"}, {"object_kind", ""}, {"board_state", ""}, {"count", 1}}));
}

TEST(SweepStatistics, NoMissionNoEnds) {
  const json s = sweep_statistics({{{"frames_sent", 10}}, {{"frames_sent", 12}}});
  EXPECT_TRUE(s["ends"].is_array());
  EXPECT_TRUE(s["ends"].empty());
}

TEST(SweepStatistics, ShowPrintsTheEndsTable) {
  json w = {{"sweep_id", 3}, {"uuid", "u"}, {"status", "completed"}, {"source", "closed-loop:building"},
            {"board", "inproc"}, {"seeds", {1, 4}}, {"jobs", 2}, {"started_at", "t0"}, {"ended_at", "t1"},
            {"elapsed_s", 1.0}};
  w["summary"] = sweep_statistics({flight(1, {attempt("collision", "wall", "EXPLORE")}),
                                   flight(2, {attempt("collision", "wall", "EXPLORE")}),
                                   flight(0, {{{"reason", "timeout"}, {"object", ""}}})});
  w["summary"]["completed"] = 3;
  w["summary"]["not_completed"] = 0;
  const std::string t = report::render_sweep_text(w);
  EXPECT_NE(t.find("how the attempts ended"), std::string::npos) << t;
  EXPECT_NE(t.find("    2  collision     wall         EXPLORE\n"), std::string::npos) << t;
  EXPECT_NE(t.find("    1  timeout       -            -\n"), std::string::npos) << t;
  // Without a mission there is no such table.
  w["summary"] = sweep_statistics({{{"frames_sent", 10}}});
  EXPECT_EQ(report::render_sweep_text(w).find("how the attempts ended"), std::string::npos);
}

}  // namespace
}  // namespace stereohil::sweep
