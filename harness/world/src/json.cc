#include "stereohil/world/json.h"

#include <cmath>
#include <stdexcept>


namespace stereohil::world {
namespace {

using nlohmann::json;

json pose_json(const Pose& p) {
  return {{"x", p.position.x}, {"y", p.position.y}, {"z", p.position.z},
          {"yaw", p.yaw},      {"pitch", p.pitch},  {"roll", p.roll}};
}

Pose pose_from(const json& j) {
  Pose p;
  p.position = {j.at("x").get<double>(), j.at("y").get<double>(), j.at("z").get<double>()};
  p.yaw = j.at("yaw").get<double>();
  p.pitch = j.value("pitch", 0.0);
  p.roll = j.value("roll", 0.0);
  return p;
}

json frame_json(const ObjectTruth& f) {
  json corners = json::array();
  for (const auto& c : f.corners) corners.push_back({c[0], c[1]});
  return {{"corners", corners},         {"in_view", f.in_view},
          {"name", f.name},             {"kind", to_string(f.kind)},
          {"visible", f.visible},       {"distance_m", f.distance_m},
          {"cx", f.cx},                 {"cy", f.cy},
          {"half_width", f.half_width}, {"half_height", f.half_height},
          {"bearing_rad", f.bearing_rad}, {"elevation_rad", f.elevation_rad},
          {"width_rad", f.width_rad},   {"height_rad", f.height_rad}};
}

EndReason reason_from(const std::string& s) {
  for (EndReason r : {EndReason::kNone, EndReason::kPassage, EndReason::kCollision,
                      EndReason::kFalseDoor, EndReason::kTimeout, EndReason::kMissionTime}) {
    if (s == to_string(r)) return r;
  }
  throw std::invalid_argument("unknown end reason '" + s + "'");
}

}  // namespace

json truth_to_json(const Truth& t) {
  json doors = json::array(), distractors = json::array();
  for (const ObjectTruth& f : t.frames) {
    if (!f.in_front) continue;
    const bool door = f.kind == FrameKind::kOpenDoor || f.kind == FrameKind::kGate;
    (door ? doors : distractors).push_back(frame_json(f));
  }
  json j = {{"doors", doors}, {"distractors", distractors}, {"pose", pose_json(t.pose)}};
  j["obstacle_distance_m"] = std::isfinite(t.obstacle_distance_m) ? json(t.obstacle_distance_m) : json(nullptr);
  return j;
}

json outcome_to_json(const MissionOutcome& o) {
  json log = json::array();
  for (const AttemptRecord& a : o.attempt_log) {
    log.push_back({{"index", a.index},
                   {"reason", to_string(a.reason)},
                   {"first_frame", a.first_frame},
                   {"last_frame", a.last_frame},
                   {"flight_time_s", a.flight_time_s},
                   {"object", a.object},
                   {"object_kind", a.object_kind},
                   {"board_state", a.board_state},
                   {"passages", a.passages},
                   {"traversals", a.traversals},
                   {"start", pose_json(a.start)},
                   {"end", pose_json(a.end)}});
  }
  return {{"scenario", o.scenario},
          {"seed", o.seed},
          {"done", o.done},
          {"attempts", o.attempts},
          {"passages", o.passages},
          {"collisions", o.collisions},
          {"false_doors", o.false_doors},
          {"timeouts", o.timeouts},
          {"traversals", o.traversals},
          {"time_s", o.time_s},
          {"flight_time_s", o.flight_time_s},
          {"frames", o.frames},
          {"lost_results", o.lost_results},
          {"end_reason", to_string(o.end_reason)},
          {"attempt_log", log}};
}

MissionOutcome outcome_from_json(const json& j) {
  MissionOutcome o;
  o.scenario = j.at("scenario").get<std::string>();
  o.seed = j.at("seed").get<std::uint32_t>();
  o.done = j.at("done").get<bool>();
  o.attempts = j.at("attempts").get<int>();
  o.passages = j.at("passages").get<int>();
  o.collisions = j.at("collisions").get<int>();
  o.false_doors = j.at("false_doors").get<int>();
  o.timeouts = j.at("timeouts").get<int>();
  o.traversals = j.at("traversals").get<int>();
  o.time_s = j.at("time_s").get<double>();
  o.flight_time_s = j.at("flight_time_s").get<double>();
  o.frames = j.at("frames").get<std::size_t>();
  o.lost_results = j.at("lost_results").get<std::size_t>();
  o.end_reason = reason_from(j.at("end_reason").get<std::string>());
  for (const json& a : j.at("attempt_log")) {
    AttemptRecord r;
    r.index = a.at("index").get<int>();
    r.reason = reason_from(a.at("reason").get<std::string>());
    r.first_frame = a.at("first_frame").get<std::size_t>();
    r.last_frame = a.at("last_frame").get<std::size_t>();
    r.flight_time_s = a.at("flight_time_s").get<double>();
    r.object = a.at("object").get<std::string>();
    // Runs stored before these two fields existed read back without them.
    r.object_kind = a.value("object_kind", "");
    r.board_state = a.value("board_state", "");
    r.passages = a.at("passages").get<int>();
    r.traversals = a.at("traversals").get<int>();
    r.start = pose_from(a.at("start"));
    r.end = pose_from(a.at("end"));
    o.attempt_log.push_back(r);
  }
  return o;
}

json trajectory_to_json(const Trajectory& tr) {
  json f = json::array(), t = json::array(), x = json::array(), y = json::array(), z = json::array(),
       yaw = json::array(), at = json::array(), held = json::array(), st = json::array(),
       cmd = json::array();
  for (const TrajectoryPoint& p : tr) {
    f.push_back(p.frame);
    t.push_back(p.t_s);
    x.push_back(p.position.x);
    y.push_back(p.position.y);
    z.push_back(p.position.z);
    yaw.push_back(p.yaw);
    at.push_back(p.attempt);
    held.push_back(p.held ? 1 : 0);
    st.push_back(p.state);
    cmd.push_back(p.command_rps);
  }
  return {{"frame", f}, {"t_s", t},     {"x", x},       {"y", y},     {"z", z},
          {"yaw", yaw}, {"attempt", at}, {"held", held}, {"state", st}, {"command_rps", cmd}};
}

Trajectory trajectory_from_json(const json& j) {
  static const char* kCols[] = {"frame", "t_s", "x", "y", "z", "yaw", "attempt", "held", "state", "command_rps"};
  const std::size_t n = j.at("frame").size();
  for (const char* c : kCols) {
    if (!j.at(c).is_array() || j.at(c).size() != n) {
      throw std::invalid_argument(std::string("trajectory: column '") + c + "' is missing or ragged");
    }
  }
  Trajectory tr(n);
  for (std::size_t i = 0; i < n; ++i) {
    TrajectoryPoint& p = tr[i];
    p.frame = j["frame"][i].get<std::size_t>();
    p.t_s = j["t_s"][i].get<double>();
    p.position = {j["x"][i].get<double>(), j["y"][i].get<double>(), j["z"][i].get<double>()};
    p.yaw = j["yaw"][i].get<double>();
    p.attempt = j["attempt"][i].get<int>();
    p.held = j["held"][i].get<int>() != 0;
    p.state = j["state"][i].get<int>();
    p.command_rps = j["command_rps"][i].get<double>();
  }
  return tr;
}

}  // namespace stereohil::world
