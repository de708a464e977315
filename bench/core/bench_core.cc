// ns per frame of each core stage and the whole pipeline, on the Middlebury Aloe pair, on a door
// pair rendered by the synthetic world (frame 60 of synthetic:door-approach, as `stereohil run`
// streams it) and on a drawn door scene, with OpenCV's StereoBM (block 5, 32 disparities) on the
// same pairs in the same program. OpenCV runs single-threaded (cv::setNumThreads(1)) so both
// sides use one core. The stereo matcher runs with the kernel this CPU picks (kAuto) and, on
// Aloe, with each kernel (stereo.h). Issue 17's goals: stereo >= 3x and the pipeline >= 2x
// faster than StereoBM on Aloe and on the rendered door pair.
//   taskset -c 1 build/release/bench/core/bench_core --benchmark_repetitions=5
//     --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "stereohil/core/pipeline.h"
#include "stereohil/world/scenes.h"

namespace core = stereohil::core;
namespace proto = stereohil::proto;

namespace {

struct Pair {
  cv::Mat left, right;
};

const Pair& aloe() {
  static const Pair p = [] {
    const std::string dir = STEREOHIL_ALOE_DIR;
    Pair r{cv::imread(dir + "/left.png", cv::IMREAD_GRAYSCALE), cv::imread(dir + "/right.png", cv::IMREAD_GRAYSCALE)};
    if (r.left.empty() || r.right.empty() || r.left.cols != core::kWidth || r.left.rows != core::kHeight) {
      std::fprintf(stderr, "bench_core: cannot read the Aloe pair from %s\n", dir.c_str());
      std::exit(2);
    }
    return r;
  }();
  return p;
}

// The synthetic world's door approach, frame 60 (the door about 2.2 m ahead, in view).
const Pair& door_rendered() {
  static const Pair p = [] {
    stereohil::world::SyntheticSequence seq("door-approach", 1);
    const stereohil::world::RenderedPair f = seq.frame(60);
    Pair r{cv::Mat(core::kHeight, core::kWidth, CV_8UC1), cv::Mat(core::kHeight, core::kWidth, CV_8UC1)};
    std::copy(f.left.begin(), f.left.end(), r.left.data);
    std::copy(f.right.begin(), f.right.end(), r.right.data);
    return r;
  }();
  return p;
}

// A dark 3-sided door frame on a bright textured wall 1.5 m away (disparity ~4.7 px), the frame
// itself at the same depth.
const Pair& door() {
  static const Pair p = [] {
    Pair r{cv::Mat(core::kHeight, core::kWidth, CV_8UC1), cv::Mat(core::kHeight, core::kWidth, CV_8UC1)};
    std::uint32_t s = 12345;
    std::vector<std::uint8_t> tex(static_cast<std::size_t>(core::kWidth + 8) * core::kHeight);
    for (auto& v : tex) {
      s = s * 1664525u + 1013904223u;
      v = static_cast<std::uint8_t>(140 + (s >> 8) % 110);
    }
    const int d = 5;
    for (int y = 0; y < core::kHeight; ++y)
      for (int x = 0; x < core::kWidth; ++x) {
        r.left.at<std::uint8_t>(y, x) = tex[static_cast<std::size_t>(y * (core::kWidth + 8) + x)];
        r.right.at<std::uint8_t>(y, x) = tex[static_cast<std::size_t>(y * (core::kWidth + 8) + x + d)];
      }
    auto frame = [](cv::Mat& m, int x0) {
      m(cv::Rect(x0, 20, 40, 4)).setTo(40);
      m(cv::Rect(x0, 20, 4, 66)).setTo(40);
      m(cv::Rect(x0 + 36, 20, 4, 66)).setTo(40);
    };
    frame(r.left, 40);
    frame(r.right, 40 - d);
    return r;
  }();
  return p;
}

core::Pipeline g_pipeline;
core::DisparityMap g_map;
core::StereoWorkspace g_ws;

void BM_Stereo(benchmark::State& st, const Pair& (*pair)(), core::StereoKernel kernel) {
  const Pair& p = pair();
  const core::Params params;
  core::StereoStats s;
  if (!core::stereo_kernel_available(kernel)) {
    st.SkipWithError("kernel not available on this CPU");
    return;
  }
  g_ws.kernel = kernel;
  for (auto _ : st) {
    s = core::compute_disparity(p.left.data, p.right.data, params, &g_ws, &g_map);
    benchmark::DoNotOptimize(g_map.value[0]);
  }
  st.counters["evaluated"] = s.evaluated;
  st.counters["matched"] = s.matched;
}

void BM_Droplet(benchmark::State& st, const Pair& (*pair)()) {
  const Pair& p = pair();
  const core::Params params;
  static core::Droplet droplet;
  droplet.configure(params);
  core::compute_disparity(p.left.data, p.right.data, params, &g_ws, &g_map);
  for (auto _ : st) {
    proto::DropletOutput o = droplet.update(g_map);
    benchmark::DoNotOptimize(o);
  }
}

void BM_SnakeGate(benchmark::State& st, const Pair& (*pair)()) {
  const Pair& p = pair();
  const core::Params params;
  core::Xorshift32 rng(params.seed);
  proto::Gate gates[proto::kMaxGates];
  core::GateWorkspace ws;
  core::GateDetection det;
  for (auto _ : st) {
    rng.reseed(params.seed);
    det = core::detect_gates(p.left.data, params, rng, gates, &ws);
    benchmark::DoNotOptimize(gates[0]);
  }
  st.counters["gates"] = static_cast<double>(det.gate_count);
  st.counters["door"] = det.door_found ? 1 : 0;
  st.counters["searches"] = det.stats.searches;
  st.counters["pixel_tests"] = det.stats.pixel_tests;
}

void BM_Control(benchmark::State& st) {
  core::Controller c;
  c.configure(core::Params{});
  proto::Gate door;
  door.bearing_rad = 0.1f;
  door.height_rad = 0.3f;
  proto::DropletOutput drop;
  bool seen = false;
  for (auto _ : st) {
    seen = !seen;
    proto::ControlOutput o = c.update(seen, door, drop);
    benchmark::DoNotOptimize(o);
  }
}

// The counters split the time by stage (host nanoseconds from the Result's stage_time, mean per
// frame); the snake-gate's PRNG runs on across frames here, as on the board, so its samples and
// cost vary from frame to frame (BM_SnakeGate reseeds every time).
void BM_Pipeline(benchmark::State& st, const Pair& (*pair)()) {
  const Pair& p = pair();
  g_pipeline.configure(core::Params{});
  proto::Result r;
  double stage_ns[proto::kStageCount] = {};
  for (auto _ : st) {
    g_pipeline.process(p.left.data, p.right.data, &r);
    benchmark::DoNotOptimize(r);
    for (std::size_t i = 0; i < proto::kStageCount; ++i) stage_ns[i] += r.stage_time[i];
  }
  st.counters["matched"] = r.stereo_matched;
  st.counters["gates"] = r.gate_count;
  const double n = static_cast<double>(st.iterations());
  st.counters["stereo_ns"] = stage_ns[static_cast<std::size_t>(proto::Stage::kStereo)] / n;
  st.counters["droplet_ns"] = stage_ns[static_cast<std::size_t>(proto::Stage::kDroplet)] / n;
  st.counters["snake_gate_ns"] = stage_ns[static_cast<std::size_t>(proto::Stage::kSnakeGate)] / n;
}

void BM_OpenCV_StereoBM(benchmark::State& st, const Pair& (*pair)()) {
  cv::setNumThreads(1);
  const Pair& p = pair();
  cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(32, 5);
  cv::Mat disp;
  for (auto _ : st) {
    bm->compute(p.left, p.right, disp);
    benchmark::DoNotOptimize(disp.data);
  }
}

void BM_OpenCV_StereoSGBM(benchmark::State& st) {
  cv::setNumThreads(1);
  const Pair& p = aloe();
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 32, 5);
  cv::Mat disp;
  for (auto _ : st) {
    sgbm->compute(p.left, p.right, disp);
    benchmark::DoNotOptimize(disp.data);
  }
}

}  // namespace

