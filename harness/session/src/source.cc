#include "stereohil/session/source.h"

#include <cmath>
#include <limits>

#include "stereohil/recording/recording.h"
#include "stereohil/session/accuracy.h"
#include "stereohil/world/closed_loop.h"
#include "stereohil/world/json.h"
#include "stereohil/world/scenes.h"

namespace stereohil::session {
namespace {

nlohmann::json doors_json(const std::vector<TruthDoor>& doors) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& d : doors) list.push_back({{"corners", d.corners}, {"in_view", d.must_detect}});
  return list;
}

class RecordingSource final : public FrameSource {
 public:
  RecordingSource(std::string spec, const std::string& dir) : spec_(std::move(spec)) {
    auto rec = recording::Recording::open(dir);
    const auto& m = rec.manifest();
    if (m.width != 128 || m.height != 96) {
      // The board's stereo mode takes exactly this size; resampling would hide a wrong recording.
      throw SourceError((m.dir / "manifest.json").string() + ": " + std::to_string(m.width) + "x" +
                        std::to_string(m.height) + " frames, the board takes 128x96");
    }
    hash_ = rec.content_hash();
    rate_ = rec.manifest().rate_hz;
    frames_.reserve(rec.size());
    for (std::size_t i = 0; i < rec.size(); ++i) {
      recording::StereoFrame f = rec.load(i);
      SourceFrame s;
      s.left = std::move(f.left);
      s.right = std::move(f.right);
      s.t_ns = f.t_ns;
      std::vector<TruthDoor> doors;
      if (f.truth) {
        has_door_truth_ = true;
        for (const auto& d : f.truth->doors) {
          TruthDoor t;
          t.must_detect = d.in_view;
          double mean_x = 0;
          for (std::size_t c = 0; c < 4; ++c) {
            t.corners[c] = {d.corners[c][0], d.corners[c][1]};
            mean_x += d.corners[c][0] / 4.0;
          }
          t.bearing_rad = bearing_of(mean_x);
          doors.push_back(t);
        }
        s.truth = {{"doors", doors_json(doors)}};
        s.truth_disparity = rec.load_truth_disparity(i);
      }
      truth_.push_back(std::move(doors));
      frames_.push_back(std::move(s));
    }
  }
  std::string spec() const override { return spec_; }
  std::string content_hash() const override { return hash_; }
  double native_rate_hz() const override { return rate_; }
  std::size_t size() const override { return frames_.size(); }
  const SourceFrame& frame(std::size_t i) override { return frames_.at(i % frames_.size()); }
  void on_result(std::size_t i, const proto::Result* result) override {
    if (has_door_truth_) accuracy_.add(truth_[i % truth_.size()], result);
  }
  nlohmann::json evaluation() const override {
    if (!has_door_truth_) return nullptr;
    return {{"door_detection", accuracy_.to_json()}};
  }

 private:
  std::string spec_;
  std::string hash_;
  double rate_ = 0;
  bool has_door_truth_ = false;
  std::vector<SourceFrame> frames_;
  std::vector<std::vector<TruthDoor>> truth_;
  DoorAccuracy accuracy_;
};

// Truth doors the core should find: open doors and gates, in view and mostly unoccluded.
std::vector<TruthDoor> true_doors(const world::Truth& truth) {
  std::vector<TruthDoor> doors;
  for (const auto& f : truth.frames) {
    if (f.kind != world::FrameKind::kOpenDoor && f.kind != world::FrameKind::kGate) continue;
    if (!f.in_front || f.visible < 0.3) continue;
    TruthDoor t;
    t.corners = f.corners;
    t.bearing_rad = f.bearing_rad;
    t.must_detect = f.in_view && f.visible >= 0.5;
    doors.push_back(t);
  }
  return doors;
}

nlohmann::json world_truth_json(const world::Truth& truth, const std::vector<TruthDoor>& doors) {
  nlohmann::json objects = nlohmann::json::array();
  for (const auto& f : truth.frames) {
    if (!f.in_front) continue;
    objects.push_back({{"name", f.name},
                       {"kind", world::to_string(f.kind)},
                       {"corners", f.corners},
                       {"in_view", f.in_view},
                       {"visible", f.visible},
                       {"distance_m", f.distance_m}});
  }
  const double obstacle = truth.obstacle_distance_m;
  return {{"doors", doors_json(doors)},
          {"objects", objects},
          {"pose", {{"x", truth.pose.position.x}, {"y", truth.pose.position.y}, {"z", truth.pose.position.z},
                    {"yaw", truth.pose.yaw}}},
          {"obstacle_distance_m", std::isfinite(obstacle) ? nlohmann::json(obstacle) : nlohmann::json(nullptr)}};
}

void copy_images(const world::StereoFrame& in, SourceFrame& out) {
  out.left = in.left;
  out.right = in.right;
}

