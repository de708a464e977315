#include "stereohil/core/pipeline.h"

#include "stereohil/core/board_clock.h"

namespace stereohil::core {
namespace {

std::uint32_t elapsed(std::uint64_t from, std::uint64_t to) {
  const std::uint64_t d = to >= from ? to - from : 0;
  return d > 0xFFFFFFFFull ? 0xFFFFFFFFu : static_cast<std::uint32_t>(d);
}

}  // namespace

proto::Status Pipeline::configure(const Params& p) {
  STEREOHIL_TRY(validate(p));
  params_ = p;
  droplet_.configure(params_);
  control_.configure(params_);
  configured_ = true;
  reset();
  return proto::Status::kOk;
}

void Pipeline::reset() {
  if (!configured_) return;
  droplet_.reset();
  control_.reset();
  gate_stats_ = GateStats{};
  frames_ = 0;
  for (std::size_t i = 0; i < kPixels; ++i) disparity_.value[i] = 0;
}

void Pipeline::process(const std::uint8_t* left, const std::uint8_t* right, std::uint32_t frame_seq,
                       const float* measured_heading, proto::Result* out) {
  if (!configured_) (void)configure(Params{});
  rng_.reseed(frame_seed(params_.seed, frame_seq));

  const std::uint64_t t0 = board_clock_now();
  const StereoStats st = compute_disparity(left, right, params_, &stereo_ws_, &disparity_);
  const std::uint64_t t1 = board_clock_now();
  const proto::DropletOutput drop = droplet_.update(disparity_);
  const std::uint64_t t2 = board_clock_now();
  const GateDetection det = detect_gates(left, params_, rng_, out->gates, &gate_ws_);
  const std::uint64_t t3 = board_clock_now();
  const proto::ControlOutput ctl = control_.update(det.door_found, det.door, drop, measured_heading,
                                                        droplet_.path_points());
  const std::uint64_t t4 = board_clock_now();

  gate_stats_ = det.stats;
  ++frames_;

  out->clock_unit = board_clock_unit();
  out->stage_time[static_cast<std::size_t>(proto::Stage::kStereo)] = elapsed(t0, t1);
  out->stage_time[static_cast<std::size_t>(proto::Stage::kDroplet)] = elapsed(t1, t2);
  out->stage_time[static_cast<std::size_t>(proto::Stage::kSnakeGate)] = elapsed(t2, t3);
  out->stage_time[static_cast<std::size_t>(proto::Stage::kControl)] = elapsed(t3, t4);
  out->stack_high_water_bytes = board_stack_high_water_bytes();
  out->stereo_evaluated = st.evaluated;
  out->stereo_matched = st.matched;
  out->gate_count = static_cast<std::uint8_t>(det.gate_count);
  // Unused gate slots are cleared so a Result never carries stale data from an earlier frame.
  for (std::size_t i = det.gate_count; i < proto::kMaxGates; ++i) out->gates[i] = proto::Gate{};
  out->door_valid = det.door_found ? 1 : 0;
  out->door = det.door_found ? det.door : proto::Gate{};
  out->droplet = drop;
  out->control = ctl;
  out->gate_pixel_tests = det.stats.pixel_tests;
  // Ran out = reached the bound (the detector refuses every test beyond it), whether or not a
  // sample was left to draw.
  out->gate_budget_exhausted = det.stats.pixel_tests >= kMaxPixelTests ? 1 : 0;
}

MemoryReport memory_report() {
  MemoryReport m;
  m.pipeline_total = sizeof(Pipeline);
  m.disparity_map = sizeof(DisparityMap);
  m.stereo_workspace = sizeof(StereoWorkspace);
  m.droplet_table = sizeof(DropletTable);
  m.droplet_state = sizeof(Droplet) - sizeof(DropletTable);
  m.controller = sizeof(Controller);
  m.prng = sizeof(Xorshift32);
  m.params = sizeof(Params);
  m.gate_stats = sizeof(GateStats);
  m.gate_workspace = sizeof(GateWorkspace);
  return m;
}

}  // namespace stereohil::core