BENCHMARK_CAPTURE(BM_Stereo, aloe, aloe, core::StereoKernel::kAuto);
BENCHMARK_CAPTURE(BM_Stereo, door_rendered, door_rendered, core::StereoKernel::kAuto);
BENCHMARK_CAPTURE(BM_Stereo, door, door, core::StereoKernel::kAuto);
BENCHMARK_CAPTURE(BM_Stereo, aloe_portable, aloe, core::StereoKernel::kPortable);
BENCHMARK_CAPTURE(BM_Stereo, aloe_sse2, aloe, core::StereoKernel::kSse2);
BENCHMARK_CAPTURE(BM_Stereo, aloe_avx2, aloe, core::StereoKernel::kAvx2);
BENCHMARK_CAPTURE(BM_Stereo, aloe_avx512, aloe, core::StereoKernel::kAvx512);
BENCHMARK_CAPTURE(BM_Droplet, aloe, aloe);
BENCHMARK_CAPTURE(BM_Droplet, door_rendered, door_rendered);
BENCHMARK_CAPTURE(BM_Droplet, door, door);
BENCHMARK_CAPTURE(BM_SnakeGate, aloe, aloe);
BENCHMARK_CAPTURE(BM_SnakeGate, door_rendered, door_rendered);
BENCHMARK_CAPTURE(BM_SnakeGate, door, door);
BENCHMARK(BM_Control);
BENCHMARK_CAPTURE(BM_Pipeline, aloe, aloe);
BENCHMARK_CAPTURE(BM_Pipeline, door_rendered, door_rendered);
BENCHMARK_CAPTURE(BM_Pipeline, door, door);
BENCHMARK_CAPTURE(BM_OpenCV_StereoBM, aloe, aloe);
BENCHMARK_CAPTURE(BM_OpenCV_StereoBM, door_rendered, door_rendered);
BENCHMARK_CAPTURE(BM_OpenCV_StereoBM, door, door);
BENCHMARK(BM_OpenCV_StereoSGBM);

BENCHMARK_MAIN();
