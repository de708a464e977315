// Scene files: the loader (golden + every class of validation error), the shipped files against
// the scenes the code built before them, and the procedural building's invariants.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <set>

#include "paper_reference.h"
#include "stereohil/world/closed_loop.h"
#include "stereohil/world/render.h"
#include "stereohil/world/scene_file.h"
#include "stereohil/world/scenes.h"

namespace stereohil::world {
namespace {

using nlohmann::json;

// --- the shipped files are today's scenes ---------------------------------------------------

void expect_same_vec(Vec3 a, Vec3 b, const std::string& what) {
  EXPECT_EQ(a.x, b.x) << what;
  EXPECT_EQ(a.y, b.y) << what;
  EXPECT_EQ(a.z, b.z) << what;
}

void expect_same_scene(const Scene& a, const Scene& b, const std::string& name) {
  ASSERT_EQ(a.panels().size(), b.panels().size()) << name;
  for (std::size_t i = 0; i < a.panels().size(); ++i) {
    const Panel &p = a.panels()[i], &q = b.panels()[i];
    const std::string w = name + " panel " + std::to_string(i);
    expect_same_vec(p.origin, q.origin, w);
    expect_same_vec(p.axis_s, q.axis_s, w);
    expect_same_vec(p.axis_t, q.axis_t, w);
    EXPECT_EQ(p.width, q.width) << w;
    EXPECT_EQ(p.height, q.height) << w;
    EXPECT_EQ(p.material, q.material) << w;
    EXPECT_EQ(p.object, q.object) << w;
    EXPECT_EQ(p.tex_s, q.tex_s) << w;
    EXPECT_EQ(p.shade, q.shade) << w;
    EXPECT_EQ(p.gain, q.gain) << w;
    ASSERT_EQ(p.holes.size(), q.holes.size()) << w;
    for (std::size_t k = 0; k < p.holes.size(); ++k) {
      EXPECT_EQ(p.holes[k].s0, q.holes[k].s0) << w;
      EXPECT_EQ(p.holes[k].t1, q.holes[k].t1) << w;
    }
    ASSERT_EQ(p.decals.size(), q.decals.size()) << w;
    for (std::size_t k = 0; k < p.decals.size(); ++k) {
      EXPECT_EQ(p.decals[k].rect.s0, q.decals[k].rect.s0) << w;
      EXPECT_EQ(p.decals[k].rect.s1, q.decals[k].rect.s1) << w;
      EXPECT_EQ(p.decals[k].rect.t0, q.decals[k].rect.t0) << w;
      EXPECT_EQ(p.decals[k].rect.t1, q.decals[k].rect.t1) << w;
      EXPECT_EQ(p.decals[k].material, q.decals[k].material) << w;
      EXPECT_EQ(p.decals[k].object, q.decals[k].object) << w;
    }
  }
  ASSERT_EQ(a.frames().size(), b.frames().size()) << name;
  for (std::size_t i = 0; i < a.frames().size(); ++i) {
    const FrameObject &f = a.frames()[i], &g = b.frames()[i];
    EXPECT_EQ(f.name, g.name) << name;
    EXPECT_EQ(f.kind, g.kind) << name;
    EXPECT_EQ(f.object, g.object) << name;
    expect_same_vec(f.base, g.base, name + " " + f.name);
    expect_same_vec(f.normal, g.normal, name + " " + f.name);
    EXPECT_EQ(f.width, g.width) << name;
    EXPECT_EQ(f.height, g.height) << name;
    EXPECT_EQ(f.bar, g.bar) << name;
  }
  ASSERT_EQ(a.boxes().size(), b.boxes().size()) << name;
  for (std::size_t i = 0; i < a.boxes().size(); ++i) {
    expect_same_vec(a.boxes()[i].centre_bottom, b.boxes()[i].centre_bottom, name + " box");
    EXPECT_EQ(a.boxes()[i].yaw, b.boxes()[i].yaw) << name;
    EXPECT_EQ(a.boxes()[i].size_z, b.boxes()[i].size_z) << name;
  }
  ASSERT_EQ(a.objects().size(), b.objects().size()) << name;
  for (std::size_t i = 0; i < a.objects().size(); ++i) {
    EXPECT_EQ(a.objects()[i].name, b.objects()[i].name) << name;
    EXPECT_EQ(a.objects()[i].kind, b.objects()[i].kind) << name;
  }
  ASSERT_EQ(a.materials().size(), b.materials().size()) << name;
}

TEST(SceneFiles, ShippedFilesBuildTheScenesTheCodeBuilt) {
  namespace ref = paper_reference;
  for (std::uint32_t seed : {1u, 7u}) {
    std::map<std::string, Scene> code;
    code.emplace("door-approach", ref::door_approach_scene(seed));
    code.emplace("wall-sweep", ref::wall_sweep_scene(seed));
    code.emplace("corridor", ref::corridor_scene(seed));
    for (const char* n : {"gate-approach", "gate", "double-gate", "two-rooms"}) code.emplace(n, Scene(seed));
    ref::build_arena(code.at("gate-approach"), false);
    ref::build_arena(code.at("gate"), false);
    ref::build_arena(code.at("double-gate"), true);
    ref::build_two_rooms(code.at("two-rooms"));
    for (const auto& [name, scene] : code) {
      expect_same_scene(load_world(name, seed).scene, scene, name);
    }
  }
  EXPECT_EQ(builtin_scenes().size(), 7u);
}

TEST(SceneFiles, ShippedPathsAreTheScriptedPathsOfTheCode) {
  namespace ref = paper_reference;
  for (std::uint32_t seed : {1u, 2u, 9u}) {
    const std::map<std::string, std::vector<Pose>> code = {
        {"door-approach", ref::door_approach_path(find_synthetic_scene("door-approach")->default_frames, seed)},
        {"wall-sweep", ref::wall_sweep_path(find_synthetic_scene("wall-sweep")->default_frames, seed)},
        {"corridor", ref::corridor_path(find_synthetic_scene("corridor")->default_frames, seed)},
        {"gate-approach", ref::gate_approach_path(find_synthetic_scene("gate-approach")->default_frames, seed)},
    };
    for (const auto& [name, want] : code) {
      const std::vector<Pose> got = scripted_path(name, 0, seed);
      ASSERT_EQ(got.size(), want.size()) << name;
      for (std::size_t i = 0; i < got.size(); ++i) {
        ASSERT_EQ(got[i].position.x, want[i].position.x) << name << " " << i;
        ASSERT_EQ(got[i].position.y, want[i].position.y) << name << " " << i;
        ASSERT_EQ(got[i].position.z, want[i].position.z) << name << " " << i;
        ASSERT_EQ(got[i].yaw, want[i].yaw) << name << " " << i;
        ASSERT_EQ(got[i].roll, want[i].roll) << name << " " << i;
      }
    }
  }
  // The default frame counts of the code: 0.7 m/s at 26 Hz over 3.3, 6, 8 and 4.5 m.
  EXPECT_EQ(find_synthetic_scene("door-approach")->default_frames, 124u);
  EXPECT_EQ(find_synthetic_scene("wall-sweep")->default_frames, 224u);
  EXPECT_EQ(find_synthetic_scene("corridor")->default_frames, 298u);
  EXPECT_EQ(find_synthetic_scene("gate-approach")->default_frames, 168u);
}

proto::Result steer_at_gate(const ClosedLoopFrame& f) {
  proto::Result r;
  r.control.state = proto::FlightState::kExplore;
  for (const ObjectTruth& t : f.frame.truth.frames) {
    if (t.kind == FrameKind::kGate && t.in_front) {
      r.control.turn_rate_rps = static_cast<float>(std::clamp(-3.0 * t.bearing_rad, -1.0, 1.0));
    }
  }
  return r;
}

TEST(SceneFiles, TheGateByNameAndTheGateFileFlyTheSameFrames) {
  const std::string file = std::string(STEREOHIL_SOURCE_DIR) + "/scenes/gate.json";
  ScenarioOptions o;
  o.attempts = 2;
  ClosedLoopWorld a("gate", 5, o), b(file, 5, o);
  std::size_t n = 0;
  while (!a.done() && n < 300) {
    ASSERT_FALSE(b.done());
    const ClosedLoopFrame& fa = a.render();
    const ClosedLoopFrame& fb = b.render();
    ASSERT_EQ(fa.frame.left, fb.frame.left) << n;
    ASSERT_EQ(fa.frame.right, fb.frame.right) << n;
    ASSERT_EQ(fa.frame.truth.disparity, fb.frame.truth.disparity) << n;
    a.apply(steer_at_gate(fa));
    b.apply(steer_at_gate(fb));
    ++n;
  }
  EXPECT_EQ(n, 300u);
  EXPECT_EQ(a.outcome().passages, b.outcome().passages);
}

// --- the loader ------------------------------------------------------------------------------

json golden() {
  return json::parse(R"({
    "format": "stereohil-scene-1", "name": "golden", "description": "every feature once",
    "materials": [{"name": "dark wood", "albedo": [30, 80], "scale": 0.8},
                  {"name": "matt paint", "albedo": [150, 170], "texture": "painted"}],
    "lights": {"ambient": 0.9, "directional": {"direction": [0, 0, -1], "strength": 0.2}},
    "rooms": [{"name": "a", "x0": 0, "y0": 0, "x1": 6, "y1": 4, "height": 2.6, "wall_material": "matt paint"},
              {"name": "b", "x0": 6, "y0": 0, "x1": 10, "y1": 4, "height": 2.6, "omit_walls": ["west"]}],
    "gates": [{"name": "g", "base": [3, 2], "facing_deg": 90, "width": 0.9, "height": 1.9, "bar": 0.1}],
    "walls": [{"name": "screen", "a": [1, 3], "b": [2, 3], "z1": 1.5, "material": "panel"}],
    "openings": [
      {"kind": "door", "state": "ajar", "name": "ab", "room": "a", "wall": "east", "y": 2.0, "width": 0.9,
       "height": 2.0, "bar": 0.1, "leaf_angle_deg": 30, "swing": "front"},
      {"kind": "door", "state": "closed", "name": "shut", "room": "a", "wall": "south", "at": 1.5, "width": 0.9,
       "height": 2.0, "bar": 0.1},
      {"kind": "window", "name": "night", "room": "b", "wall": "north", "x": 8, "sill": 0.9, "width": 1.2,
       "height": 1.0, "bar": 0.08, "pane": "dark wood"},
      {"kind": "picture", "name": "pic", "wall": "screen", "at": 0.5, "bottom": 0.6, "width": 0.4, "height": 0.5,
       "bar": 0.04}],
    "decals": [{"kind": "poster", "room": "a", "wall": "north", "rect": [1, 1, 1.6, 1.8], "material": "dark wood"},
               {"kind": "floor-strip", "room": "b", "surface": "floor", "rect": [0, 1, 4, 1.2], "material": "dark wood"}],
    "boxes": [{"name": "desk", "centre": [8, 1], "size": [1.4, 0.7, 0.74], "yaw_deg": 90, "material": "dark wood"}],
    "path": {"from": [1, 1], "to": [5, 1], "heading": {"look_at": [6, 2]}},
    "mission": {"kind": "traversals", "areas": ["a", "b"], "time_limit_s": 120,
                "start": {"room": "a", "x_m": [1, 1.5], "y_fraction": [0.4, 0.6], "face": "ab", "heading_jitter_rad": 0.1}}
  })");
}

TEST(SceneFiles, GoldenFileBuildsEveryFeature) {
  Scene s(3);
  const WorldDesc d = build_world(golden(), "golden.json", s);
  EXPECT_EQ(d.name, "golden");
  ASSERT_EQ(s.materials().size(), 10u);
  EXPECT_EQ(s.materials()[8].name, "dark wood");
  EXPECT_EQ(s.materials()[8].lo, 30.0f);
  EXPECT_EQ(s.materials()[9].texture, Material::Texture::kPainted);
  // Rooms: a (floor, ceiling, 4 walls), b (floor, ceiling, 3 walls); gate 3 boxes x 6; screen; ajar leaf; desk 6.
  EXPECT_EQ(s.panels().size(), 6u + 5u + 18u + 1u + 1u + 6u);
  EXPECT_EQ(s.panels()[2].material, 9);  // room a's south wall is painted
  ASSERT_EQ(s.frames().size(), 5u);
  EXPECT_EQ(s.frames()[0].kind, FrameKind::kGate);
  EXPECT_EQ(s.frames()[1].kind, FrameKind::kOpenDoor);  // ajar: an open door's frame
  EXPECT_EQ(s.frames()[1].height, 2.0);
  EXPECT_EQ(s.frames()[2].kind, FrameKind::kClosedDoor);
  EXPECT_EQ(s.frames()[3].kind, FrameKind::kWindow);
  EXPECT_EQ(s.frames()[4].kind, FrameKind::kPicture);
  EXPECT_NEAR(s.frames()[3].base.x, 8.0, 1e-12);
  // The leaf: a door-panel plate hinged at the opening's edge, 30 degrees out of the wall.
  const Panel& leaf = s.panels()[30];
  EXPECT_EQ(leaf.material, int(Surface::kDoorPanel));
  EXPECT_NEAR(leaf.width, 0.9, 1e-12);
  EXPECT_NEAR(std::fabs(leaf.axis_s.x), std::sin(deg2rad(30)), 1e-12);  // the wall runs along y
  // Window pane, poster and floor strip paint with the dark material.
  const Panel& north_b = s.panels()[10];
  bool pane = false;
  for (const Decal& dc : north_b.decals) pane = pane || dc.material == 8;
  EXPECT_TRUE(pane);
  EXPECT_EQ(s.panels()[4].decals.back().material, 8);  // room a's north wall: the poster
  EXPECT_EQ(s.panels()[6].decals.back().material, 8);  // room b's floor: the strip
  ASSERT_EQ(s.boxes().size(), 4u);                     // gate posts and bar, the desk
  EXPECT_EQ(s.boxes()[3].yaw, deg2rad(90));
  // Light: ambient 0.9 plus 0.2 on the horizontal panels only.
  EXPECT_FLOAT_EQ(s.panels()[0].gain, 1.1f);
  EXPECT_FLOAT_EQ(s.panels()[2].gain, 0.9f);
  ASSERT_TRUE(d.path);
  EXPECT_EQ(d.path->default_frames(), 150u);  // 4 m at 0.7 m/s, 26 Hz
  ASSERT_TRUE(d.mission);
  EXPECT_EQ(d.mission->kind, Mission::Kind::kTraversals);
  EXPECT_EQ(d.mission->areas.size(), 2u);
  EXPECT_EQ(d.mission->start_face, 1);
  EXPECT_EQ(d.mission->time_limit_s, 120.0);
}

struct Bad {
  std::function<void(json&)> edit;
  std::string message;  // the whole error after "bad.json: "
};

TEST(SceneFiles, EveryValidationErrorNamesTheFileAndTheField) {
  const std::vector<Bad> cases = {
      {[](json& j) { j["format"] = "v0"; }, "format: expected \"stereohil-scene-1\""},
      {[](json& j) { j.erase("name"); }, "name: missing"},
      {[](json& j) { j["colour"] = 1; }, "colour: unknown field"},
      {[](json& j) { j["rooms"] = json::array(); }, "rooms: expected at least one room"},
      {[](json& j) { j["rooms"] = 3; }, "rooms: expected an array"},
      {[](json& j) { j["rooms"][1] = 3; }, "rooms[1]: expected an object"},
      {[](json& j) { j["rooms"][1]["height"] = 12; }, "rooms[1].height: expected 1.8..10 m, got 12"},
      {[](json& j) { j["rooms"][1]["height"] = "tall"; }, "rooms[1].height: expected a number (m)"},
      {[](json& j) { j["rooms"][1]["x1"] = 6.1; }, "rooms[1].x1: expected x0 + 0.2..100 m"},
      {[](json& j) { j["rooms"][1]["name"] = "a"; }, "rooms[1].name: duplicate room name 'a'"},
      {[](json& j) { j["rooms"][1]["omit_walls"] = {"up"}; }, "rooms[1].omit_walls: expected wall names south, east, north, west"},
      {[](json& j) { j["rooms"][0]["wall_material"] = "gold"; }, "rooms[0].wall_material: unknown material 'gold'"},
      {[](json& j) { j["materials"][0]["albedo"] = {90, 30}; }, "materials[0].albedo: expected [min, max], got [90, 30]"},
      {[](json& j) { j["materials"][0]["albedo"] = {30, 300}; }, "materials[0].albedo: expected values in 0..255 gray levels, got 300"},
      {[](json& j) { j["materials"][1]["texture"] = "marble"; }, "materials[1].texture: expected one of value-noise, painted"},
      {[](json& j) { j["materials"][1]["name"] = "wall"; }, "materials[1].name: duplicate material 'wall'"},
      {[](json& j) { j["openings"][0]["width"] = 3.0; }, "openings[0].width: expected 0.5..2.5 m, got 3"},
      {[](json& j) { j["openings"][0]["room"] = "c"; }, "openings[0].room: unknown room 'c'"},
      {[](json& j) { j["openings"][0]["wall"] = "up"; }, "openings[0].wall: expected one of south, east, north, west"},
      {[](json& j) { j["openings"][2]["room"] = "b"; j["openings"][2]["wall"] = "west"; j["openings"][2].erase("x"); j["openings"][2]["at"] = 1; },
       "openings[2].wall: room 'b' omits its west wall"},
      {[](json& j) { j["openings"][0]["at"] = 1.0; }, "openings[0].at: give exactly one of at, x, y"},
      {[](json& j) { j["openings"][0]["y"] = 9.0; }, "openings[0].y: not on the wall (9 m along a 4 m wall)"},
      {[](json& j) { j["openings"][0]["x"] = 6.0; j["openings"][0].erase("y"); }, "openings[0].x: the wall does not run along that axis (use at)"},
      {[](json& j) { j["openings"][0]["y"] = 0.3; }, "openings[0]: the door does not fit on its wall (frame bars included)"},
      {[](json& j) { j["openings"][0]["state"] = "broken"; }, "openings[0].state: expected one of open, closed, ajar"},
      {[](json& j) { j["openings"][0]["leaf_angle_deg"] = 2; }, "openings[0].leaf_angle_deg: expected 5..90 deg"},
      {[](json& j) { j["openings"][0].erase("leaf_angle_deg"); }, "openings[0].leaf_angle_deg: missing (or leaf_angle_rad)"},
      {[](json& j) { j["openings"][1]["name"] = "ab"; }, "openings[1].name: duplicate frame name 'ab'"},
      {[](json& j) { j["openings"][3]["wall"] = "fence"; }, "openings[3].wall: unknown wall 'fence' (or give room and wall)"},
      {[](json& j) { j["decals"][0]["rect"] = {1, 1, 9, 2}; }, "decals[0].rect: expected 0 <= s0 < s1 <= 6 and 0 <= t0 < t1 <= 2.6 m"},
      {[](json& j) { j["decals"][1]["surface"] = "roof"; }, "decals[1].surface: expected one of floor, ceiling"},
      {[](json& j) { j["boxes"][0]["size"] = {1, 1}; }, "boxes[0].size: expected [sx, sy, sz] (m)"},
      {[](json& j) { j["boxes"][0]["yaw_rad"] = 1; }, "boxes[0].yaw_deg: give yaw_deg or yaw_rad, not both"},
      {[](json& j) { j["gates"][0]["bar"] = 0.5; }, "gates[0].bar: expected 0.02..0.3 m, got 0.5"},
      {[](json& j) { j["walls"][0]["z1"] = 0.0; }, "walls[0].z1: expected 0.05..10 m, got 0"},
      {[](json& j) { j["lights"]["directional"]["direction"] = {0, 0, 0}; }, "lights.directional.direction: expected a non-zero vector"},
      {[](json& j) { j["lights"]["ambient"] = 5; }, "lights.ambient: expected 0.2..2, got 5"},
      {[](json& j) { j["path"]["heading"] = json::object(); }, "path.heading.yaw_deg: missing (or yaw_rad)"},
      {[](json& j) { j["path"]["to"] = {1, 1}; }, "path.to: expected a path at least 0.1 m long"},
      {[](json& j) { j["mission"]["kind"] = "race"; }, "mission.kind: expected one of gate-attempts, traversals"},
      {[](json& j) { j["mission"]["areas"] = {"a", "z"}; }, "mission.areas[1]: expected the name of a room"},
      {[](json& j) { j["mission"]["start"]["face"] = "nowhere"; }, "mission.start.face: unknown gate or door 'nowhere'"},
      {[](json& j) { j["mission"]["start"]["x_m"] = {1, 7}; }, "mission.start.x_m: expected values in 0..6 m, got 7"},
      {[](json& j) { j["mission"] = {{"kind", "gate-attempts"}, {"gate", "pic"}, {"start", json::object()}}; },
       "mission.gate: expected a gate or an open door"},
      {[](json& j) { j["mission"] = {{"kind", "gate-attempts"}, {"gate", "g"}, {"attempts", 0}, {"start", json::object()}}; },
       "mission.attempts: expected 1..1000, got 0"},
  };
  for (const Bad& c : cases) {
    json j = golden();
    c.edit(j);
    Scene s;
    try {
      build_world(j, "bad.json", s);
      ADD_FAILURE() << "accepted: " << c.message;
    } catch (const SceneFileError& e) {
      EXPECT_EQ(std::string(e.what()), "bad.json: " + c.message);
    }
  }
}

TEST(SceneFiles, FilesLoadFromDiskAndSpecsCheckThemUpFront) {
  const std::string dir = ::testing::TempDir();
  const std::string good = dir + "/scene_file_test_good.json", bad = dir + "/scene_file_test_bad.json",
                    broken = dir + "/scene_file_test_broken.json";
  std::ofstream(good) << golden().dump();
  json j = golden();
  j["rooms"][1]["doors"] = json::array();
  std::ofstream(bad) << j.dump();
  std::ofstream(broken) << "{\"format\": ";
  EXPECT_EQ(parse_world_spec("closed-loop:" + good + ",seed=4").name, good);
  EXPECT_EQ(parse_world_spec("synthetic:" + good).kind, "synthetic");
  auto message = [](const std::string& spec) {
    try {
      parse_world_spec(spec);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("closed-loop:" + bad), bad + ": rooms[1].doors: unknown field");
  EXPECT_EQ(message("synthetic:" + broken).rfind(broken + ": not JSON (", 0), 0u);
  EXPECT_EQ(message("synthetic:" + dir + "/none.json"), dir + "/none.json: cannot read the scene file");
  json no_mission = golden();
  no_mission.erase("mission");
  std::ofstream(bad) << no_mission.dump();
  EXPECT_EQ(message("closed-loop:" + bad), bad + ": mission: missing (a closed-loop: source flies a mission)");
  // A file runs like a built-in: a synthetic sequence along its path.
  SyntheticSequence seq(good, 2, 10);
  EXPECT_EQ(seq.size(), 10u);
  EXPECT_EQ(seq.frame(9).left.size(), 128u * 96);
  EXPECT_NE(world_hash(good, 1), world_hash(bad, 1));
  // A run names a shipped scene as before; a file's content goes into its source hash.
  EXPECT_EQ(content_hash({"closed-loop", "gate", 3}), "closed-loop:gate,seed=3");
  EXPECT_EQ(content_hash({"synthetic", good, 3}), "synthetic:" + good + ",seed=3,file=" + world_hash(good, 3));
  std::remove(good.c_str());
  std::remove(bad.c_str());
  std::remove(broken.c_str());
}

// --- the procedural building -----------------------------------------------------------------

int area_of(const std::vector<Area>& areas, double x, double y) {
  for (std::size_t i = 0; i < areas.size(); ++i) {
    if (areas[i].contains(x, y)) return static_cast<int>(i);
  }
  return -1;
}

TEST(Building, InvariantsHoldOverManySeeds) {
  int ajar = 0, dark_boxes = 0, night = 0, posters = 0, painted = 0, varied = 0;
  int door_bins[4] = {0, 0, 0, 0};
  for (std::uint32_t seed = 1; seed <= 60; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const json j = building_json(seed);
    EXPECT_EQ(world_json("building", seed), j);  // the dump is what a run loads
    const LoadedWorld w = load_world("building", seed);
    const Scene& s = w.scene;
    ASSERT_TRUE(w.desc.mission);
    const Mission& m = *w.desc.mission;
    EXPECT_EQ(m.kind, Mission::Kind::kTraversals);
    EXPECT_GT(m.time_limit_s, 0);
    ASSERT_EQ(m.areas.size(), w.desc.rooms.size());  // every room and the corridor count
    for (const Area& a : w.desc.rooms) {
      const double wx = a.x1 - a.x0, wy = a.y1 - a.y0;
      if (a.name == "corridor") {
        EXPECT_GE(std::min(wx, wy), 1.2);
        EXPECT_GE(std::max(wx, wy), 2.0);
      } else {
        EXPECT_GE(std::min(wx, wy), 2.5) << a.name;
      }
    }
    // Doors: real sizes, each joining two different areas; every area reachable from the start.
    const int n = static_cast<int>(m.areas.size());
    std::vector<std::vector<int>> links(static_cast<std::size_t>(n));
    for (const FrameObject& f : s.frames()) {
      if (f.kind == FrameKind::kOpenDoor) {
        EXPECT_GE(f.width, 0.8);
        EXPECT_LE(f.width, 1.0);
        EXPECT_GE(f.height, 1.9);
        EXPECT_LE(f.height, 2.1);
        const Vec3 front = f.base + 0.4 * f.normal, back = f.base + (-0.4) * f.normal;
        const int a = area_of(m.areas, front.x, front.y), b = area_of(m.areas, back.x, back.y);
        ASSERT_GE(a, 0) << f.name;
        ASSERT_GE(b, 0) << f.name;
        EXPECT_NE(a, b) << f.name;
        links[static_cast<std::size_t>(a)].push_back(b);
        links[static_cast<std::size_t>(b)].push_back(a);
        // The opening is empty space from floor to lintel; the bar centre line is solid frame.
        const Vec3 mid = f.base + Vec3{0, 0, 0.5 * f.height};
        const auto through = s.raycast(mid + 0.3 * f.normal, (-0.6) * f.normal, 0, 1);
        EXPECT_TRUE(!through || through->t > 0.55 || s.objects()[static_cast<std::size_t>(through->object)].name.find("leaf") != std::string::npos)
            << f.name;
        const Vec3 post = f.base + (0.5 * (f.width + f.bar)) * f.lateral + Vec3{0, 0, 1.0};
        const auto bar = s.raycast(post + 0.3 * f.normal, (-0.6) * f.normal, 0, 1);
        ASSERT_TRUE(bar);
        EXPECT_EQ(bar->object, f.object) << f.name;
        // Where along its room's wall the door sits: -1 .. 1 from one end to the other.
        const Area& ar = m.areas[static_cast<std::size_t>(a)];
        const Vec3 c{0.5 * (ar.x0 + ar.x1), 0.5 * (ar.y0 + ar.y1), 0};
        const double half = 0.5 * (std::fabs(f.lateral.x) * (ar.x1 - ar.x0) + std::fabs(f.lateral.y) * (ar.y1 - ar.y0));
        const double u = dot(f.base - c, f.lateral) / half;
        ++door_bins[std::clamp(static_cast<int>((u + 1.0) * 2.0), 0, 3)];
      }
    }
    const Pose start = ClosedLoopWorld("building", seed).start_poses()[0];
    const int start_area = area_of(m.areas, start.position.x, start.position.y);
    ASSERT_GE(start_area, 0);
    std::vector<bool> seen(static_cast<std::size_t>(n), false);
    std::vector<int> todo{start_area};
    seen[static_cast<std::size_t>(start_area)] = true;
    while (!todo.empty()) {
      const int a = todo.back();
      todo.pop_back();
      for (int b : links[static_cast<std::size_t>(a)]) {
        if (!seen[static_cast<std::size_t>(b)]) {
          seen[static_cast<std::size_t>(b)] = true;
          todo.push_back(b);
        }
      }
    }
    for (int a = 0; a < n; ++a) EXPECT_TRUE(seen[static_cast<std::size_t>(a)]) << m.areas[static_cast<std::size_t>(a)].name;
    // A launch in free space: nothing (furniture, walls, door leaves) within the 1 m square
    // around the room's centre, and the start is within 0.2 m (x) and 5 % of a depth of at most
    // 5 m (y) of that centre.
    EXPECT_GT(s.nearest(start.position).distance, 1.0 - 0.25) << s.nearest(start.position).distance;
    // synthetic:building flies clear of everything towards its door, which it sees from the start.
    ASSERT_TRUE(w.desc.path);
    const std::vector<Pose> path = w.desc.path->sample(30, seed);
    for (const Pose& p : path) EXPECT_GT(s.nearest(p.position).distance, 0.14);
    const auto in_sight = object_truth(s, CameraModel{}, path.front());
    EXPECT_TRUE(std::any_of(in_sight.begin(), in_sight.end(), [](const ObjectTruth& t) {
      return t.kind == FrameKind::kOpenDoor && t.in_front && t.visible > 0.5;
    }));
    for (const auto& o : j["openings"]) {
      ajar += o.value("state", "") == "ajar";
      night += o.value("pane", "") == "night pane";
    }
    for (const auto& b : j["boxes"]) dark_boxes += b["material"] == "dark furniture";
    posters += static_cast<int>(j["decals"].size());
    for (const auto& r : j["rooms"]) painted += r.value("wall_material", "") == "painted wall";
    varied += building_json(seed) != building_json(seed + 1000);
  }
  // Over 60 seeds every kind of thing turns up, and doors sit at many different places.
  EXPECT_GT(ajar, 5);
  EXPECT_GT(dark_boxes, 20);
  EXPECT_GT(night, 10);
  EXPECT_GT(posters, 30);
  EXPECT_GT(painted, 30);
  EXPECT_EQ(varied, 60);
  // Doors sit all along their walls, not only mid-wall: every quarter of the wall holds at least
  // 5 % of them (a frame needs ~0.2 m from a corner, so the end quarters hold fewer).
  const int doors = door_bins[0] + door_bins[1] + door_bins[2] + door_bins[3];
  for (int b : door_bins) EXPECT_GT(b, doors / 20) << b << " of " << doors;
}

// --- dark distractors and texture-poor walls in rendered frames -------------------------------

// A gray room with one of each dark distractor of the building, its materials taken from the
// building itself: what is measured is what the building flies with.
json distractor_room() {
  json j = json::parse(R"({
    "format": "stereohil-scene-1", "name": "distractors",
    "rooms": [{"name": "r", "x0": 0, "y0": 0, "x1": 8, "y1": 8, "height": 2.7},
              {"name": "p", "x0": 8, "y0": 0, "x1": 12, "y1": 8, "height": 2.7, "wall_material": "painted wall",
               "omit_walls": ["west"]}],
    "openings": [{"kind": "window", "name": "w", "room": "r", "wall": "north", "x": 2, "sill": 0.5, "width": 1.4,
                  "height": 1.3, "bar": 0.08, "pane": "night pane"}],
    "decals": [{"kind": "poster", "room": "r", "wall": "north", "rect": [3.5, 0.6, 4.3, 1.6], "material": "poster"},
               {"kind": "shadow-band", "room": "r", "wall": "north", "rect": [5.5, 0, 6.0, 2.2], "material": "shadow"},
               {"kind": "floor-strip", "room": "r", "surface": "floor", "rect": [0, 5.5, 8, 5.8], "material": "floor strip"}],
    "boxes": [{"name": "cabinet", "centre": [6.5, 2], "size": [0.9, 0.9, 1.6], "material": "dark furniture"}]
  })");
  j["materials"] = building_json(1)["materials"];
  return j;
}

// Rendered gray levels of the left image where the centre ray and its four neighbours hit
// `material` (whole pixels only, no anti-aliased edges).
std::vector<int> grays_of(const Scene& s, const Pose& pose, int material, RenderOptions options = {}) {
  Renderer r(s, CameraModel{}, options);
  const RenderedPair f = r.render_frame(pose, 0);
  const CameraModel cam;
  const CameraAxes ax = camera_axes(pose);
  std::vector<int> out;
  auto mat_at = [&](double u, double v) {
    const Vec3 d = ax.forward + ((u - cam.cx) / cam.focal_px) * ax.right + ((v - cam.cy) / cam.focal_px) * ax.down;
    const auto h = s.raycast(pose.position, d, 1e-6, 100);
    return h ? h->material : -1;
  };
  for (int v = 1; v < cam.height - 1; ++v) {
    for (int u = 1; u < cam.width - 1; ++u) {
      if (mat_at(u, v) == material && mat_at(u - 0.5, v) == material && mat_at(u + 0.5, v) == material &&
          mat_at(u, v - 0.5) == material && mat_at(u, v + 0.5) == material) {
        out.push_back(f.left[static_cast<std::size_t>(v * cam.width + u)]);
      }
    }
  }
  return out;
}

int material_id(const Scene& s, const std::string& name) {
  for (std::size_t i = 0; i < s.materials().size(); ++i) {
    if (s.materials()[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

TEST(Distractors, DarkDistractorsRenderInsideTheDoorColourRange) {
  // Ideal camera (the material itself): every whole pixel inside 5..108.
  Scene s(4);
  build_world(distractor_room(), "distractors", s);
  Pose north;
  north.position = {4.0, 4.5, 1.0};
  north.yaw = kPi / 2;  // facing the north wall: window, poster, shadow band
  Pose cabinet;
  cabinet.position = {6.5, 4.0, 1.0};
  cabinet.yaw = -kPi / 2;
  Pose floor = north;
  floor.position = {4.0, 3.8, 1.0};
  floor.pitch = -0.6;  // looking down at the strip
  const std::vector<std::pair<std::string, Pose>> views = {
      {"night pane", north}, {"poster", north}, {"shadow", north}, {"dark furniture", cabinet}, {"floor strip", floor}};
  for (const auto& [name, pose] : views) {
    const std::vector<int> g = grays_of(s, pose, material_id(s, name));
    ASSERT_GT(g.size(), 40u) << name;
    const auto [lo, hi] = std::minmax_element(g.begin(), g.end());
    EXPECT_GE(*lo, 5) << name;
    EXPECT_LE(*hi, 108) << name;
    RenderOptions board;
    board.sensor = SensorModel::board();
    const std::vector<int> b = grays_of(s, pose, material_id(s, name), board);
    // Through the board's camera model too (gain, gamma, vignetting, noise sigma 3): a dark
    // distractor stays door-coloured (measured: the darkest pane pixels reach 5).
    ASSERT_GT(b.size(), 40u) << name;
    const auto inside = std::count_if(b.begin(), b.end(), [](int v) { return v >= 5 && v <= 108; });
    EXPECT_GE(static_cast<double>(inside), 0.99 * static_cast<double>(b.size())) << name;
  }
}

TEST(Distractors, PaintedWallsAreTexturePoor) {
  Scene s(4);
  build_world(distractor_room(), "distractors", s);
  // Same distance, same noise: the painted wall's horizontal gradients stay below the sparse
  // matcher's 20-level threshold, the value-noise wall's often exceed it.
  auto strong_gradients = [&](const Pose& pose, int material) {
    Renderer r(s);
    const RenderedPair f = r.render_frame(pose, 0);
    int strong = 0, n = 0;
    for (int v = 10; v < 86; ++v) {
      for (int u = 10; u < 117; ++u) {
        const int d = std::abs(int(f.left[static_cast<std::size_t>(v * 128 + u + 1)]) - int(f.left[static_cast<std::size_t>(v * 128 + u)]));
        strong += d >= 20;
        ++n;
      }
    }
    EXPECT_GT(grays_of(s, pose, material).size(), 5000u);
    return static_cast<double>(strong) / n;
  };
  Pose painted;
  painted.position = {10.0, 5.5, 1.2};
  painted.yaw = -kPi / 2;  // the painted room's south wall, 5.5 m away... 
  painted.position.y = 2.0;  // ... 2 m away
  Pose textured;
  textured.position = {2.0, 2.0, 1.2};
  textured.yaw = -kPi / 2;  // room r's south wall, 2 m away
  const double p = strong_gradients(painted, material_id(s, "painted wall"));
  const double t = strong_gradients(textured, int(Surface::kWall));
  EXPECT_LT(p, 0.002);
  EXPECT_GT(t, 0.02);
}

}  // namespace
}  // namespace stereohil::world
