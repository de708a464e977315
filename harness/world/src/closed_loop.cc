#include "stereohil/world/closed_loop.h"

#include <cmath>
#include <numeric>
#include <stdexcept>

namespace stereohil::world {

const std::vector<ScenarioInfo>& closed_loop_scenarios() {
  static const std::vector<ScenarioInfo> v = [] {
    std::vector<ScenarioInfo> out;
    for (const BuiltinScene& b : builtin_scenes()) {
      Scene s;
      const WorldDesc d = build_world(nlohmann::json::parse(b.text), "built-in scene " + std::string(b.name), s);
      if (d.mission) out.push_back({std::string(b.name), d.description});
    }
    out.push_back({"building", "a procedural office building from the seed: rooms and corridors of real size, "
                               "furniture and dark distractors; one flight counting traversals"});
    return out;
  }();
  return v;
}

namespace {

// The scenario's world, which must have a mission.
LoadedWorld mission_world(const std::string& scenario, std::uint32_t seed) {
  if (!is_scene_file(scenario)) {
    bool known = false;
    std::string list;
    for (const auto& s : closed_loop_scenarios()) {
      known = known || s.name == scenario;
      list += (list.empty() ? "" : ", ") + s.name;
    }
    if (!known) throw std::invalid_argument("unknown closed-loop scenario '" + scenario + "' (known: " + list + " or FILE.json)");
  }
  LoadedWorld w = load_world(scenario, seed);
  if (!w.desc.mission) throw SceneFileError(w.desc.origin + ": mission: missing (a closed-loop: source flies a mission)");
  return w;
}

// The kind of object a collision was with, as AttemptRecord::object_kind names it.
std::string object_kind_name(const Scene& scene, const ObjectInfo& o) {
  switch (o.kind) {
    case ObjectKind::kWall: return "wall";
    case ObjectKind::kFloor: return "floor";
    case ObjectKind::kCeiling: return "ceiling";
    case ObjectKind::kBox: return "box";
    case ObjectKind::kFrame:
      if (o.frame >= 0 && static_cast<std::size_t>(o.frame) < scene.frames().size()) {
        return to_string(scene.frames()[static_cast<std::size_t>(o.frame)].kind);
      }
      return "frame";
  }
  return "?";
}

}  // namespace

const char* to_string(EndReason r) {
  switch (r) {
    case EndReason::kNone: return "none";
    case EndReason::kPassage: return "passage";
    case EndReason::kCollision: return "collision";
    case EndReason::kFalseDoor: return "false_door";
    case EndReason::kTimeout: return "timeout";
    case EndReason::kMissionTime: return "mission_time";
  }
  return "?";
}

const char* flight_state_name(int state) {
  switch (static_cast<proto::FlightState>(state)) {
    case proto::FlightState::kExplore: return "EXPLORE";
    case proto::FlightState::kTrackDoor: return "TRACK_DOOR";
    case proto::FlightState::kTraverse: return "TRAVERSE";
    case proto::FlightState::kOffset: return "OFFSET";
  }
  return "none";
}

Scene build_scenario_scene(const std::string& scenario, std::uint32_t seed) {
  return mission_world(scenario, seed).scene;
}

ClosedLoopWorld::ClosedLoopWorld(const std::string& scenario, std::uint32_t seed,
                                 ScenarioOptions options)
    : scenario_(scenario), seed_(seed), opt_(options) {
  LoadedWorld lw = mission_world(scenario, seed);
  scene_ = std::make_unique<Scene>(std::move(lw.scene));
  mission_ = *lw.desc.mission;
  Mission& m = mission_;
  if (opt_.attempts) m.attempts = *opt_.attempts;
  if (opt_.attempt_timeout_s) m.attempt_timeout_s = *opt_.attempt_timeout_s;
  if (opt_.start_heading_max_rad) m.start_heading_max_rad = *opt_.start_heading_max_rad;
  if (opt_.mission_time_s) m.time_limit_s = *opt_.mission_time_s;
  const double alt = kFlightAltitudeM;
  Rng rng(hash_mix(seed, 0x57A27));
  if (m.kind == Mission::Kind::kTraversals) {
    Pose p;
    const Area& r1 = m.start_room;
    p.position = {r1.x0 + rng.uniform(m.start_x_min_m, m.start_x_max_m),
                  r1.y0 + rng.uniform(m.start_y_min_fraction, m.start_y_max_fraction) * (r1.y1 - r1.y0), alt};
    const FrameObject& d1 = scene_->frames()[static_cast<std::size_t>(m.start_face)];
    p.yaw = std::atan2(d1.base.y - p.position.y, d1.base.x - p.position.x) +
            rng.uniform(-m.start_heading_jitter_rad, m.start_heading_jitter_rad);
    starts_.push_back(p);
  } else {
    if (m.attempts < 1) throw std::invalid_argument("ClosedLoopWorld: attempts must be >= 1");
    multi_attempt_ = true;
    const FrameObject& g = scene_->frames()[static_cast<std::size_t>(m.gate)];
    const int n = m.attempts;
    // Stratified lateral offsets in a seeded order: every seed covers the whole spread.
    std::vector<int> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    for (int i = n - 1; i > 0; --i) {
      const int j = static_cast<int>(rng.next() % static_cast<std::uint64_t>(i + 1));
      std::swap(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(j)]);
    }
    const Vec3 centre = g.base + Vec3{0, 0, alt};
    for (int i = 0; i < n; ++i) {
      const double lat = m.start_lateral_max_m *
                         (-1.0 + 2.0 * (order[static_cast<std::size_t>(i)] + rng.uniform()) / n);
      const double d = rng.uniform(m.start_distance_min_m, m.start_distance_max_m);
      Pose p;
      p.position = g.base + d * g.normal + lat * g.lateral;
      p.position.z = alt;
      const Vec3 to = centre - p.position;
      p.yaw = std::atan2(to.y, to.x) + rng.uniform(-m.start_heading_max_rad, m.start_heading_max_rad);
      starts_.push_back(p);
    }
  }
  renderer_ = std::make_unique<Renderer>(*scene_, CameraModel{}, opt_.render, seed);
  vehicle_ = std::make_unique<Vehicle>(opt_.vehicle, starts_[0], seed);
  out_.scenario = scenario_;
  out_.seed = seed_;
  begin_attempt(0);
}

