// `stereohil vision doorset`: the core's door detector on the hard door set (harness/world
// door_set.h, docs/DESIGN.md "Door detector set"): recall, false doors and centre error per
// condition; --out writes the set (both images, labels and what the detector reported).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cli.h"
#include "stereohil/board_spec.h"
#include "stereohil/doorset/doorset.h"

namespace stereohil::cli {
namespace {

void write_set(const std::string& dir, const std::vector<world::DoorSetItem>& set,
               const std::vector<doorset::ItemResult>& results, std::uint32_t seed) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError("--out " + dir + ": cannot create the directory (" + ec.message() + ")");
  nlohmann::json items = nlohmann::json::array();
  for (std::size_t i = 0; i < set.size(); ++i) {
    const world::DoorSetItem& it = set[i];
    const cv::Mat l(board::kHeight, board::kWidth, CV_8UC1, const_cast<std::uint8_t*>(it.pair.left.data()));
    const cv::Mat r(board::kHeight, board::kWidth, CV_8UC1, const_cast<std::uint8_t*>(it.pair.right.data()));
    write_png(dir + "/" + it.id + "-left.png", l, "--out");
    write_png(dir + "/" + it.id + "-right.png", r, "--out");
    nlohmann::json doors = nlohmann::json::array();
    for (const frame::DoorTruth& d : it.doors) doors.push_back({{"corners", d.corners}, {"must_detect", d.must_detect}});
    const doorset::ItemResult& res = results[i];
    items.push_back({{"id", it.id},
                     {"condition", world::door_set_conditions()[it.condition].name},
                     {"left", it.id + "-left.png"},
                     {"right", it.id + "-right.png"},
                     {"doors", doors},
                     {"drawn", it.drawn},
                     {"detected", {{"door", res.reported ? gate_json(res.door) : nlohmann::json(nullptr)},
                                   {"true_positive", res.true_positive},
                                   {"false_door", res.false_door},
                                   {"gates", res.gates},
                                   {"pixel_tests", res.pixel_tests}}}});
  }
  std::ofstream out(dir + "/labels.json");
  out << nlohmann::json{{"format", "stereohil-doorset-1"}, {"seed", seed}, {"items", items}}.dump(1) << "\n";
  if (!out) throw InputError("--out " + dir + "/labels.json: cannot write");
}

std::string pct(const nlohmann::json& v) { return v.is_null() ? "   -  " : fmt::format("{:6.3f}", v.get<double>()); }
std::string px(const nlohmann::json& v) { return v.is_null() ? "  - " : fmt::format("{:4.1f}", v.get<double>()); }

}  // namespace

int vision_doorset_command(const DoorsetArgs& a) {
  const core::Params params = load_params(a.config);
  const std::vector<world::DoorSetItem> set = world::make_door_set(a.seed, a.per_condition);
  const std::vector<doorset::ItemResult> results = doorset::evaluate(set, params);
  if (!a.out.empty()) write_set(a.out, set, results, a.seed);
  nlohmann::json s = doorset::summarize(results);
  s["seed"] = a.seed;
  s["per_condition"] = a.per_condition;
  if (a.json) {
    std::cout << s.dump() << std::endl;
    return 0;
  }
  std::printf("door set seed %u: %zu images (%zu with a door)\n", a.seed, set.size(),
              s["door_images"]["images"].get<std::size_t>());
  std::printf("%-13s %6s %5s %6s %6s %8s %7s %7s %8s\n", "condition", "images", "doors", "recall", "false",
              "fd-rate", "err p50", "err p95", "budget");
  auto row = [](const std::string& name, const nlohmann::json& j) {
    std::printf("%-13s %6zu %5zu %6s %6zu %8s %7s %7s %8zu\n", name.c_str(), j["images"].get<std::size_t>(),
                j["doors"].get<std::size_t>(), pct(j["recall"]).c_str(), j["false_doors"].get<std::size_t>(),
                pct(j["false_door_rate"]).c_str(), px(j["centre_error_px"]["p50"]).c_str(),
                px(j["centre_error_px"]["p95"]).c_str(), j["budget_exhausted"].get<std::size_t>());
  };
  for (const auto& c : s["conditions"]) row(c["condition"].get<std::string>(), c);
  row("all", s["overall"]);
  if (!a.out.empty()) std::printf("set written to %s (labels.json)\n", a.out.c_str());
  return 0;
}

}  // namespace stereohil::cli
