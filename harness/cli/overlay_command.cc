// `stereohil overlay RUN -o DIR [--frames A..B]`: a stored run's frames as the board saw them, with
// what it answered drawn on them (harness/overlay). The frames are brought back from the run's
// source (harness/replay: re-opened and hash-checked, or a closed-loop flight reconstructed);
// stereo and the droplet (its inside points and free gap) are recomputed from them with the run's
// configuration, and the counts and the gap's turn rate are compared with what the board reported.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include <fmt/format.h>

#include "cli.h"
#include "stereohil/core/droplet.h"
#include "stereohil/core/stereo.h"
#include "stereohil/overlay/overlay.h"
#include "stereohil/protocol_json/protocol_json.h"
#include "stereohil/replay/run_data.h"
#include "stereohil/replay/stored_frames.h"
#include "stereohil/store/store.h"

namespace stereohil::cli {
namespace {

proto::Gate gate_of(const store::GateRow& g) {
  proto::Gate out;
  out.cx = static_cast<float>(g.cx);
  out.cy = static_cast<float>(g.cy);
  out.half_width = static_cast<float>(g.half_width);
  out.half_height = static_cast<float>(g.half_height);
  out.theta = static_cast<float>(g.theta);
  out.fitness = static_cast<float>(g.fitness);
  out.sides = static_cast<std::uint8_t>(g.sides);
  out.bearing_rad = static_cast<float>(g.bearing_rad);
  out.elevation_rad = static_cast<float>(g.elevation_rad);
  out.width_rad = static_cast<float>(g.width_rad);
  out.height_rad = static_cast<float>(g.height_rad);
  return out;
}

}  // namespace

int overlay_command(const std::string& db_path, const OverlayArgs& args) {
  const auto range = args.frames.empty() ? std::pair<std::int64_t, std::int64_t>{0, std::numeric_limits<std::int64_t>::max()}
                                         : parse_frame_range("--frames", args.frames);
  auto db = store::Store::open(db_path);
  const std::int64_t id = resolve_run(*db, args.run);
  const replay::RunData run = replay::load_run_data(*db, id);
  std::vector<std::int64_t> seqs;
  for (const auto& f : run.frames) {
    if (f.frame_seq >= range.first && f.frame_seq <= range.second) seqs.push_back(f.frame_seq);
  }
  if (seqs.empty()) {
    throw InputError(fmt::format("run {} has no frames in {} (it has {} frames)", id,
                                 args.frames.empty() ? "it" : args.frames, run.frames.size()));
  }
  core::Params params;
  try {
    params = protocol_json::params_from_json(run.meta().value("config", nlohmann::json::object()),
                                             fmt::format("run {} config", id));
  } catch (const protocol_json::ConfigError& e) {
    throw InputError(e.what());
  }
  if (core::validate(params) != proto::Status::kOk) throw InputError(fmt::format("run {}: stored configuration is invalid", id));
  std::unique_ptr<replay::StoredFrames> frames;
  try {
    frames = replay::open_stored_frames(run);
  } catch (const replay::ReplayError& e) {
    throw InputError(e.what());
  }
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  if (ec) throw InputError(args.out + ": cannot create the folder: " + ec.message());

  auto map = std::make_unique<core::DisparityMap>();
  auto ws = std::make_unique<core::StereoWorkspace>();
  auto droplet = std::make_unique<core::Droplet>();
  droplet->configure(params);
  std::size_t written = 0, differ = 0;
  nlohmann::json files = nlohmann::json::array();
  for (const std::int64_t seq : seqs) {
    const frame::StereoFrame* pair = nullptr;
    try {
      pair = &frames->frame(seq);
    } catch (const replay::ReplayError& e) {
      throw InputError(e.what());
    }
    const core::StereoStats st = core::compute_disparity(pair->left.data(), pair->right.data(), params, ws.get(), map.get());
    const store::FrameRow* fr = run.frame(seq);
    const store::ControlRow* c = run.control(seq);
    overlay::FrameView view;
    view.left = pair->left.data();
    view.map = map.get();
    view.droplet = &droplet->table();
    view.turn_direction = c != nullptr && c->turn_direction < 0 ? -1 : 1;
    // The board searched for a free gap where it reported an occupied droplet (phase avoiding is
    // an occupied frame) with texture enough.
    const bool searched = c != nullptr && c->droplet_phase == static_cast<int>(proto::DropletPhase::kAvoiding) && !c->low_texture;
    const float gap = searched ? core::find_free_gap(*map, droplet->table(), droplet->gap_threshold()) : core::kNoGap;
    if (gap != core::kNoGap) view.gap_column = gap;
    view.max_disparity_px = params.min_disparity + params.disparity_range - 1;
    for (const auto* g : run.gates_of(seq)) view.gates.push_back(gate_of(*g));
    if (const auto* d = run.door_of(seq)) view.door = gate_of(*d);
    if (pair->truth) {
      for (const auto& d : pair->truth->doors) view.truth.push_back({d.corners, d.must_detect});
    }
    const bool answered = fr != nullptr && fr->t_result_ns.has_value();
    view.header.push_back(fmt::format("run {}  frame {}  t = {:.2f} s{}", id, seq, run.time_s(seq),
                                      answered ? "" : "  (no result: lost)"));
    if (c != nullptr) {
      view.header.push_back(fmt::format("state {}  turn command {:+.3f} rad/s  droplet {:+.3f} rad/s, {} points inside",
                                        replay::flight_state_name(c->state), c->turn_rate, c->droplet_turn_rate, c->points_inside));
    }
    overlay::OverlayCounts n;
    cv::Mat img = overlay::frame_overlay(view, &n);
    // The recomputation must agree with the board (same frames, same core): say so when not.
    const bool same = !answered || (fr->matched == static_cast<int>(st.matched) &&
                                    (c == nullptr || c->points_inside == static_cast<int>(n.inside)) &&
                                    (gap == core::kNoGap ||
                                     static_cast<float>(c->droplet_turn_rate) == droplet->gap_turn_rate(gap)));
    if (!same) ++differ;
    const std::string name = fmt::format("frame_{:06d}.png", seq);
    const std::string path = (std::filesystem::path(args.out) / name).string();
    if (!cv::imwrite(path, img)) throw InputError(path + ": cannot write the PNG");
    files.push_back({{"frame_seq", seq}, {"file", path}, {"matched", st.matched}, {"inside_droplet", n.inside},
                     {"free_gap_column", view.gap_column ? nlohmann::json(*view.gap_column) : nlohmann::json(nullptr)},
                     {"board_matched", answered ? nlohmann::json(fr->matched) : nlohmann::json(nullptr)},
                     {"agrees_with_board", same}});
    ++written;
  }
  if (args.json) {
    std::cout << nlohmann::json{{"run_id", id}, {"out", args.out}, {"frames", files}, {"method", frames->method()},
                                {"disagreements", differ}}
                     .dump()
              << std::endl;
  } else {
    std::printf("%zu overlay(s) of run %lld written to %s\n  frames: %s\n", written, static_cast<long long>(id),
                args.out.c_str(), frames->method().c_str());
    if (differ > 0) {
      std::printf("  %zu frame(s) where the recomputed stereo or droplet differs from what the board reported "
                  "(another core build?)\n", differ);
    }
  }
  return differ == 0 ? 0 : 1;
}

}  // namespace stereohil::cli
