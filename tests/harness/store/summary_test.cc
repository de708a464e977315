// The run_summary view: counts and nearest-rank latency percentiles computed in SQL.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "stereohil/store/sqlite.h"
#include "stereohil/store/store.h"
#include "store_test_util.h"

namespace stereohil::store::testing {
namespace {

class StoreSummary : public TempDirTest {
 protected:
  // Frames whose latencies are the given values, in a shuffled send order so that the view
  // has to sort by latency, not rely on insertion or frame order.
  int64_t run_with_latencies(Store& s, std::vector<double> ms, int lost = 0) {
    int64_t run = s.begin_run(sample_meta());
    std::mt19937 rng(1234);
    std::shuffle(ms.begin(), ms.end(), rng);
    int64_t seq = 0;
    for (double v : ms) s.add_frame(run, frame(seq++, v));
    for (int i = 0; i < lost; ++i) s.add_frame(run, frame(seq++, std::nullopt));
    s.flush();
    return run;
  }
  static std::vector<double> range(int from, int to) {
    std::vector<double> v;
    for (int i = from; i <= to; ++i) v.push_back(i);
    return v;
  }
};

TEST_F(StoreSummary, NearestRankPercentilesOfOneToHundred) {
  auto s = Store::open(db_path());
  int64_t run = s->begin_run(sample_meta());
  // Latencies 1..100 ms answered; 5 frames lost. Deadline 38.46 ms: 62 late + 5 lost missed.
  // Every third answered frame sees a door.
  std::vector<int> order(100);
  std::iota(order.begin(), order.end(), 1);
  std::shuffle(order.begin(), order.end(), std::mt19937(7));
  int64_t seq = 0;
  int doors = 0;
  for (int ms : order) {
    FrameRow f = frame(seq++, ms);
    f.deadline_missed = ms > 38.46;
    f.door = ms % 3 == 0;
    doors += f.door ? 1 : 0;
    s->add_frame(run, f);
  }
  for (int i = 0; i < 5; ++i) {
    FrameRow f = frame(seq++, std::nullopt);
    f.deadline_missed = true;
    s->add_frame(run, f);
  }
  s->flush();
  auto sum = s->summary(run);
  ASSERT_TRUE(sum);
  EXPECT_EQ(sum->frames, 105);
  EXPECT_EQ(sum->results, 100);
  EXPECT_EQ(sum->lost, 5);
  EXPECT_EQ(sum->deadline_misses, 62 + 5);
  EXPECT_EQ(sum->doors_detected, doors);
  EXPECT_EQ(doors, 33);
  EXPECT_DOUBLE_EQ(sum->latency_p50_ms.value(), 50.0);
  EXPECT_DOUBLE_EQ(sum->latency_p95_ms.value(), 95.0);
  EXPECT_DOUBLE_EQ(sum->latency_p99_ms.value(), 99.0);
  EXPECT_DOUBLE_EQ(sum->latency_max_ms.value(), 100.0);
  EXPECT_EQ(sum->status, "running");
  EXPECT_EQ(sum->transport, "stub");
}

TEST_F(StoreSummary, SmallSamplesAndSeveralRunsInOneView) {
  auto s = Store::open(db_path());
  // Nearest rank: the value at rank ceil(p/100 * n).
  int64_t one = run_with_latencies(*s, {7});                  // every percentile is 7
  int64_t three = run_with_latencies(*s, {10, 20, 30});       // ranks 2, 3, 3
  int64_t ten = run_with_latencies(*s, range(1, 10), 2);      // ranks 5, 10, 10
  int64_t twenty = run_with_latencies(*s, range(1, 20));      // ranks 10, 19, 20
  int64_t sub_ms = run_with_latencies(*s, {0.25, 0.5, 0.75, 1.25});  // ranks 2, 4, 4
  struct Want { int64_t run; double p50, p95, p99, max; };
  for (const Want& w : {Want{one, 7, 7, 7, 7}, Want{three, 20, 30, 30, 30}, Want{ten, 5, 10, 10, 10},
                        Want{twenty, 10, 19, 20, 20}, Want{sub_ms, 0.5, 1.25, 1.25, 1.25}}) {
    auto sum = s->summary(w.run);
    ASSERT_TRUE(sum) << w.run;
    EXPECT_DOUBLE_EQ(sum->latency_p50_ms.value(), w.p50) << "run " << w.run;
    EXPECT_DOUBLE_EQ(sum->latency_p95_ms.value(), w.p95) << "run " << w.run;
    EXPECT_DOUBLE_EQ(sum->latency_p99_ms.value(), w.p99) << "run " << w.run;
    EXPECT_DOUBLE_EQ(sum->latency_max_ms.value(), w.max) << "run " << w.run;
  }
  EXPECT_EQ(s->summary(ten)->lost, 2);
  auto all = s->list_runs();
  ASSERT_EQ(all.size(), 5u);
  EXPECT_EQ(all[0].run_id, one);
  EXPECT_EQ(all[4].run_id, sub_ms);
  EXPECT_DOUBLE_EQ(all[2].latency_p50_ms.value(), 5.0);
}

TEST_F(StoreSummary, RunWithoutAnswersHasNoLatency) {
  auto s = Store::open(db_path());
  int64_t empty = s->begin_run(sample_meta());
  int64_t all_lost = run_with_latencies(*s, {}, 3);
  auto e = s->summary(empty);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->frames, 0);
  EXPECT_EQ(e->lost, 0);
  EXPECT_FALSE(e->latency_p50_ms.has_value());
  EXPECT_FALSE(e->latency_max_ms.has_value());
  auto l = s->summary(all_lost);
  EXPECT_EQ(l->frames, 3);
  EXPECT_EQ(l->results, 0);
  EXPECT_EQ(l->lost, 3);
  EXPECT_FALSE(l->latency_p99_ms.has_value());
  EXPECT_FALSE(s->summary(all_lost + 10).has_value());
}

TEST_F(StoreSummary, ViewHasTheDocumentedColumns) {
  auto s = Store::open(db_path());
  run_with_latencies(*s, {1, 2, 3});
  sql::Database db(db_path(), sql::Database::Mode::ReadOnly);
  auto st = db.prepare("SELECT * FROM run_summary");
  ASSERT_TRUE(st.step());
  std::vector<std::string> cols;
  for (int i = 0; i < st.column_count(); ++i) cols.push_back(st.column_name(i));
  std::vector<std::string> want = {"run_id", "uuid", "status", "label", "started_at", "frames", "results", "lost",
                                   "latency_p50_ms", "latency_p95_ms", "latency_p99_ms", "latency_max_ms",
                                   "deadline_misses", "doors_detected"};
  ASSERT_GE(cols.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_EQ(cols[i], want[i]);
}

TEST_F(StoreSummary, ResolveRunByIdLastAndUuidPrefix) {
  auto s = Store::open(db_path());
  RunMeta m = sample_meta();
  m.uuid = "abcd1234-0000-4000-8000-000000000001";
  int64_t a = s->begin_run(m);
  m.uuid = "abcd5678-0000-4000-8000-000000000002";
  int64_t b = s->begin_run(m);
  m.uuid = "1234abcd-0000-4000-8000-000000000003";
  int64_t c = s->begin_run(m);

  EXPECT_EQ(s->resolve_run(std::to_string(a)), a);
  EXPECT_EQ(s->resolve_run(std::to_string(b)), b);
  EXPECT_EQ(s->resolve_run("last"), c);
  EXPECT_EQ(s->resolve_run("abcd1"), a);
  EXPECT_EQ(s->resolve_run("ABCD5678"), b);                                  // case does not matter
  EXPECT_EQ(s->resolve_run("abcd5678-0000-4000-8000-000000000002"), b);      // full uuid
  EXPECT_EQ(s->resolve_run("1234"), c);  // no run 1234, so a uuid prefix
  EXPECT_FALSE(s->resolve_run("abcd").has_value());  // ambiguous
  EXPECT_EQ(s->match_runs("abcd"), (std::vector<int64_t>{a, b}));
  EXPECT_FALSE(s->resolve_run("abc").has_value());   // too short for a prefix
  EXPECT_FALSE(s->resolve_run("99").has_value());    // no such id
  EXPECT_FALSE(s->resolve_run("ffff").has_value());
  EXPECT_FALSE(s->resolve_run("ab%d").has_value());  // LIKE wildcards are not wildcards here
  EXPECT_FALSE(s->resolve_run("").has_value());
}

TEST_F(StoreSummary, ResolveLastOnAnEmptyDatabase) {
  auto s = Store::open(db_path());
  EXPECT_FALSE(s->resolve_run("last").has_value());
}

}  // namespace
}  // namespace stereohil::store::testing
