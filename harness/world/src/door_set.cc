#include "stereohil/world/door_set.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stereohil::world {
namespace {

// Door conditions, then non-door ones (docs/DESIGN.md "Door detector set" gives each range's
// source). The non-door views are imaged like "combined": a false door must not appear under the
// hard conditions either.
const std::vector<DoorSetCondition> kConditions = {
    {"clean", true, "ideal camera, textured walls, 2-4 px bars, near-frontal"},
    {"exposure", true, "gain 0.7-1.3, gamma 0.45, vignetting (the board camera's exposure)"},
    {"noise", true, "pixel noise sigma 2-4, row noise sigma 1-2"},
    {"blur", true, "20 ms exposure while turning 0.8-2 rad/s and pitching up to 1.5 rad/s"},
    {"thin", true, "1-1.5 px frame bars"},
    {"thick", true, "5-6.5 px frame bars"},
    {"angle", true, "seen 30-55 deg off the wall's normal"},
    {"occluded", true, "a box in front covers part of a post (>= 50 % stays visible)"},
    {"clutter", true, "2-4 of posters, cables, shadow bands, dark furniture, skirting next to the door"},
    {"texture-poor", true, "painted walls (smooth, gray 150-172)"},
    {"combined", true, "every effect above drawn at once"},
    {"window", false, "a four-sided window frame, bright or night pane"},
    {"picture", false, "a four-sided picture frame"},
    {"closed-door", false, "a door frame around a closed leaf"},
    {"u-shape", false, "two posts and a bottom bar (a U), no top"},
    {"blank-wall", false, "a wall, textured or painted"},
    {"clutter-only", false, "posters, cables, shadow bands, dark furniture, no door"},
};

// Room A (the camera's) x 0..12, y 0..7; room B behind its north wall, y 7..12; 3 m high. The
// north wall runs from (12, 7) to (0, 7), so a point at x lies at s = 12 - x on it.
constexpr double kRoomW = 12.0, kWallY = 7.0, kBackY = 12.0, kRoomH = 3.0;

struct Looks {
  bool painted = false;  // texture-poor walls
  double bar_px_lo = 2.0, bar_px_hi = 4.0;
  double angle_lo_deg = 0.0, angle_hi_deg = 12.0;
  bool occlude = false;
  int clutter_lo = 0, clutter_hi = 0;
  // Camera model: ideal unless one of these is set.
  bool exposure = false;
  bool noise = false;
  double blur_rate_lo = 0.0, blur_rate_hi = 0.0;  // rad/s, yaw; 0 = a still camera
};

Looks combined_looks(Rng& r) {
  Looks l;
  l.painted = r.uniform() < 0.5;
  l.bar_px_lo = 1.0;
  l.bar_px_hi = 6.5;
  l.angle_hi_deg = 55.0;
  l.occlude = r.uniform() < 0.3;
  l.clutter_lo = 0;
  l.clutter_hi = 3;
  l.exposure = true;
  l.noise = true;
  l.blur_rate_hi = 1.5;
  return l;
}

Looks looks_of(const std::string& c, Rng& r) {
  Looks l;
  if (c == "exposure") l.exposure = true;
  else if (c == "noise") l.noise = true;
  else if (c == "blur") l.blur_rate_lo = 0.8, l.blur_rate_hi = 2.0;
  else if (c == "thin") l.bar_px_lo = 1.0, l.bar_px_hi = 1.5;
  else if (c == "thick") l.bar_px_lo = 5.0, l.bar_px_hi = 6.5;
  else if (c == "angle") l.angle_lo_deg = 30.0, l.angle_hi_deg = 55.0;
  else if (c == "occluded") l.occlude = true;
  else if (c == "clutter") l.clutter_lo = 2, l.clutter_hi = 4;
  else if (c == "texture-poor") l.painted = true;
  else if (c != "clean") l = combined_looks(r);  // "combined" and every non-door condition
  return l;
}

int draw_int(Rng& r, int lo, int hi) {
  return lo + static_cast<int>(std::floor(r.uniform() * (hi - lo + 1)));
}

struct Materials {
  int painted, dark_furniture, poster, shadow, strip;
};

// The building's dark distractors and painted wall (docs/DESIGN.md "Honest simulation").
Materials add_materials(Scene& s) {
  Materials m{};
  m.painted = s.add_material({150, 172, 1.0f, "painted wall", Material::Texture::kPainted});
  m.dark_furniture = s.add_material({28, 84, 0.8f, "dark furniture"});
  m.poster = s.add_material({20, 100, 0.5f, "poster"});
  m.shadow = s.add_material({66, 100, 1.0f, "shadow", Material::Texture::kPainted});
  m.strip = s.add_material({25, 60, 0.5f, "floor strip"});
  return m;
}

// Clutter next to an opening spanning s0..s1 on the north wall (outer bar edges), or around s0..s1
// on a wall without a door. Each item is kept clear of the frame's own bars, as furniture stands
// beside a door rather than in it.
void add_clutter(Scene& s, const Materials& m, int wall, double s0, double s1, int count, Rng& r,
                 nlohmann::json* drawn) {
  nlohmann::json items = nlohmann::json::array();
  for (int i = 0; i < count; ++i) {
    const int kind = draw_int(r, 0, 4);
    const bool left_of = r.uniform() < 0.5;  // toward smaller s
    const double gap = r.uniform(0.02, 0.4);
    auto place = [&](double w) {
      const double a = left_of ? s0 - gap - w : s1 + gap;
      return std::clamp(a, 0.05, kRoomW - 0.05 - w);
    };
    nlohmann::json it;
    switch (kind) {
      case 0: {  // poster
        const double w = r.uniform(0.3, 0.7), h = r.uniform(0.4, 0.9), b = r.uniform(0.7, 1.3);
        const double a = place(w);
        s.add_decal(wall, {a, b, a + w, b + h}, m.poster);
        it = {{"kind", "poster"}, {"s", a}, {"width_m", w}, {"height_m", h}, {"bottom_m", b}};
        break;
      }
      case 1: {  // cable down the wall
        const double w = r.uniform(0.01, 0.025), top = r.uniform(0.6, 1.6);
        const double a = place(w);
        s.add_decal(wall, {a, 0.0, a + w, top}, m.strip);
        it = {{"kind", "cable"}, {"s", a}, {"width_m", w}, {"top_m", top}};
        break;
      }
      case 2: {  // shadow band, floor to ceiling; may reach under the frame (the bars stay on top)
        const double w = r.uniform(0.3, 1.0);
        const double a = std::clamp(left_of ? s0 - w + r.uniform(0.0, 0.3) : s1 - r.uniform(0.0, 0.3), 0.0, kRoomW - w);
        s.add_decal(wall, {a, 0.0, a + w, kRoomH}, m.shadow);
        it = {{"kind", "shadow-band"}, {"s", a}, {"width_m", w}};
        break;
      }
      case 3: {  // dark furniture against the wall
        const double w = r.uniform(0.4, 0.9), d = r.uniform(0.35, 0.5), h = r.uniform(0.7, 1.3);
        const double a = place(w);
        const double x = kRoomW - (a + 0.5 * w);  // s -> x on the north wall
        s.add_box({x, kWallY - 0.5 * d - 0.01, 0.0}, w, d, h, 0.0, m.dark_furniture, "dark furniture");
        it = {{"kind", "dark-furniture"}, {"s", a}, {"width_m", w}, {"depth_m", d}, {"height_m", h}};
        break;
      }
      default: {  // dark skirting board along the wall
        const double h = r.uniform(0.05, 0.12);
        s.add_decal(wall, {0.0, 0.0, kRoomW, h}, m.strip);
        it = {{"kind", "skirting"}, {"height_m", h}};
        break;
      }
    }
    items.push_back(it);
  }
  (*drawn)["clutter"] = items;
}

SensorModel sensor_of(const Looks& l, Rng& r, nlohmann::json* drawn) {
  SensorModel m = SensorModel::ideal();
  if (l.exposure) {
    const SensorModel b = SensorModel::board();
    const double g = r.uniform(b.gain_min, b.gain_max);
    m.gain_min = m.gain_max = g;
    m.gamma = b.gamma;
    m.vignetting_corner = b.vignetting_corner;
    m.lr_gain_mismatch = b.lr_gain_mismatch;
    m.max_vertical_shift_px = b.max_vertical_shift_px;
    (*drawn)["gain"] = g;
  }
  if (l.noise) {
    m.noise_sigma = r.uniform(2.0, 4.0);
    m.row_noise_sigma = r.uniform(1.0, 2.0);
    (*drawn)["noise_sigma"] = m.noise_sigma;
    (*drawn)["row_noise_sigma"] = m.row_noise_sigma;
  }
  if (l.blur_rate_hi > 0) m.exposure_s = SensorModel::board().exposure_s;
  return m;
}

}  // namespace

