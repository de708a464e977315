// SQLite rows/s of the runs store: what the batched writer sustains, and what add_frame costs
// the caller on the I/O path.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "stereohil/store/store.h"

namespace {

using namespace stereohil::store;

// A fresh database in a temporary directory per benchmark run, removed afterwards.
class TempStore {
 public:
  TempStore() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "stereohil-bench-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) std::abort();
    dir_ = tmpl;
    store = Store::open((dir_ / "runs.db").string());
    RunMeta meta;
    meta.label = "bench";
    meta.transport = "stub";
    run = store->begin_run(meta);
  }
  ~TempStore() {
    store.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::unique_ptr<Store> store;
  int64_t run = 0;

 private:
  std::filesystem::path dir_;
};

FrameRow make_frame(int64_t seq) {
  FrameRow f;
  f.frame_seq = seq;
  f.source_index = seq;
  f.t_send_start_ns = seq * 38'461'538;
  f.t_send_end_ns = f.t_send_start_ns + 200'000;
  f.t_result_ns = f.t_send_start_ns + 9'000'000 + (seq % 17) * 100'000;
  f.board_rx = seq * 1000;
  f.board_done = seq * 1000 + 800;
  f.stage_time = {std::optional<int64_t>(500), std::optional<int64_t>(100), std::optional<int64_t>(150),
                  std::optional<int64_t>(50)};
  f.stack_high_water_bytes = 2048;
  f.evaluated = 1200;
  f.matched = 700;
  f.gate_count = 2;
  f.door = seq % 5 == 0;
  f.pacing_error_ms = 0.01;
  return f;
}

// add_frame + flush: the writer's sustained insert rate, one transaction per batch.
void BM_AddFrameFlush(benchmark::State& state) {
  TempStore t;
  const int64_t n = state.range(0);
  int64_t seq = 0;
  for (auto _ : state) {
    for (int64_t i = 0; i < n; ++i) t.store->add_frame(t.run, make_frame(seq++));
    t.store->flush();
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["rows/s"] = benchmark::Counter(static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_AddFrameFlush)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond)->UseRealTime();

// One "frame set" as the session stores it per result: a frame row, two gate rows, a control row.
void BM_FrameSetFlush(benchmark::State& state) {
  TempStore t;
  const int64_t n = state.range(0);
  int64_t seq = 0;
  for (auto _ : state) {
    for (int64_t i = 0; i < n; ++i, ++seq) {
      t.store->add_frame(t.run, make_frame(seq));
      t.store->add_gates(t.run, {GateRow{seq, 0, true, 64, 40, 9, 14, 0.02, 0.8, 3, 0.01, 0.05, 0.14, 0.22},
                                 GateRow{seq, 1, false, 20, 50, 5, 5, 0, 0.3, 2, -0.3, 0, 0.08, 0.08}});
      t.store->add_control(t.run, ControlRow{seq, 1.0, 1, false, 1, 25, 300, 320, 1.0, 0.4, 0});
    }
    t.store->flush();
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["sets/s"] = benchmark::Counter(static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate);
  state.counters["rows/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n * 4), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FrameSetFlush)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond)->UseRealTime();

// The caller's side only: what add_frame costs the session thread while the writer commits
// in the background.
void BM_AddFrameEnqueueOnly(benchmark::State& state) {
  TempStore t;
  int64_t seq = 0;
  for (auto _ : state) t.store->add_frame(t.run, make_frame(seq++));
  state.SetItemsProcessed(state.iterations());
  t.store->flush();  // after the timed loop: not part of the figure
}
// Fewer iterations than the queue holds, so this measures the enqueue, not backpressure.
BENCHMARK(BM_AddFrameEnqueueOnly)->Iterations(50000)->Unit(benchmark::kNanosecond);

}  // namespace

BENCHMARK_MAIN();
