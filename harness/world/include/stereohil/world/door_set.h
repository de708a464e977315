// The hard door set: single rendered views of a door, or of something that is not a door, each
// under one named condition of a real indoor flight (exposure, noise, blur, thin and thick frames,
// oblique views, occlusion, clutter, texture-poor walls, and all of them at once), with exact
// labels from the renderer's truth. It measures the door detector's recall, false-door rate and
// centre error per condition (`stereohil vision doorset`, docs/DESIGN.md "Door detector set").
//
// Every value drawn is a documented range of the camera model, the DelFly's flight or an indoor
// room (docs/DESIGN.md, tables "Camera model" and "Door detector set"); the set is generated, never
// selected: item k of a condition is a pure function of (seed, condition, k). A view is redrawn
// only when its label would be undefined (a door not wholly in the image or less than half
// visible), which the renderer's truth decides without looking at the detector.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "stereohil/frame/stereo_frame.h"
#include "stereohil/world/render.h"

namespace stereohil::world {

struct DoorSetCondition {
  const char* name;
  bool door;         // true: the view holds one open door the detector must report
  const char* what;  // one line for reports
};
// Door conditions first, then the non-door ones, in report order.
const std::vector<DoorSetCondition>& door_set_conditions();

struct DoorSetItem {
  std::string id;                       // "<condition>-<k>"
  std::size_t condition = 0;            // index into door_set_conditions()
  bool has_door = false;
  RenderedPair pair;                    // both images and the full truth
  std::vector<frame::DoorTruth> doors;  // doors_to_detect(pair.truth)
  nlohmann::json drawn;                 // every value drawn for this item, for reports and files
};

// One item; deterministic in (seed, condition, k). Throws std::invalid_argument for an unknown
// condition index.
DoorSetItem make_door_set_item(std::uint32_t seed, std::size_t condition, int k);

// The whole set: `per_condition` items of every condition, and `combined_factor` times as many of
// the door condition "combined" (every effect at once, the case a flight meets).
std::vector<DoorSetItem> make_door_set(std::uint32_t seed, int per_condition, int combined_factor = 3);

}  // namespace stereohil::world
