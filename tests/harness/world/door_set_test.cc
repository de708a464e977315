// The hard door set's labels and conditions: what its figures mean depends on these.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "stereohil/world/door_set.h"

namespace stereohil::world {
namespace {

std::size_t condition_index(const std::string& name) {
  const auto& c = door_set_conditions();
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (name == c[i].name) return i;
  }
  ADD_FAILURE() << "no condition " << name;
  return 0;
}

double mean_of(const std::vector<std::uint8_t>& im) {
  double s = 0;
  for (std::uint8_t v : im) s += v;
  return s / static_cast<double>(im.size());
}

TEST(DoorSet, SizesAndLabelsAsTheIssueAsks) {
  const std::vector<DoorSetItem> set = make_door_set(1, 12);
  std::size_t doors = 0, non_doors = 0;
  for (const DoorSetItem& it : set) {
    ASSERT_EQ(it.pair.left.size(), 128u * 96u);
    ASSERT_EQ(it.pair.right.size(), 128u * 96u);
    if (it.has_door) {
      ++doors;
      // Exactly one door, wholly in the image and at least half visible: a miss is a miss.
      ASSERT_EQ(it.doors.size(), 1u) << it.id;
      EXPECT_TRUE(it.doors[0].must_detect) << it.id;
      for (const auto& c : it.doors[0].corners) {
        EXPECT_GE(c[0], -0.5) << it.id;
        EXPECT_LE(c[0], 127.5) << it.id;
        EXPECT_GE(c[1], -0.5) << it.id;
        EXPECT_LE(c[1], 95.5) << it.id;
      }
    } else {
      ++non_doors;
      EXPECT_TRUE(it.doors.empty()) << it.id;
    }
  }
  EXPECT_GE(doors, 100u);
  EXPECT_GE(non_doors, 50u);
}

TEST(DoorSet, ItemsArePureFunctionsOfSeedConditionAndIndex) {
  const DoorSetItem a = make_door_set_item(7, condition_index("combined"), 3);
  const DoorSetItem b = make_door_set_item(7, condition_index("combined"), 3);
  EXPECT_EQ(a.pair.left, b.pair.left);
  EXPECT_EQ(a.pair.right, b.pair.right);
  EXPECT_EQ(a.drawn, b.drawn);
  const DoorSetItem c = make_door_set_item(8, condition_index("combined"), 3);
  EXPECT_NE(a.pair.left, c.pair.left);
  // An item does not depend on the set around it.
  const std::vector<DoorSetItem> set = make_door_set(7, 4);
  const auto it = std::find_if(set.begin(), set.end(), [](const DoorSetItem& i) { return i.id == "combined-3"; });
  ASSERT_NE(it, set.end());
  EXPECT_EQ(it->pair.left, a.pair.left);
}

TEST(DoorSet, FrameThicknessFollowsTheCondition) {
  // The bar's drawn width in pixels is what the truth shows: posts measured in the image from the
  // truth's corners of the centre line are not available, so check the metric width instead:
  // bar_m = bar_px * distance / f.
  for (const char* name : {"thin", "thick", "clean"}) {
    for (int k = 0; k < 6; ++k) {
      const DoorSetItem it = make_door_set_item(1, condition_index(name), k);
      const double px = it.drawn["bar_px"].get<double>();
      if (std::string(name) == "thin") {
        EXPECT_LE(px, 1.5) << it.id;
      }
      if (std::string(name) == "thick") {
        EXPECT_GE(px, 5.0) << it.id;
      }
      EXPECT_NEAR(it.drawn["bar_m"].get<double>(), px * it.drawn["distance_m"].get<double>() / 116.9, 1e-9);
    }
  }
}

TEST(DoorSet, ExposureChangesTheImageBrightnessByTheDrawnGain) {
  // The same view under the exposure condition is darker or brighter than an ideal camera would
  // show it; the drawn gain is in the camera model's 0.7..1.3.
  double lo = 10, hi = 0;
  for (int k = 0; k < 12; ++k) {
    const DoorSetItem it = make_door_set_item(1, condition_index("exposure"), k);
    const double g = it.drawn["gain"].get<double>();
    EXPECT_GE(g, 0.7);
    EXPECT_LE(g, 1.3);
    lo = std::min(lo, g);
    hi = std::max(hi, g);
  }
  EXPECT_LT(lo, 0.85);
  EXPECT_GT(hi, 1.15);
}

TEST(DoorSet, AngledDoorsShowPostsOfDifferentLengths) {
  int tilted = 0;
  for (int k = 0; k < 12; ++k) {
    const DoorSetItem it = make_door_set_item(1, condition_index("angle"), k);
    const double a = std::fabs(it.drawn["view_angle_deg"].get<double>());
    EXPECT_GE(a, 30.0);
    EXPECT_LE(a, 55.0);
    const auto& c = it.doors[0].corners;
    const double left = c[3][1] - c[0][1], right = c[2][1] - c[1][1];
    if (std::fabs(left - right) > 0.08 * std::max(left, right)) ++tilted;
  }
  EXPECT_GE(tilted, 9) << "an oblique view makes the near post longer than the far one";
}

TEST(DoorSet, OccludedDoorsAreHiddenInPartButAtLeastHalfVisible) {
  int hidden = 0;
  for (int k = 0; k < 12; ++k) {
    const DoorSetItem it = make_door_set_item(1, condition_index("occluded"), k);
    ASSERT_TRUE(it.drawn.contains("visible")) << it.id;
    const double v = it.drawn["visible"].get<double>();
    EXPECT_GE(v, 0.5) << it.id;
    if (v < 0.97) ++hidden;
  }
  EXPECT_GE(hidden, 6) << "most occluders must hide part of the frame";
}

TEST(DoorSet, ClutterAndNonDoorConditionsHoldWhatTheySay) {
  for (int k = 0; k < 6; ++k) {
    const DoorSetItem c = make_door_set_item(1, condition_index("clutter"), k);
    EXPECT_GE(c.drawn["clutter"].size(), 2u) << c.id;
    const DoorSetItem w = make_door_set_item(1, condition_index("window"), k);
    EXPECT_EQ(w.pair.truth.frames.size(), 1u);
    EXPECT_EQ(w.pair.truth.frames[0].kind, FrameKind::kWindow);
    const DoorSetItem d = make_door_set_item(1, condition_index("closed-door"), k);
    EXPECT_EQ(d.pair.truth.frames[0].kind, FrameKind::kClosedDoor);
    EXPECT_TRUE(d.pair.truth.frames[0].in_view);
    const DoorSetItem b = make_door_set_item(1, condition_index("blank-wall"), k);
    EXPECT_TRUE(b.pair.truth.frames.empty());
    EXPECT_GT(mean_of(b.pair.left), 60.0) << "a wall, not a dark view";
  }
}

}  // namespace
}  // namespace stereohil::world
