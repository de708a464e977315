// The core's configuration is the protocol's parameter struct, so CONFIGURE maps onto it 1:1.
#pragma once
#include "stereohil/protocol/messages.h"
#include "stereohil/protocol/status.h"

namespace stereohil::core {

namespace proto = ::stereohil::proto;
using Params = proto::AlgorithmParams;

// Range check of every field (what Pipeline::configure rejects with kBadValue):
//   disparity_range 1..20, min_disparity + disparity_range - 1 <= 40, distinct_ratio_q8 >= 256,
//   subpixel 0/1, positive finite speeds/rates/times/lengths/focal/baseline, avoid_rate <= 10,
//   n_max_gates 1..kMaxGates, min_side_px 2..64, gray_min <= gray_max, min_fitness 0..1,
//   door_sides 2..4, bearing_lpf_alpha in (0,1], frame_period_s in (0, 1], durations 0..600 s,
//   avoid_rate_rps <= max_turn_rate_rps <= 10.
proto::Status validate(const Params& p);

}  // namespace stereohil::core
