#include "stereohil/doorset/doorset.h"

#include <memory>

#include "stereohil/core/snake_gate.h"
#include "stereohil/frame/door_score.h"
#include "stereohil/stats/percentiles.h"

namespace stereohil::doorset {

std::vector<ItemResult> evaluate(const std::vector<world::DoorSetItem>& set, const core::Params& params) {
  std::vector<ItemResult> out;
  out.reserve(set.size());
  auto ws = std::make_unique<core::GateWorkspace>();
  for (std::size_t i = 0; i < set.size(); ++i) {
    const world::DoorSetItem& item = set[i];
    core::Xorshift32 rng(core::frame_seed(params.seed, static_cast<std::uint32_t>(i)));
    core::proto::Gate gates[core::proto::kMaxGates];
    const core::GateDetection det = core::detect_gates(item.pair.left.data(), params, rng, gates, ws.get());
    core::proto::Result result;
    result.door_valid = det.door_found ? 1 : 0;
    if (det.door_found) result.door = det.door;
    const frame::DoorScore s = frame::score_door(item.doors, &result);
    ItemResult r;
    r.id = item.id;
    r.condition = item.condition;
    r.has_door = item.has_door;
    r.reported = det.door_found;
    r.true_positive = s.true_positive;
    r.false_door = s.false_positive;
    r.centre_error_px = s.true_positive ? s.centre_error_px : 0.0;
    r.door = det.door;
    r.gates = det.gate_count;
    r.pixel_tests = det.stats.pixel_tests;
    r.budget_exhausted = det.stats.budget_exhausted != 0;
    out.push_back(r);
  }
  return out;
}

namespace {

nlohmann::json summary_of(const std::vector<const ItemResult*>& rs) {
  std::size_t doors = 0, detected = 0, false_doors = 0, exhausted = 0;
  std::vector<double> err, tests;
  for (const ItemResult* r : rs) {
    if (r->has_door) ++doors;
    if (r->has_door && r->true_positive) ++detected;
    if (r->false_door) ++false_doors;
    if (r->budget_exhausted) ++exhausted;
    if (r->true_positive) err.push_back(r->centre_error_px);
    tests.push_back(static_cast<double>(r->pixel_tests));
  }
  const stats::Percentiles e = stats::percentiles(err);
  const stats::Percentiles t = stats::percentiles(tests);
  const auto defined = [&](double v) { return err.empty() ? nlohmann::json(nullptr) : nlohmann::json(v); };
  return {{"images", rs.size()},
          {"doors", doors},
          {"detected", detected},
          {"recall", doors > 0 ? nlohmann::json(static_cast<double>(detected) / static_cast<double>(doors)) : nlohmann::json(nullptr)},
          {"false_doors", false_doors},
          {"false_door_rate", rs.empty() ? nlohmann::json(nullptr) : nlohmann::json(static_cast<double>(false_doors) / static_cast<double>(rs.size()))},
          {"centre_error_px", {{"p50", defined(e.p50)}, {"p95", defined(e.p95)}, {"max", defined(e.max)}}},
          {"budget_exhausted", exhausted},
          {"pixel_tests", {{"p50", t.p50}, {"max", t.max}}}};
}

}  // namespace

nlohmann::json summarize(const std::vector<ItemResult>& results) {
  const auto& conds = world::door_set_conditions();
  nlohmann::json per = nlohmann::json::array();
  std::vector<const ItemResult*> all, with_door, without;
  for (const ItemResult& r : results) {
    all.push_back(&r);
    (r.has_door ? with_door : without).push_back(&r);
  }
  for (std::size_t c = 0; c < conds.size(); ++c) {
    std::vector<const ItemResult*> rs;
    for (const ItemResult& r : results) {
      if (r.condition == c) rs.push_back(&r);
    }
    if (rs.empty()) continue;
    nlohmann::json j = summary_of(rs);
    j["condition"] = conds[c].name;
    j["door"] = conds[c].door;
    j["what"] = conds[c].what;
    per.push_back(j);
  }
  return {{"overall", summary_of(all)},
          {"door_images", summary_of(with_door)},
          {"non_door_images", summary_of(without)},
          {"conditions", per}};
}

}  // namespace stereohil::doorset
