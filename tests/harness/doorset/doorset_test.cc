// The core's door detector on the hard door set (docs/DESIGN.md "Door detector set"), seed 1,
// 12 images per condition (36 combined): 156 door and 72 non-door images. The first test asserts
// the goals on this set (docs/DESIGN.md lists the figures), the second the
// exposure-following range's gain over the fixed one on the same images.
#include <gtest/gtest.h>

#include <string>

#include "stereohil/doorset/doorset.h"

namespace stereohil::doorset {
namespace {

const std::vector<world::DoorSetItem>& door_set() {
  static const std::vector<world::DoorSetItem> s = world::make_door_set(1, 12);
  return s;
}

const nlohmann::json& condition(const nlohmann::json& summary, const std::string& name) {
  for (const auto& c : summary["conditions"]) {
    if (c["condition"] == name) return c;
  }
  static const nlohmann::json none;
  ADD_FAILURE() << "no condition " << name;
  return none;
}

TEST(DoorSet, DetectorFindsDoorsWithoutFalseOnes) {
  const nlohmann::json s = summarize(evaluate(door_set(), core::Params{}));
  std::printf("%s\n", s["overall"].dump().c_str());
  for (const auto& c : s["conditions"]) {
    std::printf("  %-13s recall %s false %s\n", c["condition"].get<std::string>().c_str(), c["recall"].dump().c_str(),
                c["false_doors"].dump().c_str());
  }
  // The goals: recall >= 0.9 over the door images and >= 0.75 in every door condition,
  // a false-door rate <= 0.02; the easy views lose nothing.
  EXPECT_GE(s["door_images"]["recall"].get<double>(), 0.9);
  EXPECT_LE(s["overall"]["false_door_rate"].get<double>(), 0.02);
  for (const auto& c : s["conditions"]) {
    if (c["door"].get<bool>()) {
      EXPECT_GE(c["recall"].get<double>(), 0.75) << c["condition"];
    }
  }
  const nlohmann::json& clean = condition(s, "clean");
  EXPECT_EQ(clean["recall"].get<double>(), 1.0);
  EXPECT_LE(clean["centre_error_px"]["p95"].get<double>(), 1.0);
  EXPECT_EQ(condition(s, "texture-poor")["recall"].get<double>(), 1.0);
  EXPECT_EQ(condition(s, "noise")["recall"].get<double>(), 1.0);
  EXPECT_EQ(condition(s, "thick")["recall"].get<double>(), 1.0);
  // Nothing that is not a door becomes one: windows, pictures, closed doors, U shapes.
  for (const char* name : {"window", "picture", "closed-door", "u-shape", "blank-wall", "clutter-only"}) {
    EXPECT_LE(condition(s, name)["false_doors"].get<int>(), 0) << name;
  }
}

TEST(DoorSet, ExposureFollowingRangeBeatsTheFixedOne) {
  core::Params fixed;
  fixed.gray_ratio_q8 = 0;
  const nlohmann::json a = summarize(evaluate(door_set(), core::Params{}));
  const nlohmann::json f = summarize(evaluate(door_set(), fixed));
  EXPECT_GE(condition(a, "exposure")["recall"].get<double>(), condition(f, "exposure")["recall"].get<double>() + 0.1);
  EXPECT_GE(condition(a, "combined")["recall"].get<double>(), condition(f, "combined")["recall"].get<double>() + 0.1);
  EXPECT_LT(a["overall"]["budget_exhausted"].get<int>(), f["overall"]["budget_exhausted"].get<int>());
}

}  // namespace
}  // namespace stereohil::doorset
