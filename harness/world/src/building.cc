// The procedural building: an office floor from the seed alone, written as a scene file (the
// loader builds it like any other). Sizes are those of ordinary office buildings, not of the core:
// see scenes/README.md "building" for each range and where it comes from.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "stereohil/world/math.h"
#include "stereohil/world/scene_file.h"

namespace stereohil::world {
namespace {

using nlohmann::json;

struct Box2 {
  double x0, y0, x1, y1;
  bool overlaps(const Box2& o, double margin) const {
    return x0 < o.x1 + margin && o.x0 < x1 + margin && y0 < o.y1 + margin && o.y0 < y1 + margin;
  }
};

struct RoomPlan {
  std::string name;
  Box2 area{0, 0, 0, 0};
  bool north = false;  // north of the corridor (else south)
  double door_x = 0;   // its corridor door's centre
  std::vector<Box2> keep_clear;  // door approaches and the start region
  std::vector<Box2> furniture;
  // Occupied intervals (s0, s1) along each wall (south, east, north, west) for openings and posters.
  std::vector<std::pair<double, double>> used[4];
};

constexpr const char* kSides[4] = {"south", "east", "north", "west"};

double wall_length(const Box2& a, int side) { return side % 2 == 0 ? a.x1 - a.x0 : a.y1 - a.y0; }

bool interval_free(const std::vector<std::pair<double, double>>& used, double s0, double s1, double margin) {
  for (const auto& [a, b] : used) {
    if (s0 < b + margin && a < s1 + margin) return false;
  }
  return true;
}

// A free interval of `width` on a wall of `len` m with `edge` m kept from its ends, or -1.
double free_spot(Rng& rng, const std::vector<std::pair<double, double>>& used, double len, double width,
                 double edge) {
  for (int tries = 0; tries < 20; ++tries) {
    if (len - 2 * edge < width) return -1;
    const double c = rng.uniform(edge + 0.5 * width, len - edge - 0.5 * width);
    if (interval_free(used, c - 0.5 * width, c + 0.5 * width, 0.15)) return c;
  }
  return -1;
}

// Floor-plan box of the approach to a door at wall position s on `side` of `a`, `depth` m into the room.
Box2 approach(const Box2& a, int side, double s, double half, double depth) {
  switch (side) {
    case 0: return {a.x0 + s - half, a.y0, a.x0 + s + half, a.y0 + depth};
    case 1: return {a.x1 - depth, a.y0 + s - half, a.x1, a.y0 + s + half};
    case 2: return {a.x1 - s - half, a.y1 - depth, a.x1 - s + half, a.y1};
    default: return {a.x0, a.y1 - s - half, a.x0 + depth, a.y1 - s + half};
  }
}

}  // namespace

json building_json(std::uint32_t seed) {
  Rng rng(hash_mix(seed, 0xB0117D1));
  const double height = rng.uniform(2.5, 3.0);
  const double cw = rng.uniform(1.2, 2.0);  // corridor width
  const double ds = rng.uniform(3.0, 5.0), dn = rng.uniform(3.0, 5.0);
  // South rooms set the corridor length; the north side splits the same length differently.
  const int ns = 2 + static_cast<int>(rng.next() % 2);
  int nn = 2 + static_cast<int>(rng.next() % 2);
  std::vector<double> xs{0.0};
  for (int i = 0; i < ns; ++i) xs.push_back(xs.back() + rng.uniform(3.0, 5.0));
  const double len = xs.back();
  nn = std::min(nn, static_cast<int>(len / 2.5));  // north rooms at least 2.5 m wide too
  std::vector<double> xn{0.0};
  for (int i = 1; i < nn; ++i) {
    const double most = len - xn.back() - 2.5 * (nn - i);  // leaves 2.5 m for each room to come
    xn.push_back(xn.back() + rng.uniform(2.5, most));
  }
  xn.push_back(len);

  std::vector<RoomPlan> plans;
  for (int i = 0; i < ns; ++i) {
    RoomPlan p;
    p.name = "room S" + std::to_string(i + 1);
    p.area = {xs[i], -ds, xs[i + 1], 0.0};
    plans.push_back(p);
  }
  for (int i = 0; i < nn; ++i) {
    RoomPlan p;
    p.name = "room N" + std::to_string(i + 1);
    p.area = {xn[i], cw, xn[i + 1], cw + dn};
    p.north = true;
    plans.push_back(p);
  }
  const Box2 corridor{0.0, 0.0, len, cw};

  json rooms = json::array(), openings = json::array(), decals = json::array(), boxes = json::array();
  rooms.push_back({{"name", "corridor"}, {"x0", corridor.x0}, {"y0", corridor.y0}, {"x1", corridor.x1},
                   {"y1", corridor.y1}, {"height", height}});
  for (std::size_t i = 0; i < plans.size(); ++i) {
    const RoomPlan& p = plans[i];
    json omit = json::array({p.north ? "south" : "north"});
    const bool first_of_side = i == 0 || static_cast<int>(i) == ns;
    if (!first_of_side) omit.push_back("west");
    json r = {{"name", p.name}, {"x0", p.area.x0}, {"y0", p.area.y0}, {"x1", p.area.x1}, {"y1", p.area.y1},
              {"height", height}, {"omit_walls", omit}};
    if (rng.uniform() < 0.5) r["wall_material"] = "painted wall";
    rooms.push_back(r);
  }

  auto door_size = [&](json& o) {
    o["width"] = rng.uniform(0.8, 1.0);
    o["height"] = rng.uniform(1.9, 2.1);
    o["bar"] = rng.uniform(0.06, 0.12);
  };
  // Corridor walls: south wall runs +x from x = 0 (s = x), north wall -x from x = len (s = len - x).
  std::vector<std::pair<double, double>> corridor_used[4];
  int door_no = 0;
  for (std::size_t i = 0; i < plans.size(); ++i) {
    RoomPlan& p = plans[i];
    json o = {{"kind", "door"}, {"name", "door " + std::to_string(++door_no)}, {"room", "corridor"},
              {"wall", p.north ? "north" : "south"}};
    door_size(o);
    const double w = o["width"].get<double>(), bar = o["bar"].get<double>();
    const double x = rng.uniform(p.area.x0 + 0.5 * w + bar + 0.15, p.area.x1 - 0.5 * w - bar - 0.15);
    o["x"] = x;
    p.door_x = x;
    if (rng.uniform() < 0.25) {
      o["state"] = "ajar";
      o["leaf_angle_deg"] = rng.uniform(60.0, 90.0);
      o["swing"] = "front";  // into the room (the corridor walls' normals point out of the corridor)
    }
    openings.push_back(o);
    const int cside = p.north ? 2 : 0;
    const double cs = p.north ? len - x : x;
    corridor_used[cside].push_back({cs - 0.5 * w - bar, cs + 0.5 * w + bar});
    // The room's own wall on that side is the corridor's: record the interval in room coordinates.
    const int rside = p.north ? 0 : 2;
    const double rs = p.north ? x - p.area.x0 : p.area.x1 - x;
    p.used[rside].push_back({rs - 0.5 * w - bar, rs + 0.5 * w + bar});
    p.keep_clear.push_back(approach(p.area, rside, rs, 0.5 * w + 0.4, 1.4));
  }
  // Doors between neighbours on the same side, in the shared wall (the west room's east wall).
  for (std::size_t i = 1; i < plans.size(); ++i) {
    if (static_cast<int>(i) == ns || rng.uniform() >= 0.4) continue;
    RoomPlan& a = plans[i - 1];
    RoomPlan& b = plans[i];
    json o = {{"kind", "door"}, {"name", "door " + std::to_string(++door_no)}, {"room", a.name}, {"wall", "east"}};
    door_size(o);
    const double w = o["width"].get<double>(), bar = o["bar"].get<double>();
    const double s = rng.uniform(0.5 * w + bar + 0.15, wall_length(a.area, 1) - 0.5 * w - bar - 0.15);
    o["at"] = s;
    openings.push_back(o);
    a.used[1].push_back({s - 0.5 * w - bar, s + 0.5 * w + bar});
    a.keep_clear.push_back(approach(a.area, 1, s, 0.5 * w + 0.4, 1.4));
    // Seen from b: its west wall would run (x0, y1) -> (x0, y0), s' = len - s.
    const double sb = wall_length(b.area, 3) - s;
    b.used[3].push_back({sb - 0.5 * w - bar, sb + 0.5 * w + bar});
    b.keep_clear.push_back(approach(b.area, 3, sb, 0.5 * w + 0.4, 1.4));
  }
  // Closed doors at the corridor's ends (a fire exit, a store room): distractors.
  for (int side : {1, 3}) {
    if (rng.uniform() >= 0.5) continue;
    json o = {{"kind", "door"}, {"state", "closed"}, {"name", std::string("closed door ") + kSides[side]},
              {"room", "corridor"}, {"wall", kSides[side]}};
    door_size(o);
    const double w = o["width"].get<double>(), bar = o["bar"].get<double>();
    if (cw < w + 2 * bar + 0.1) continue;
    o["at"] = 0.5 * cw;
    openings.push_back(o);
  }

  // Outer walls of the rooms (away from the corridor): windows, some with a dark outside (night,
  // or an unlit room behind internal glazing).
  int window_no = 0, poster_no = 0;
  for (RoomPlan& p : plans) {
    const int outer = p.north ? 2 : 0;
    if (rng.uniform() < 0.7) {
      const double w = rng.uniform(1.0, 1.6), h = rng.uniform(1.0, 1.3), bar = rng.uniform(0.06, 0.10);
      const double s = free_spot(rng, p.used[outer], wall_length(p.area, outer), w + 2 * bar, 0.3);
      if (s > 0) {
        json o = {{"kind", "window"}, {"name", "window " + std::to_string(++window_no)}, {"room", p.name},
                  {"wall", kSides[outer]}, {"at", s}, {"sill", rng.uniform(0.8, 1.0)}, {"width", w},
                  {"height", h}, {"bar", bar}};
        if (rng.uniform() < 0.5) o["pane"] = "night pane";
        openings.push_back(o);
        p.used[outer].push_back({s - 0.5 * w - bar, s + 0.5 * w + bar});
      }
    }
    // Posters and shadow bands on any wall of the room that is its own (not the corridor's or a
    // neighbour's), where nothing else hangs.
    for (int side = 0; side < 4; ++side) {
      const bool own = side == outer || side == 1 || (side == 3 && (p.area.x0 == 0.0));
      if (!own) continue;
      const double wl = wall_length(p.area, side);
      if (rng.uniform() < 0.35) {
        const double w = rng.uniform(0.5, 0.9), h = rng.uniform(0.7, 1.1), bottom = rng.uniform(0.9, 1.3);
        const double s = free_spot(rng, p.used[side], wl, w, 0.3);
        if (s > 0) {
          decals.push_back({{"kind", "poster"}, {"name", "poster " + std::to_string(++poster_no)}, {"room", p.name},
                            {"wall", kSides[side]}, {"rect", {s - 0.5 * w, bottom, s + 0.5 * w, bottom + h}},
                            {"material", "poster"}});
          p.used[side].push_back({s - 0.5 * w, s + 0.5 * w});
        }
      }
      if (rng.uniform() < 0.25) {
        const double w = rng.uniform(0.2, 0.5);
        const double s = free_spot(rng, p.used[side], wl, w, 0.1);
        if (s > 0) {
          decals.push_back({{"kind", "shadow-band"}, {"name", "shadow"}, {"room", p.name}, {"wall", kSides[side]},
                            {"rect", {s - 0.5 * w, 0.0, s + 0.5 * w, rng.uniform(1.8, height)}},
                            {"material", "shadow"}});
          p.used[side].push_back({s - 0.5 * w, s + 0.5 * w});
        }
      }
    }
    // A dark floor strip (a rubber mat or cable duct) across the room.
    if (rng.uniform() < 0.4) {
      const double w = rng.uniform(0.1, 0.3), d = p.area.y1 - p.area.y0;
      const double t = rng.uniform(0.3, d - 0.3 - w);
      decals.push_back({{"kind", "floor-strip"}, {"name", "floor strip"}, {"room", p.name}, {"surface", "floor"},
                        {"rect", {0.0, t, p.area.x1 - p.area.x0, t + w}}, {"material", "floor strip"}});
    }
  }

  // Start: the middle of a seeded room, facing its corridor door; kept free of furniture.
  const std::size_t start_room = static_cast<std::size_t>(rng.next() % plans.size());
  {
    RoomPlan& p = plans[start_room];
    const double cx = 0.5 * (p.area.x0 + p.area.x1), cy = 0.5 * (p.area.y0 + p.area.y1);
    const Box2 launch{cx - 1.0, cy - 1.0, cx + 1.0, cy + 1.0};
    p.keep_clear.push_back(launch);
    // Nothing within 1 m of the launch, door leaves included: an ajar leaf of the start room's
    // own door (which swings into the room) that would reach into that square stands fully
    // open instead. Decided after every draw, so the rest of the building is the same.
    json& door = openings[start_room];
    if (door.value("state", "") == "ajar") {
      const double w = door["width"].get<double>(), a = deg2rad(door["leaf_angle_deg"].get<double>());
      const double wall_y = p.north ? p.area.y0 : p.area.y1, into = p.north ? 1.0 : -1.0;
      // The hinge is the opening's s0 edge: west on the corridor's south wall (s runs +x), east
      // on its north wall (s runs -x).
      const double hinge_x = p.north ? p.door_x + 0.5 * w : p.door_x - 0.5 * w;
      const double tip_x = hinge_x + (p.north ? -1.0 : 1.0) * w * std::cos(a);
      const double tip_y = wall_y + into * w * std::sin(a);
      const Box2 leaf{std::min(hinge_x, tip_x), std::min(wall_y, tip_y), std::max(hinge_x, tip_x),
                      std::max(wall_y, tip_y)};
      if (leaf.overlaps(launch, 0.0)) {
        door.erase("state");
        door.erase("leaf_angle_deg");
        door.erase("swing");
      }
    }
    // ... and the synthetic: path below, from the far wall to the corridor door.
    p.keep_clear.push_back({p.door_x - 0.5, p.area.y0, p.door_x + 0.5, p.area.y1});
  }

  // Furniture against the walls and clutter on the floor.
  int box_no = 0;
  for (RoomPlan& p : plans) {
    const int pieces = 1 + static_cast<int>(rng.next() % 3);
    for (int k = 0; k < pieces + 2; ++k) {
      const bool clutter = k >= pieces;
      if (clutter && rng.uniform() < 0.5) continue;
      double sx, sy, sz;
      if (clutter) {
        sx = rng.uniform(0.3, 0.5);
        sy = rng.uniform(0.3, 0.5);
        sz = rng.uniform(0.3, 0.6);
      } else if (rng.uniform() < 0.5) {  // desk
        sx = rng.uniform(1.2, 1.6);
        sy = rng.uniform(0.6, 0.8);
        sz = rng.uniform(0.72, 0.76);
      } else {  // cabinet or shelf
        sx = rng.uniform(0.8, 1.2);
        sy = rng.uniform(0.4, 0.5);
        sz = rng.uniform(1.0, 2.0);
      }
      const bool dark = rng.uniform() < 0.4;
      for (int tries = 0; tries < 30; ++tries) {
        const int side = static_cast<int>(rng.next() % 4);
        const bool along_x = side % 2 == 0;
        const double bx = along_x ? sx : sy, by = along_x ? sy : sx;  // footprint in x, y
        const Box2& a = p.area;
        double cx, cy;
        if (clutter) {
          cx = rng.uniform(a.x0 + 0.4 + 0.5 * bx, a.x1 - 0.4 - 0.5 * bx);
          cy = rng.uniform(a.y0 + 0.4 + 0.5 * by, a.y1 - 0.4 - 0.5 * by);
        } else {
          if (a.x1 - a.x0 < bx + 0.2 || a.y1 - a.y0 < by + 0.2) continue;
          cx = side == 1 ? a.x1 - 0.5 * bx - 0.02 : side == 3 ? a.x0 + 0.5 * bx + 0.02
                                                              : rng.uniform(a.x0 + 0.5 * bx + 0.05, a.x1 - 0.5 * bx - 0.05);
          cy = side == 0 ? a.y0 + 0.5 * by + 0.02 : side == 2 ? a.y1 - 0.5 * by - 0.02
                                                              : rng.uniform(a.y0 + 0.5 * by + 0.05, a.y1 - 0.5 * by - 0.05);
        }
        const Box2 fp{cx - 0.5 * bx, cy - 0.5 * by, cx + 0.5 * bx, cy + 0.5 * by};
        bool ok = true;
        for (const Box2& c : p.keep_clear) ok = ok && !fp.overlaps(c, 0.0);
        for (const Box2& f : p.furniture) ok = ok && !fp.overlaps(f, 0.3);
        if (!ok) continue;
        p.furniture.push_back(fp);
        boxes.push_back({{"name", std::string(clutter ? "clutter " : dark ? "dark furniture " : "furniture ") +
                                      std::to_string(++box_no)},
                         {"centre", {cx, cy}},
                         {"size", {bx, by, sz}},
                         {"material", dark ? "dark furniture" : "box"}});
        break;
      }
    }
  }

  json areas = json::array({"corridor"});
  for (const RoomPlan& p : plans) areas.push_back(p.name);
  const RoomPlan& sp = plans[start_room];
  const double sw = sp.area.x1 - sp.area.x0;
  // The start room's corridor door is door (index + 1): corridor doors were numbered first.
  const std::string face = "door " + std::to_string(start_room + 1);

  json materials = json::array({
      {{"name", "painted wall"}, {"albedo", {150, 172}}, {"texture", "painted"}},
      {{"name", "dark furniture"}, {"albedo", {28, 84}}, {"scale", 0.8}},
      {{"name", "night pane"}, {"albedo", {12, 40}}, {"scale", 6.0}},
      {{"name", "poster"}, {"albedo", {20, 100}}, {"scale", 0.5}},
      {{"name", "shadow"}, {"albedo", {66, 100}}, {"texture", "painted"}},
      {{"name", "floor strip"}, {"albedo", {25, 60}}, {"scale", 0.5}},
  });
  // synthetic:building flies across the start room at its corridor door, from 0.6 m off the far
  // wall to 1.3 m short of the door, clear of an ajar leaf (a door approach in a cluttered room).
  const double door_y = sp.north ? cw : 0.0, far_y = sp.north ? sp.area.y1 : sp.area.y0;
  const double toward = sp.north ? -1.0 : 1.0;  // from the far wall towards the door
  const json path = {{"from", {sp.door_x, far_y + 0.6 * toward}},
                     {"to", {sp.door_x, door_y - 1.3 * toward}},
                     {"altitude_m", 1.0},
                     {"altitude_jitter_m", 0.08},
                     {"jitter_stream", 5},
                     {"lateral", {{"axis", {1, 0}}, {"jitter_m", 0.2}, {"jitter_decay", 1.0}}},
                     {"heading", {{"look_at", {sp.door_x, door_y}}, {"wobble", {{"amplitude_deg", 2.5}, {"cycles", 3}}}}}};
  return {
      {"format", "stereohil-scene-1"},
      {"name", "building"},
      {"description", "procedural office floor (seed " + std::to_string(seed) + "): a corridor with " +
                          std::to_string(plans.size()) + " rooms, furniture, clutter and dark distractors"},
      {"materials", materials},
      {"rooms", rooms},
      {"openings", openings},
      {"decals", decals},
      {"boxes", boxes},
      {"path", path},
      {"mission",
       {{"kind", "traversals"},
        {"areas", areas},
        {"time_limit_s", 300},
        {"start",
         {{"room", sp.name},
          {"x_m", {0.5 * sw - 0.2, 0.5 * sw + 0.2}},
          {"y_fraction", {0.45, 0.55}},
          {"face", face},
          {"heading_jitter_rad", 0.25}}}}},
  };
}

}  // namespace stereohil::world