const std::vector<DoorSetCondition>& door_set_conditions() { return kConditions; }

DoorSetItem make_door_set_item(std::uint32_t seed, std::size_t condition, int k) {
  if (condition >= kConditions.size()) throw std::invalid_argument("door set: unknown condition index");
  const DoorSetCondition& cond = kConditions[condition];
  const std::string cname = cond.name;
  // A view is redrawn (next attempt) only when its label would be undefined; every attempt draws
  // from its own stream, so item k never depends on another item.
  for (int attempt = 0; attempt < 64; ++attempt) {
    Rng r(hash_mix(seed, 0x444F4F52 /* "DOOR" */, condition, (static_cast<std::uint64_t>(k) << 8) | attempt));
    nlohmann::json drawn;
    const Looks l = looks_of(cname, r);
    drawn["painted_walls"] = l.painted;

    Scene scene(static_cast<std::uint32_t>(hash_mix(seed, condition, k, attempt)));
    const Materials mat = add_materials(scene);
    const int wall_mat = l.painted ? mat.painted : int(Surface::kWall);
    const RoomWalls a = scene.add_room(0, 0, kRoomW, kWallY, kRoomH, "room A", 0, wall_mat);
    scene.add_room(0, kWallY, kRoomW, kBackY, kRoomH, "room B", Scene::kSkipSouth, wall_mat);
    const int wall = a.north;

    // The thing on the wall, centred at x_c; distance and view angle of the camera to it.
    const double x_c = r.uniform(5.0, 7.0);
    const double cs = kRoomW - x_c;
    const double dist = r.uniform(2.8, 5.0);
    const double angle = (r.uniform() < 0.5 ? -1.0 : 1.0) * r.uniform(l.angle_lo_deg, l.angle_hi_deg) * kPi / 180.0;
    const double bar_px = r.uniform(l.bar_px_lo, l.bar_px_hi);
    // Bar width in metres that appears bar_px wide at `dist` seen frontally.
    const double bar = bar_px * dist / board::kFocalPx;
    drawn["distance_m"] = dist;
    drawn["view_angle_deg"] = angle * 180.0 / kPi;
    drawn["bar_px"] = bar_px;
    drawn["bar_m"] = bar;
    double span0 = cs, span1 = cs;  // outer extent along the wall, for clutter
    if (cname == "window") {
      const double w = r.uniform(0.8, 1.4), h = r.uniform(0.9, 1.3), sill = r.uniform(0.8, 1.0);
      const bool night = r.uniform() < 0.4;
      const int pane = night ? scene.add_material({12, 40, 6.0f, "night pane"}) : int(Surface::kGlass);
      scene.add_window(wall, cs, sill, w, h, bar, "window", pane);
      drawn["object"] = {{"kind", night ? "window (night pane)" : "window"}, {"width_m", w}, {"height_m", h}, {"sill_m", sill}};
      span0 = cs - 0.5 * w - bar, span1 = cs + 0.5 * w + bar;
    } else if (cname == "picture") {
      const double w = r.uniform(0.4, 1.0), h = r.uniform(0.5, 1.0), b = r.uniform(0.9, 1.3);
      scene.add_picture(wall, cs, b, w, h, bar, "picture");
      drawn["object"] = {{"kind", "picture"}, {"width_m", w}, {"height_m", h}, {"bottom_m", b}};
      span0 = cs - 0.5 * w - bar, span1 = cs + 0.5 * w + bar;
    } else if (cname == "u-shape") {
      const double w = r.uniform(0.6, 1.0), h = r.uniform(0.6, 1.2), b = r.uniform(0.3, 0.8);
      const int bm = int(Surface::kFrameBar);
      scene.add_decal(wall, {cs - 0.5 * w - bar, b - bar, cs - 0.5 * w, b + h}, bm);
      scene.add_decal(wall, {cs + 0.5 * w, b - bar, cs + 0.5 * w + bar, b + h}, bm);
      scene.add_decal(wall, {cs - 0.5 * w, b - bar, cs + 0.5 * w, b}, bm);
      drawn["object"] = {{"kind", "u-shape"}, {"width_m", w}, {"height_m", h}, {"bottom_m", b}};
      span0 = cs - 0.5 * w - bar, span1 = cs + 0.5 * w + bar;
    } else if (cname == "blank-wall" || cname == "clutter-only") {
      drawn["object"] = {{"kind", "none"}};
      span0 = cs - 0.4, span1 = cs + 0.4;
    } else {
      // An open door (or a closed one) of an office building's sizes (scenes/README.md).
      const double w = r.uniform(0.75, 1.0), h = r.uniform(1.95, 2.1);
      if (cname == "closed-door") scene.add_closed_door(wall, cs, w, h, bar, "closed door");
      else scene.add_open_door(wall, cs, w, h, bar, "door");
      drawn["object"] = {{"kind", cname == "closed-door" ? "closed door" : "open door"}, {"width_m", w}, {"height_m", h}};
      span0 = cs - 0.5 * w - bar, span1 = cs + 0.5 * w + bar;
    }
    int clutter = draw_int(r, l.clutter_lo, l.clutter_hi);
    if (cname == "clutter-only") clutter = draw_int(r, 2, 4);
    add_clutter(scene, mat, wall, span0, span1, clutter, r, &drawn);

    // The camera: at `dist` from the object, `angle` off the wall's normal, at the DelFly's flight
    // altitude band, looking at it with a pointing error; small pitch and roll of flapping flight.
    Pose pose;
    const double z_cam = r.uniform(0.9, 1.3);
    pose.position = {x_c - dist * std::sin(angle), kWallY - dist * std::cos(angle), z_cam};
    const double look = std::atan2(kWallY - pose.position.y, x_c - pose.position.x);
    pose.yaw = look + r.uniform(-0.25, 0.25);
    pose.pitch = r.uniform(-0.05, 0.08);
    pose.roll = r.uniform(-0.05, 0.05);
    drawn["camera"] = {{"x", pose.position.x}, {"y", pose.position.y}, {"z", z_cam},
                       {"yaw", pose.yaw}, {"pitch", pose.pitch}, {"roll", pose.roll}};
    if (l.occlude) {
      // A box between the camera and the door, in front of one post's lower part.
      const double side = r.uniform() < 0.5 ? -1.0 : 1.0;
      const double off = r.uniform(0.4, 1.4);  // from the wall toward the camera
      const Vec3 toward = normalized(Vec3{pose.position.x - x_c, pose.position.y - kWallY, 0.0});
      const double lateral = side * r.uniform(0.35, 0.6);
      const Vec3 c{x_c + lateral + off * toward.x, kWallY + off * toward.y, 0.0};
      const double bw = r.uniform(0.4, 0.7), bh = r.uniform(0.6, 1.1);
      const bool dark = r.uniform() < 0.5;
      scene.add_box(c, bw, bw, bh, r.uniform(0.0, kPi), dark ? mat.dark_furniture : int(Surface::kBox), "occluder");
      drawn["occluder"] = {{"x", c.x}, {"y", c.y}, {"size_m", bw}, {"height_m", bh}, {"dark", dark}};
    }

    RenderOptions opt;
    opt.sensor = sensor_of(l, r, &drawn);
    Pose previous = pose;
    if (opt.sensor.exposure_s > 0) {
      const double yaw_rate = (r.uniform() < 0.5 ? -1.0 : 1.0) * r.uniform(l.blur_rate_lo, l.blur_rate_hi);
      const double pitch_rate = r.uniform(-1.5, 1.5);
      previous.yaw -= yaw_rate * board::kFramePeriodS;
      previous.pitch -= pitch_rate * board::kFramePeriodS;
      drawn["blur"] = {{"exposure_s", opt.sensor.exposure_s}, {"yaw_rate", yaw_rate}, {"pitch_rate", pitch_rate}};
    }
    const std::uint32_t render_seed = static_cast<std::uint32_t>(hash_mix(seed, 0x52454E44 /* "REND" */, condition, k));
    Renderer ren(scene, CameraModel{}, opt, render_seed);
    const bool moving = opt.sensor.exposure_s > 0;
    RenderedPair pair = ren.render_frame(pose, static_cast<std::uint64_t>(k), moving ? &previous : nullptr);

    // The label must be defined: a door wholly in view and at least half visible (otherwise the
    // detector may report it or not, doors_to_detect()); a non-door's object wholly in view.
    const std::vector<frame::DoorTruth> doors = doors_to_detect(pair.truth);
    bool ok = true;
    if (cond.door) {
      ok = doors.size() == 1 && doors[0].must_detect;
    } else {
      ok = doors.empty();
      for (const ObjectTruth& t : pair.truth.frames) ok = ok && t.in_view;
    }
    if (!ok) continue;
    if (cond.door && l.occlude) drawn["visible"] = pair.truth.frames[0].visible;
    drawn["attempt"] = attempt;
    DoorSetItem item;
    item.id = cname + "-" + std::to_string(k);
    item.condition = condition;
    item.has_door = cond.door;
    item.pair = std::move(pair);
    item.doors = doors;
    item.drawn = std::move(drawn);
    return item;
  }
  throw std::runtime_error("door set: no view with a defined label for " + cname + "-" + std::to_string(k));
}

std::vector<DoorSetItem> make_door_set(std::uint32_t seed, int per_condition, int combined_factor) {
  std::vector<DoorSetItem> set;
  for (std::size_t c = 0; c < kConditions.size(); ++c) {
    const int n = std::string(kConditions[c].name) == "combined" ? per_condition * combined_factor : per_condition;
    for (int k = 0; k < n; ++k) set.push_back(make_door_set_item(seed, c, k));
  }
  return set;
}

}  // namespace stereohil::world
