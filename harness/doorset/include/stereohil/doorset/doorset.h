// The core's door detector measured on the hard door set (stereohil/world/door_set.h): per item,
// whether the door was found, where, and whether a reported door was false; per condition and
// overall, recall, false-door rate and centre error (`stereohil vision doorset`).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "stereohil/core/params.h"
#include "stereohil/world/door_set.h"

namespace stereohil::doorset {

struct ItemResult {
  std::string id;
  std::size_t condition = 0;
  bool has_door = false;
  bool reported = false;        // the detector reported a door
  bool true_positive = false;   // ... and it is the labelled one (frame::score_door)
  bool false_door = false;      // a reported door that is no labelled door
  double centre_error_px = 0;   // when true_positive
  core::proto::Gate door;       // when reported
  std::size_t gates = 0;        // gates kept (doors or not)
  std::uint32_t pixel_tests = 0;
  bool budget_exhausted = false;
};

// Runs the detector (core::detect_gates, the PRNG seeded per item with core::frame_seed(params.seed,
// index)) on every item's left image.
std::vector<ItemResult> evaluate(const std::vector<world::DoorSetItem>& set, const core::Params& params);

// Per condition and overall: images, doors, detected, recall, false_doors, false_door_rate,
// centre_error_px {p50, p95, max}, budget_exhausted, pixel_tests {p50, max}. Recall is null for
// a condition without doors.
nlohmann::json summarize(const std::vector<ItemResult>& results);

}  // namespace stereohil::doorset
