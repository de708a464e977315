// The per-frame pipeline: stereo -> droplet -> snake-gate (+ door filters) -> control, filling the
// protocol's RESULT message. Usable as a static/global object: all working memory is inside the
// object (about 43 KiB, see memory_report), nothing is allocated, process() uses < 4 KiB of stack.
#pragma once
#include <cstddef>
#include <cstdint>

#include "stereohil/core/control.h"
#include "stereohil/core/droplet.h"
#include "stereohil/core/image.h"
#include "stereohil/core/params.h"
#include "stereohil/core/snake_gate.h"
#include "stereohil/core/stereo.h"
#include "stereohil/protocol/status.h"

namespace stereohil::core {

class Pipeline {
 public:
  // Constant-initialisable: a global Pipeline lives in .bss and runs no constructor code.
  constexpr Pipeline() = default;

  // Validates every field (kBadValue and no change when one is out of range), precomputes the
  // droplet table and resets all state.
  proto::Status configure(const Params& p);
  // Back to the state right after the last successful configure.
  void reset();
  bool configured() const { return configured_; }

  // left/right: 128 * 96 gray, row-major. Fills every computed field of *out: clock_unit,
  // stage_time[] (board clock units, saturated at 2^32-1), stack_high_water_bytes, stereo counts,
  // gates, door, droplet, control. frame_seq, board_rx_time and board_done_time are the caller's
  // (the endpoint that received the frame) and are left untouched. Before any configure() the
  // default Params are configured implicitly. frame_seq is the host's sequence number of the
  // frame (FRAME_PAIR frame_seq): the snake-gate's PRNG is seeded from (params.seed, frame_seq)
  // for this frame alone (frame_seed()), so a frame's samples depend on nothing that came before.
  // measured_heading: the autopilot's heading for this frame (FRAME_PAIR heading_rad when its
  // heading_source is imu), or nullptr; see control.h.
  void process(const std::uint8_t* left, const std::uint8_t* right, std::uint32_t frame_seq,
               const float* measured_heading, proto::Result* out);
  void process(const std::uint8_t* left, const std::uint8_t* right, std::uint32_t frame_seq, proto::Result* out) {
    process(left, right, frame_seq, nullptr, out);
  }
  // For callers without a host sequence (tools, tests): the frames processed since the last
  // configure or reset stand in for it.
  void process(const std::uint8_t* left, const std::uint8_t* right, proto::Result* out) {
    process(left, right, frames_, out);
  }

  const DisparityMap& disparity() const { return disparity_; }
  const Params& params() const { return params_; }
  const Droplet& droplet() const { return droplet_; }
  const Controller& controller() const { return control_; }
  const GateStats& last_gate_stats() const { return gate_stats_; }
  std::uint32_t frames_processed() const { return frames_; }

 private:
  Params params_{};
  bool configured_ = false;
  std::uint32_t frames_ = 0;
  Xorshift32 rng_{};
  GateStats gate_stats_{};
  DisparityMap disparity_{};
  StereoWorkspace stereo_ws_{};
  GateWorkspace gate_ws_{};
  Droplet droplet_{};
  Controller control_{};
};

// Static memory of the core by component (bytes), for the memory report.
struct MemoryReport {
  std::size_t pipeline_total;
  std::size_t disparity_map;
  std::size_t stereo_workspace;
  std::size_t droplet_table;
  std::size_t droplet_state;  // Droplet minus its table
  std::size_t controller;
  std::size_t prng;
  std::size_t params;
  std::size_t gate_stats;
  std::size_t gate_workspace;  // colour-range blocks, skip areas
};
MemoryReport memory_report();

}  // namespace stereohil::core