ClosedLoopWorld::~ClosedLoopWorld() = default;

int ClosedLoopWorld::room_of(Vec3 p) const {
  for (std::size_t i = 0; i < mission_.areas.size(); ++i) {
    if (mission_.areas[i].contains(p.x, p.y)) return static_cast<int>(i) + 1;
  }
  return 0;
}

void ClosedLoopWorld::begin_attempt(int index) {
  attempt_ = index;
  vehicle_->reset(starts_[static_cast<std::size_t>(index)]);
  held_ = true;
  attempt_start_ = true;
  hold_s_ = 0;
  flight_s_ = 0;
  pending_passage_ = -1;
  moving_ = false;
  rec_ = {};
  rec_.index = index;
  rec_.first_frame = frame_;
  rec_.start = vehicle_->pose();
  ++out_.attempts;
  last_room_ = multi_attempt_ ? 0 : room_of(vehicle_->state().position);
}

void ClosedLoopWorld::end_attempt(EndReason reason, const std::string& object, const std::string& object_kind) {
  rec_.reason = reason;
  rec_.end = vehicle_->pose();
  rec_.flight_time_s = flight_s_;
  rec_.object = object;
  rec_.object_kind = object_kind;
  out_.flight_time_s += flight_s_;
  switch (reason) {
    case EndReason::kPassage: ++out_.passages; ++rec_.passages; break;
    case EndReason::kCollision: ++out_.collisions; break;
    case EndReason::kFalseDoor: ++out_.false_doors; break;
    case EndReason::kTimeout:
    case EndReason::kMissionTime: ++out_.timeouts; break;
    case EndReason::kNone: break;
  }
  out_.end_reason = reason;
  out_.attempt_log.push_back(rec_);
  if (multi_attempt_ && attempt_ + 1 < mission_.attempts) {
    begin_attempt(attempt_ + 1);
  } else {
    done_ = true;
  }
}

