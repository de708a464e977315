#include "stereohil/core/droplet.h"

#include "stereohil/core/fmath.h"

namespace stereohil::core {
namespace {

constexpr float kCx = 0.5f * static_cast<float>(kWidth - 1);   // 63.5
constexpr float kCy = 0.5f * static_cast<float>(kHeight - 1);  // 47.5
constexpr float kHuge = 1.0e9f;

// Far crossing (Z) of the ray Z * (a, 1) with the disk of radius rad at (cx, cz); 0 if none ahead.
float disk_far(float a, float cx, float cz, float rad) {
  const float n = 1.0f + a * a;
  const float k = a * cx + cz;
  const float c = cx * cx + cz * cz - rad * rad;
  const float disc = k * k - n * c;
  if (disc < 0.0f) return 0.0f;
  const float z = (k + sqrt_f(disc)) / n;
  return z > 0.0f ? z : 0.0f;
}

}  // namespace

namespace {

// Horizontal extent of the droplet along the ray through column u (depends on u only).
float horizontal_exit_depth(const Params& p, float u, int dir) {
  const float a = (u - kCx) / p.focal_px;
  const float r = p.speed_mps / p.avoid_rate_rps;
  const float rad = r + p.margin_m;
  const float dr = p.speed_mps * p.reaction_time_s;
  const float m = p.margin_m;
  const float side = dir >= 0 ? -1.0f : 1.0f;  // left turn: centre at negative x

  float zh = disk_far(a, side * r, dr, rad);
  // Capsule around the straight segment: its two end disks and the slab between them.
  zh = fmax_f(zh, disk_far(a, 0.0f, 0.0f, m));
  zh = fmax_f(zh, disk_far(a, 0.0f, dr, m));
  const float aa = fabs_f(a);
  const float slab = aa > 0.0f ? fmin_f(dr, m / aa) : dr;
  return fmax_f(zh, slab);
}

// Vertical limit |y| <= half_height along the ray through row v (depends on v only).
float vertical_exit_depth(const Params& p, float v) {
  const float bb = fabs_f((v - kCy) / p.focal_px);
  return bb > 0.0f ? p.half_height_m / bb : kHuge;
}

// A disparity value d >= 0 (kDisparityScale units) as a table threshold: rounded, below kDropletNever.
std::uint16_t threshold_of_value(float d) {
  return d >= 65534.0f ? static_cast<std::uint16_t>(65534) : static_cast<std::uint16_t>(round_to_int(d));
}

std::uint16_t threshold_of_depth(float fb, float z) {
  if (!(z > 0.0f)) return kDropletNever;
  return threshold_of_value(fb / z);
}

}  // namespace

float droplet_exit_depth(const Params& p, float u, float v, int dir) {
  return fmin_f(horizontal_exit_depth(p, u, dir), vertical_exit_depth(p, v));
}

// Z_exit(u, v) = min(Zh(u), Zv(v)) and f*B/Z then rounding are monotone, so the full per-pixel
// threshold is exactly max(column[u], row[v]): 448 bytes instead of 24 KiB, bit-identical.
void build_droplet_table(const Params& p, DropletTable* table) {
  const float fb = p.focal_px * p.baseline_m * static_cast<float>(kDisparityScale);
  for (int x = 0; x < kWidth; ++x) {
    table->column[x] = threshold_of_depth(fb, horizontal_exit_depth(p, static_cast<float>(x), 1));
  }
  for (int y = 0; y < kHeight; ++y) {
    table->row[y] = threshold_of_depth(fb, vertical_exit_depth(p, static_cast<float>(y)));
  }
}

void build_path_table(const Params& p, DropletTable* table) {
  const float scale = static_cast<float>(kDisparityScale);
  const float reach = p.speed_mps * p.reaction_time_s + p.speed_mps / p.avoid_rate_rps + p.margin_m;
  const std::uint16_t near = threshold_of_depth(p.focal_px * p.baseline_m * scale, reach);
  for (int x = 0; x < kWidth; ++x) {
    // |X| < margin  <=>  d > |u - cx| * B / margin; no tube at all with a zero margin.
    const float lateral = fabs_f(static_cast<float>(x) - kCx) * p.baseline_m * scale;
    const std::uint16_t t = p.margin_m > 0.0f ? threshold_of_value(lateral / p.margin_m) : kDropletNever;
    table->column[x] = t > near ? t : near;
  }
  for (int y = 0; y < kHeight; ++y) {
    table->row[y] = threshold_of_value(fabs_f(static_cast<float>(y) - kCy) * p.baseline_m * scale / p.half_height_m);
  }
}

float find_free_gap(const DisparityMap& map, const DropletTable& band, std::uint16_t near_threshold) {
  std::uint16_t matches[kGapBins] = {};
  std::uint16_t near[kGapBins] = {};
  for (int y = 0; y < kHeight; ++y) {
    const std::uint16_t* drow = map.value + y * kWidth;
    const std::uint32_t row_t = band.row[y];
    for (int b = 0; b < kGapBins; ++b) {
      for (int x = b * kGapBinPx; x < (b + 1) * kGapBinPx; x += 4) {
        std::uint32_t w[2];
        __builtin_memcpy(w, drow + x, 8);
        if ((w[0] | w[1]) == 0) continue;  // the map is sparse
        for (int k = 0; k < 4; ++k) {
          const std::uint32_t d = (w[k >> 1] >> (16 * (k & 1))) & 0xFFFFu;
          if (d <= row_t) continue;  // no match (d = 0), or above / below the band
          ++matches[b];
          if (d > near_threshold) ++near[b];
        }
      }
    }
  }
  const auto free_bin = [&](int i) { return matches[i] >= kGapMinMatches && near[i] <= kGapNearTolerance; };
  int best_len = 0;
  float best_centre = kNoGap;
  constexpr float kMid = 0.5f * static_cast<float>(kGapBins - 1);
  for (int b = 0; b < kGapBins;) {
    if (!free_bin(b)) {
      ++b;
      continue;
    }
    int e = b;
    while (e + 1 < kGapBins && free_bin(e + 1)) ++e;
    const int len = e - b + 1;
    const float centre = 0.5f * static_cast<float>(b + e);
    if (len >= kGapMinBins &&
        (len > best_len || (len == best_len && fabs_f(centre - kMid) < fabs_f(best_centre - kMid)))) {
      best_len = len;
      best_centre = centre;
    }
    b = e + 1;
  }
  if (best_len == 0) return kNoGap;
  return best_centre * static_cast<float>(kGapBinPx) + 0.5f * static_cast<float>(kGapBinPx - 1);
}

void Droplet::configure(const Params& p) {
  build_droplet_table(p, &table_);
  build_path_table(p, &path_table_);
  const float escape_diameter = 2.0f * (p.speed_mps / p.avoid_rate_rps + p.margin_m);
  gap_threshold_ = threshold_of_depth(p.focal_px * p.baseline_m * static_cast<float>(kDisparityScale), escape_diameter);
  gap_gain_ = p.heading_gain_per_s;
  focal_ = p.focal_px;
  avoid_rate_ = p.avoid_rate_rps;
  max_rate_ = p.max_turn_rate_rps;
  const float half_fov = atan2_f(0.5f * static_cast<float>(kWidth), p.focal_px);
  const int frames = round_to_int(half_fov / p.avoid_rate_rps / p.frame_period_s);
  escalate_frames_ = static_cast<std::uint16_t>(frames < 1 ? 1 : (frames > 65535 ? 65535 : frames));
  inside_threshold_ = p.inside_threshold;
  min_side_matches_ = p.min_side_matches;
  clear_frames_ = p.clear_frames;
  reset();
}

void Droplet::reset() {
  phase_ = proto::DropletPhase::kStraight;
  dir_ = 1;
  clear_count_ = 0;
  occupied_streak_ = 0;
  path_ = PathPoints{};
  gap_column_ = kNoGap;
}

float Droplet::gap_turn_rate(float column) const {
  return clamp_f(-gap_gain_ * atan2_f(column - kCx, focal_), -max_rate_, max_rate_);
}

std::uint16_t Droplet::threshold(int x, int y) const {
  const int tx = dir_ >= 0 ? x : kWidth - 1 - x;
  return table_.at(tx, y);
}

static_assert(kWidth % 4 == 0, "rows are tested four entries at a time");

namespace {

// Tallies of one image half.
struct Counts {
  int matches = 0;
  int inside = 0;  // inside the droplet
  int path = 0;    // inside the straight-path tube
};

// One entry: a match; inside the droplet when above max(column, row) of its table, and in the
// path tube when above max(column, row) of the path table.
inline void count_entry(std::uint32_t d, std::uint32_t col_t, std::uint32_t row_t, std::uint32_t path_col_t,
                        std::uint32_t path_row_t, Counts* c) {
  if (d == 0) return;
  ++c->matches;
  if (d > row_t && d > col_t) ++c->inside;
  if (d > path_row_t && d > path_col_t) ++c->path;
}

// Entries kX0 .. kX0 + 63 of row y (one image half; the half is a template argument so the call
// keeps to the five register arguments, without a stack push). The map is sparse (about 12 % of the pixels on textured scenes),
// so four entries are first tested as two words; the path tube is tested in the same pass, which
// costs the board about a tenth of a second pass over the map.
template <bool kMirrored, int kX0>
inline void count_span(const std::uint16_t* drow, const DropletTable& table, const DropletTable& path, int y,
                       Counts* out) {
  Counts c = *out;
  const std::uint32_t row_t = table.row[y];
  const std::uint32_t path_row_t = path.row[y];
  for (int x = kX0; x < kX0 + kWidth / 2; x += 4) {
    std::uint32_t w0;
    std::uint32_t w1;
    __builtin_memcpy(&w0, drow + x, 4);
    __builtin_memcpy(&w1, drow + x + 2, 4);
    if ((w0 | w1) == 0) continue;
    const std::uint16_t* t = table.column + (kMirrored ? kWidth - 4 - x : x);
    const std::uint16_t* q = path.column + x;
    count_entry(w0 & 0xFFFFu, t[kMirrored ? 3 : 0], row_t, q[0], path_row_t, &c);
    count_entry(w0 >> 16, t[kMirrored ? 2 : 1], row_t, q[1], path_row_t, &c);
    count_entry(w1 & 0xFFFFu, t[kMirrored ? 1 : 2], row_t, q[2], path_row_t, &c);
    count_entry(w1 >> 16, t[kMirrored ? 0 : 3], row_t, q[3], path_row_t, &c);
  }
  *out = c;
}

// Counts per image half (x < 64 | x >= 64); the turn direction picks the droplet table's
// orientation once per frame, not per match (the path tube does not depend on it).
template <bool kMirrored>
void count_matches(const DisparityMap& map, const DropletTable& table, const DropletTable& path, Counts* left,
                   Counts* right) {
  Counts l;
  Counts r;
  for (int y = 0; y < kHeight; ++y) {
    const std::uint16_t* drow = map.value + y * kWidth;
    count_span<kMirrored, 0>(drow, table, path, y, &l);
    count_span<kMirrored, kWidth / 2>(drow, table, path, y, &r);
  }
  *left = l;
  *right = r;
}

}  // namespace

proto::DropletOutput Droplet::update(const DisparityMap& map) {
  Counts l;
  Counts r;
  if (dir_ < 0) {
    count_matches<true>(map, table_, path_table_, &l, &r);
  } else {
    count_matches<false>(map, table_, path_table_, &l, &r);
  }
  const int inside = l.inside + r.inside;
  const int left = l.matches;
  const int right = r.matches;
  path_.left = static_cast<std::uint16_t>(l.path);
  path_.right = static_cast<std::uint16_t>(r.path);

  const bool low_texture = left < min_side_matches_ || right < min_side_matches_;
  const bool occupied = inside > inside_threshold_ || low_texture;
  if (occupied) {
    phase_ = proto::DropletPhase::kAvoiding;
    clear_count_ = 0;
    if (occupied_streak_ < 65535) ++occupied_streak_;
  } else {
    occupied_streak_ = 0;
    if (phase_ != proto::DropletPhase::kStraight) {
      if (clear_count_ < 255) ++clear_count_;
      phase_ = clear_count_ >= clear_frames_ ? proto::DropletPhase::kStraight
                                             : proto::DropletPhase::kClearing;
    }
  }

  gap_column_ = occupied && !low_texture ? find_free_gap(map, table_, gap_threshold_) : kNoGap;
  if (gap_column_ != kNoGap) occupied_streak_ = 0;

  proto::DropletOutput o;
  o.phase = phase_;
  o.turn_direction = dir_;
  const float rate = occupied_streak_ >= escalate_frames_ ? max_rate_ : avoid_rate_;
  o.turn_rate_rps = phase_ == proto::DropletPhase::kStraight ? 0.0f : static_cast<float>(dir_) * rate;
  if (gap_column_ != kNoGap) {
    o.turn_rate_rps = gap_turn_rate(gap_column_);
  }
  o.low_texture = low_texture ? 1 : 0;
  o.points_inside = static_cast<std::uint16_t>(inside);
  o.matches_left = static_cast<std::uint16_t>(left);
  o.matches_right = static_cast<std::uint16_t>(right);
  return o;
}

}  // namespace stereohil::core