class SyntheticSource final : public FrameSource {
 public:
  // Rendered in full before the run, like a recording is loaded: rendering on the I/O thread
  // would show up as link time.
  SyntheticSource(std::string spec, const world::WorldSpec& w) : spec_(std::move(spec)), name_(w.name), seed_(w.seed) {
    world::SyntheticSequence sequence(w.name, w.seed);
    rate_ = sequence.rate_hz();
    for (std::size_t k = 0; k < sequence.size(); ++k) {
      world::StereoFrame f = sequence.frame(k);
      SourceFrame s;
      copy_images(f, s);
      s.t_ns = static_cast<std::int64_t>(std::llround(sequence.time_s(k) * 1e9));
      doors_.push_back(true_doors(f.truth));
      s.truth = world_truth_json(f.truth, doors_.back());
      s.truth_disparity = world::disparity_to_kitti(f.truth.disparity);
      frames_.push_back(std::move(s));
    }
  }
  std::string spec() const override { return spec_; }
  // Rendered from code: the name and seed fix the content for a given build.
  std::string content_hash() const override { return "synthetic:" + name_ + ",seed=" + std::to_string(seed_); }
  double native_rate_hz() const override { return rate_; }
  std::size_t size() const override { return frames_.size(); }
  const SourceFrame& frame(std::size_t i) override { return frames_.at(i % frames_.size()); }
  void on_result(std::size_t i, const proto::Result* result) override {
    accuracy_.add(doors_.at(i % doors_.size()), result);
  }
  nlohmann::json evaluation() const override { return {{"door_detection", accuracy_.to_json()}}; }

 private:
  std::string spec_, name_;
  std::uint32_t seed_ = 0;
  double rate_ = 0;
  std::vector<SourceFrame> frames_;
  std::vector<std::vector<TruthDoor>> doors_;
  DoorAccuracy accuracy_;
};

class ClosedLoopSource final : public FrameSource {
 public:
  ClosedLoopSource(std::string spec, const world::WorldSpec& w) : spec_(std::move(spec)), world_(w.name, w.seed) {}
  std::string spec() const override { return spec_; }
  std::string content_hash() const override { return "closed-loop:" + world_.scenario() + ",seed=" + std::to_string(world_.seed()); }
  double native_rate_hz() const override { return world::kFrameRateHz; }
  std::size_t size() const override { return 0; }
  bool closed_loop() const override { return true; }
  bool finished() const override { return world_.done(); }
  const SourceFrame& frame(std::size_t i) override {
    if (cached_index_ != i) {
      const world::ClosedLoopFrame& f = world_.render();
      copy_images(f.frame, current_);
      current_.t_ns = static_cast<std::int64_t>(std::llround(f.t_s * 1e9));
      current_doors_ = true_doors(f.frame.truth);
      current_.truth = world_truth_json(f.frame.truth, current_doors_);
      current_.truth["attempt"] = f.attempt;
      current_.truth["held"] = f.held;
      current_.reset_board = f.reset_board;
      current_.truth_disparity = world::disparity_to_kitti(f.frame.truth.disparity);
      cached_index_ = i;
    }
    return current_;
  }
  void on_result(std::size_t i, const proto::Result* result) override {
    (void)i;
    accuracy_.add(current_doors_, result);
    if (result != nullptr) {
      world_.apply(*result);
    } else {
      world_.apply_lost();
    }
  }
  nlohmann::json evaluation() const override {
    return {{"mission", world::outcome_to_json(world_.outcome())}, {"door_detection", accuracy_.to_json()}};
  }
  std::vector<TrajectorySample> trajectory() const override {
    std::vector<TrajectorySample> out;
    for (const auto& p : world_.trajectory()) {
      out.push_back({p.frame, p.t_s, p.position.x, p.position.y, p.position.z, p.yaw, p.attempt, p.held, p.state,
                     p.command_rps});
    }
    return out;
  }

 private:
  std::string spec_;
  world::ClosedLoopWorld world_;
  SourceFrame current_;
  std::vector<TruthDoor> current_doors_;
  std::size_t cached_index_ = std::numeric_limits<std::size_t>::max();
  DoorAccuracy accuracy_;
};

}  // namespace

std::unique_ptr<FrameSource> open_source(const std::string& spec) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "recording") {
    if (arg.empty()) throw SourceError("--source recording:DIR: no directory given");
    try {
      return std::make_unique<RecordingSource>(spec, arg);
    } catch (const recording::RecordingError& e) {
      throw SourceError(e.what());
    }
  }
  if (kind == "synthetic" || kind == "closed-loop") {
    world::WorldSpec w;
    try {
      w = world::parse_world_spec(spec);
    } catch (const std::invalid_argument& e) {
      throw SourceError(std::string("--source ") + spec + ": " + e.what());
    }
    if (kind == "synthetic") return std::make_unique<SyntheticSource>(spec, w);
    return std::make_unique<ClosedLoopSource>(spec, w);
  }
  throw SourceError("--source " + spec + ": unknown source kind '" + kind +
                    "' (expected recording:DIR, synthetic:SCENE[,seed=N] or closed-loop:SCENARIO[,seed=N])");
}

}  // namespace stereohil::session