const ClosedLoopFrame& ClosedLoopWorld::render() {
  if (done_) throw std::logic_error("ClosedLoopWorld::render: the mission is over");
  if (!rendered_) {
    current_.index = frame_;
    current_.t_s = t_;
    current_.attempt = attempt_;
    current_.attempt_start = attempt_start_;
    current_.reset_board = attempt_start_ && attempt_ > 0;
    current_.held = held_;
    current_.imu_heading_rad = vehicle_->imu_heading();
    const Pose reference = vehicle_->motion_reference();
    current_.frame = renderer_->render_frame(vehicle_->pose(), frame_, moving_ ? &reference : nullptr);
    rendered_ = true;
  }
  return current_;
}

void ClosedLoopWorld::apply(const proto::Result& result) { step(&result); }
void ClosedLoopWorld::apply_lost() { step(nullptr); }

void ClosedLoopWorld::step(const proto::Result* r) {
  if (done_) throw std::logic_error("ClosedLoopWorld::apply: the mission is over");
  const VehicleState& vs = vehicle_->state();
  TrajectoryPoint tp;
  tp.frame = frame_;
  tp.t_s = t_;
  tp.position = vs.position;
  tp.yaw = vs.yaw;
  tp.attempt = attempt_;
  tp.held = held_;
  tp.state = r ? static_cast<int>(r->control.state) : -1;
  if (!r) ++out_.lost_results;
  if (r) rec_.board_state = flight_state_name(static_cast<int>(r->control.state));  // rec_ is new each attempt
  rec_.last_frame = frame_;
  attempt_start_ = false;
  rendered_ = false;
  ++frame_;
  ++out_.frames;
  const double dt = opt_.vehicle.frame_period_s;
  t_ += dt;

  if (held_) {
    bool release = hold_s_ + dt >= opt_.max_hold_s;
    if (r) {
      const auto s = r->control.state;
      release = release || s == proto::FlightState::kExplore || s == proto::FlightState::kTrackDoor;
    }
    hold_s_ += dt;
    if (!release) {
      trajectory_.push_back(tp);
      return;
    }
    held_ = false;
  }
  if (r) vehicle_->command(r->control.turn_rate_rps);
  tp.command_rps = vehicle_->state().command_rps;
  trajectory_.push_back(tp);

  const Vec3 a = vehicle_->state().position;
  vehicle_->step();
  moving_ = true;
  flight_s_ += dt;
  const Vec3 b = vehicle_->state().position;

  if (const auto c = door_crossing(*scene_, a, b)) {
    if (multi_attempt_) {
      pending_passage_ = c->frame;  // confirmed once clear of the frame without touching it
    } else {
      ++out_.passages;
      ++rec_.passages;
    }
  }
  if (const auto c = collision(*scene_, b, opt_.vehicle.radius_m)) {
    const FrameObject* f = frame_at(*scene_, c->point);
    if (f && !f->is_door()) {
      end_attempt(EndReason::kFalseDoor, f->name, to_string(f->kind));
    } else if (c->object >= 0) {
      const ObjectInfo& hit = scene_->objects()[static_cast<std::size_t>(c->object)];
      end_attempt(EndReason::kCollision, hit.name, object_kind_name(*scene_, hit));
    } else {
      end_attempt(EndReason::kCollision, std::string(), std::string());
    }
    return;
  }
  if (pending_passage_ >= 0) {
    const FrameObject& f = scene_->frames()[static_cast<std::size_t>(pending_passage_)];
    if (std::fabs(dot(b - f.base, f.normal)) > opt_.vehicle.radius_m + f.bar) {
      end_attempt(EndReason::kPassage, f.name, to_string(f.kind));
      return;
    }
  }
  if (!multi_attempt_) {
    const int room = room_of(b);
    if (room != 0 && last_room_ != 0 && room != last_room_) {
      ++out_.traversals;
      ++rec_.traversals;
    }
    if (room != 0) last_room_ = room;
  }
  if (multi_attempt_ && flight_s_ >= mission_.attempt_timeout_s) {
    end_attempt(EndReason::kTimeout, "", "");
  } else if (!multi_attempt_ && flight_s_ >= mission_.time_limit_s) {
    end_attempt(EndReason::kMissionTime, "", "");
  }
}

MissionOutcome ClosedLoopWorld::outcome() const {
  MissionOutcome o = out_;
  o.done = done_;
  o.time_s = t_;
  if (!done_) o.flight_time_s += flight_s_;
  if (multi_attempt_) o.traversals = o.passages;
  return o;
}

}  // namespace stereohil::world
