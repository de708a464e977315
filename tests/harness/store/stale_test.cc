// Runs whose process died: stale detection, and kill -9 in the middle of a run.
#include <gtest/gtest.h>

#include <csignal>
#include <functional>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "stereohil/store/sqlite.h"
#include "stereohil/store/store.h"
#include "store_test_util.h"

namespace stereohil::store::testing {
namespace {

using sql::Database;

class StoreStale : public TempDirTest {};
class StoreCrash : public TempDirTest {};

// Runs `body` in a forked child that leaves with _exit (no destructors, no atexit: like a crash).
pid_t spawn(const std::function<int()>& body) {
  std::fflush(nullptr);  // or the child would inherit, and might repeat, buffered output
  pid_t pid = fork();
  if (pid == 0) {
    int code = 100;
    try {
      code = body();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
      code = 101;
    }
    _exit(code);
  }
  return pid;
}

int wait_exit_code(pid_t pid) {
  int status = 0;
  EXPECT_EQ(waitpid(pid, &status, 0), pid);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string raw_status(const std::string& path, int64_t run) {
  Database db(path, Database::Mode::ReadOnly);
  auto st = db.prepare("SELECT status FROM runs WHERE id = ?");
  st.bind(1, run);
  return st.step() ? st.column_text(0) : "<missing>";
}

bool has_abort_event(Store& s, int64_t run) {
  for (const auto& e : s.events(run)) {
    if (e.kind == "abort" && e.level == "warning") return true;
  }
  return false;
}

TEST_F(StoreStale, RunOfAnExitedProcessIsMarkedAbortedOnOpen) {
  std::string path = db_path();
  { auto s = Store::open(path); }  // create the file before the child races for it
  pid_t child = spawn([&] {
    auto s = Store::open(path);
    int64_t run = s->begin_run(sample_meta("orphan"));
    for (int i = 0; i < 10; ++i) s->add_frame(run, frame(i));
    s->flush();
    return static_cast<int>(run);  // exits without finish_run, as a crash would
  });
  int run = wait_exit_code(child);
  ASSERT_GT(run, 0);
  EXPECT_EQ(raw_status(path, run), "running");

  auto s = Store::open(path);
  auto sum = s->summary(run);
  ASSERT_TRUE(sum);
  EXPECT_EQ(sum->status, "aborted");
  EXPECT_EQ(sum->frames, 10);
  EXPECT_FALSE(sum->ended_at.empty());
  EXPECT_TRUE(has_abort_event(*s, run));
  EXPECT_EQ(s->run_meta(run)["summary"]["stale"], true);
  EXPECT_EQ(s->mark_stale_runs_aborted(), 0);  // only once
}

TEST_F(StoreStale, ZombieCountsAsDead) {
  std::string path = db_path();
  { auto s = Store::open(path); }
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  pid_t child = spawn([&] {
    close(fds[0]);
    auto s = Store::open(path);
    int64_t run = s->begin_run(sample_meta("zombie"));
    return write(fds[1], &run, sizeof run) == sizeof run ? 0 : 1;
  });
  close(fds[1]);
  int64_t run = 0;
  ASSERT_EQ(read(fds[0], &run, sizeof run), static_cast<ssize_t>(sizeof run));
  close(fds[0]);
  // Not reaped yet: kill(pid, 0) still succeeds, but the child is a zombie once it has exited.
  siginfo_t info{};
  ASSERT_EQ(waitid(P_PID, static_cast<id_t>(child), &info, WEXITED | WNOWAIT), 0);
  auto s = Store::open(path);
  EXPECT_EQ(s->summary(run)->status, "aborted");
  EXPECT_EQ(wait_exit_code(child), 0);
}

TEST_F(StoreStale, LiveRunsAndRunsOfOtherHostsAreKept) {
  auto s = Store::open(db_path());
  int64_t mine = s->begin_run(sample_meta("mine"));
  int64_t remote = s->begin_run(sample_meta("remote"));
  {
    Database db(db_path());
    // A pid that cannot be alive here, but on another machine: nothing can be said about it.
    db.prepare("UPDATE runs SET pid_host = 'some-other-host', pid = 2147483000 WHERE id = ?").bind(1, remote).run();
  }
  EXPECT_EQ(s->mark_stale_runs_aborted(), 0);
  auto again = Store::open(db_path());  // a second store in the same live process
  EXPECT_EQ(again->summary(mine)->status, "running");
  EXPECT_EQ(again->summary(remote)->status, "running");
}

TEST_F(StoreStale, ReusedPidIsNotMistakenForTheRunsProcess) {
  auto s = Store::open(db_path());
  int64_t run = s->begin_run(sample_meta());
  {
    // Same pid as a live process (this one), but that process started at another time: the
    // run's own process is gone and the pid was handed out again.
    Database db(db_path());
    db.prepare("UPDATE runs SET pid_start_ticks = pid_start_ticks + 1 WHERE id = ?").bind(1, run).run();
  }
  EXPECT_EQ(s->mark_stale_runs_aborted(), 1);
  EXPECT_EQ(s->summary(run)->status, "aborted");
  EXPECT_TRUE(has_abort_event(*s, run));
}

TEST_F(StoreStale, RunOfAnEarlierBootIsStale) {
  auto s = Store::open(db_path());
  int64_t run = s->begin_run(sample_meta());
  {
    Database db(db_path());
    db.prepare("UPDATE runs SET boot_id = 'not-this-boot' WHERE id = ?").bind(1, run).run();
  }
  EXPECT_EQ(s->mark_stale_runs_aborted(), 1);
}

// kill -9 in the middle of a run: the file stays consistent, every frame committed before the
// kill is there, and the next open marks the run aborted. Killed at a few different moments so
// the kill lands both between and inside commits.
TEST_F(StoreCrash, SigkillMidRunKeepsFlushedFramesAndIntegrity) {
  for (int delay_ms : {5, 60, 250}) {
    SCOPED_TRACE("kill after " + std::to_string(delay_ms) + " ms");
    std::string path = db_path("crash-" + std::to_string(delay_ms) + ".db");
    { auto s = Store::open(path); }
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    constexpr int64_t kFlushed = 500;
    pid_t child = spawn([&] {
      close(fds[0]);
      StoreOptions opt;
      opt.batch_rows = 64;
      auto s = Store::open(path, opt);
      int64_t run = s->begin_run(sample_meta("crash"));
      int64_t seq = 0;
      auto one = [&] {
        s->add_frame(run, frame(seq));
        s->add_gates(run, {GateRow{seq, 0, true, 60, 40, 8, 12, 0, 0.7, 3, 0, 0, 0, 0}});
        s->add_control(run, ControlRow{seq, 0, 1, false, 1, 3, 50, 60, 0, 0.1, 0});
        ++seq;
      };
      while (seq < kFlushed) one();
      s->flush();
      if (write(fds[1], &run, sizeof run) != sizeof run) return 1;
      for (;;) {  // keep writing until the parent kills us
        one();
        if (seq % 32 == 0) std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    });
    close(fds[1]);
    int64_t run = 0;
    ASSERT_EQ(read(fds[0], &run, sizeof run), static_cast<ssize_t>(sizeof run));
    close(fds[0]);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status));
    ASSERT_EQ(WTERMSIG(status), SIGKILL);

    {
      Database db(path);
      EXPECT_EQ(db.query_text("PRAGMA integrity_check"), "ok");
      EXPECT_EQ(db.query_int64("SELECT count(*) FROM pragma_foreign_key_check"), 0);
    }
    EXPECT_EQ(raw_status(path, run), "running");

    auto s = Store::open(path);
    auto frames = s->frames(run);
    ASSERT_GE(frames.size(), static_cast<std::size_t>(kFlushed));
    // By then the child has committed more batches on its own: the kill hit a run in progress.
    if (delay_ms >= 250) {
      EXPECT_GT(frames.size(), static_cast<std::size_t>(kFlushed));
    }
    // Batches commit in order, so what survived is a gap-free prefix of what was written.
    for (std::size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i].frame_seq, static_cast<int64_t>(i));
    EXPECT_EQ(frames[42], frame(42));
    EXPECT_GE(s->gates(run).size(), static_cast<std::size_t>(kFlushed));
    EXPECT_GE(s->controls(run).size(), static_cast<std::size_t>(kFlushed));
    auto sum = s->summary(run);
    EXPECT_EQ(sum->status, "aborted");
    EXPECT_TRUE(has_abort_event(*s, run));
  }
}

}  // namespace
}  // namespace stereohil::store::testing
