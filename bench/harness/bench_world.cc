// Synthetic world throughput: rendered stereo pairs per second on one core, with and without the
// per-frame truth, each render kernel side by side, and one closed-loop step (issue 17: >= 2,000
// pairs/s with truth). The whole-command figures (a gate flight, sweep scaling) are
// bench/harness/world_speed.sh's.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "stereohil/world/closed_loop.h"
#include "stereohil/world/scenes.h"

namespace {

using namespace stereohil::world;

// Images only, as the harness streams them; args: antialiasing mode (0 none, 1 edges, 2 full).
// board_camera: the board's camera model (sensor.h: gain, vignetting, pixel and row noise,
// misalignment, and the motion blur from the path's previous pose) instead of the ideal one.
// kernel: the trace, shade, blur and exposure loops (render.h; kAuto is what every run uses).
void BM_RenderPair(benchmark::State& state, const char* scene_name, bool board_camera,
                   RenderOptions::Kernel kernel = RenderOptions::Kernel::kAuto) {
  if (!Renderer::has_kernel(kernel)) {
    state.SkipWithError("this CPU lacks the kernel");
    return;
  }
  const Scene scene = build_synthetic_scene(scene_name, 1);
  const std::vector<Pose> path = scripted_path(scene_name, 0, 1);
  RenderOptions opt;
  opt.antialias = static_cast<RenderOptions::Antialias>(state.range(0));
  if (board_camera) opt.sensor = SensorModel::board();
  opt.kernel = kernel;
  Renderer r(scene, {}, opt, 1);
  state.SetLabel(r.kernel_name());
  std::vector<std::uint8_t> left(128 * 96), right(128 * 96);
  std::uint64_t i = 0;
  for (auto _ : state) {
    const std::size_t k = 1 + i % (path.size() - 1);
    r.render(path[k], i, left.data(), right.data(), nullptr, board_camera ? &path[k - 1] : nullptr);
    benchmark::DoNotOptimize(left.data());
    benchmark::DoNotOptimize(right.data());
    ++i;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_RenderPair, door_approach, "door-approach", false)->Arg(0)->Arg(1)->Arg(2);
BENCHMARK_CAPTURE(BM_RenderPair, corridor, "corridor", false)->Arg(1);
BENCHMARK_CAPTURE(BM_RenderPair, gate_approach, "gate-approach", false)->Arg(1);
BENCHMARK_CAPTURE(BM_RenderPair, door_approach_board_camera, "door-approach", true)->Arg(1);
BENCHMARK_CAPTURE(BM_RenderPair, corridor_board_camera, "corridor", true)->Arg(1);
BENCHMARK_CAPTURE(BM_RenderPair, gate_approach_board_camera, "gate-approach", true)->Arg(1);
// The same images from each kernel, side by side (bit-identical; tests/harness/world/render_kernel_test.cc).
BENCHMARK_CAPTURE(BM_RenderPair, door_approach_portable, "door-approach", false, RenderOptions::Kernel::kPortable)->Arg(1);
BENCHMARK_CAPTURE(BM_RenderPair, door_approach_avx2, "door-approach", false, RenderOptions::Kernel::kAvx2)->Arg(1);
BENCHMARK_CAPTURE(BM_RenderPair, door_approach_board_camera_portable, "door-approach", true,
                  RenderOptions::Kernel::kPortable)->Arg(1);
BENCHMARK_CAPTURE(BM_RenderPair, door_approach_board_camera_avx2, "door-approach", true,
                  RenderOptions::Kernel::kAvx2)->Arg(1);

// Images plus disparity, door corners, visibility and obstacle distance.
void BM_RenderFrameWithTruth(benchmark::State& state) {
  SyntheticSequence seq("wall-sweep", 1);
  std::size_t i = 0;
  for (auto _ : state) {
    RenderedPair f = seq.frame(i % seq.size());
    benchmark::DoNotOptimize(f.left.data());
    ++i;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_RenderFrameWithTruth);

// One lockstep step of the two-rooms world with a constant command (render + truth + vehicle +
// collision and passage tests).
void BM_ClosedLoopStep(benchmark::State& state) {
  auto w = std::make_unique<ClosedLoopWorld>("two-rooms", 1);
  stereohil::proto::Result r;
  r.control.turn_rate_rps = 0.3f;
  for (auto _ : state) {
    if (w->done()) w = std::make_unique<ClosedLoopWorld>("two-rooms", 1);
    benchmark::DoNotOptimize(w->render().frame.left.data());
    w->apply(r);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_ClosedLoopStep);

}  // namespace

BENCHMARK_MAIN();
