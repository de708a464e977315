// Droplet obstacle avoidance (docs/DESIGN.md "Droplet"; Tijmons et al., IEEE T-RO 33(4), 2017).
//
// Geometry (horizontal plane seen from above, camera frame: x to the right, z forward along the
// flight direction, camera at the origin; y down):
//   r = speed_mps / avoid_rate_rps         radius of the escape turn
//   R = r + margin_m                       radius that must be obstacle-free
//   D = speed_mps * reaction_time_s        straight path flown before the turn takes effect
// The escape turn (current turn direction s, +1 = left / counter-clockwise seen from above)
// starts at (0, D) and follows the circle centred at C = (-s * r, D). The droplet is the union of
//   - the disk of radius R around C (the whole escape circle plus the margin), and
//   - the capsule of radius margin_m around the straight segment (0,0)-(0,D),
// limited vertically to |y| <= half_height_m. With the defaults (0.7 m/s, 1 rad/s, 0.3 m, 0.4 s)
// r = 0.7, R = 1.0, D = 0.28: the droplet reaches D + R = 1.28 m ahead, on the turn side.
//
// Per pixel (u, v) the ray is Z * (a, b, 1) with a = (u - 63.5) / f, b = (v - 47.5) / f (principal
// point at the image centre, which makes the right-turn table the exact mirror u -> 127 - u of the
// left-turn one, so one table serves both directions). Both pieces are convex and contain the
// origin, so along the ray the droplet is [0, Z_exit) with
//   Z_exit = min(farthest crossing of disk or capsule, half_height_m / |b|)
// (should the ray leave the capsule and re-enter the disk, the gap counts as inside:
// conservative). The stored threshold is f * B / Z_exit in disparity units (kDisparityScale),
// rounded to nearest; a matched point lies inside the droplet when its disparity value is
// strictly greater. A ray that never sees the droplet stores kDropletNever.
//
// Decision per frame: points_inside > inside_threshold, or fewer than min_side_matches matches in
// either image half (x < 64 | x >= 64) -> AVOIDING: turn at s * avoid_rate_rps. When the droplet
// is clear again the phase is CLEARING (still turning) until clear_frames consecutive clear frames
// have been seen; the frame that completes them reports STRAIGHT with rate 0 (clear_frames = 0 or
// 1: straight on the first clear frame). The turn direction starts at +1 (left) and is kept:
// escaping always to the same side means the circle that was checked is the one that is flown.
//
// Escalation: the droplet clears within the turn through half the field of view (atan(64 / f),
// 0.50 rad) when the checked circle is free. Still occupied after that many frames at
// avoid_rate_rps (round(atan(64 / f) / avoid_rate_rps / frame_period_s), 13 by default), the
// circle is blocked (a room or corridor narrower than the escape circle, an obstacle beside the
// vehicle that the camera never saw), so from that frame on the turn goes at max_turn_rate_rps,
// the airframe's fastest, whose circle is the smallest there is. Any clear frame ends it.
//
// Free gap (issue 14): an occupied droplet (not for lack of texture) first looks for a direction
// seen free. The map is cut into kGapBins columns of 16 px; a bin is free when it holds at least
// kGapMinMatches matches within the droplet's height band (|Y| < half_height_m) and at most
// kGapNearTolerance of them nearer than the escape circle's diameter 2 R (2.0 m by default).
// The widest run of at least kGapMinBins free bins wins (ties: the one nearer the image centre),
// and the turn rate steers at its centre column u: -heading_gain_per_s * atan((u - 63.5) / f),
// limited to max_turn_rate_rps. Only without such a gap does the escape turn fly. A gap frame
// is no frame of a blocked circle, so it restarts the escalation count. In a corridor or room
// narrower than the escape circle the circle can never clear, but the way along the corridor or
// through a door can be seen free (docs/DESIGN.md "Droplet", "Where the core meets its limits").
//
// Path points: matches in the tube the vehicle flies when it holds its heading: |X| < margin_m
// sideways, |Y| < half_height_m, Z < D + R (the droplet's reach). X = (u - 63.5) * B / d and
// Y = (v - 47.5) * B / d need no division per match: the tube is again max(column[u], row[v])
// of a table (path_table()). Counted per image half; the controller steers away from them while
// the droplet is off (TRACK_DOOR, TRAVERSE: a door post, a wall behind the door).
#pragma once
#include <cstdint>

#include "stereohil/core/image.h"
#include "stereohil/core/params.h"
#include "stereohil/core/stereo.h"

namespace stereohil::core {

constexpr std::uint16_t kDropletNever = 0xFFFF;

// For turn direction +1 (left); mirrored u -> 127 - u for -1. The horizontal bound of the
// droplet depends only on the column and the vertical one only on the row, so the per-pixel
// threshold is max(column[u], row[v]) (see build_droplet_table).
struct DropletTable {
  std::uint16_t column[kWidth];
  std::uint16_t row[kHeight];
  std::uint16_t at(int x, int y) const { return column[x] > row[y] ? column[x] : row[y]; }
};

// Depth (m, along the optical axis) at which the ray through pixel (u, v) leaves the droplet for
// turn direction `dir` (+1 / -1); 0 when the ray never enters it. Exposed for tests and tools.
float droplet_exit_depth(const Params& p, float u, float v, int dir);

// p must be valid (validate()).
void build_droplet_table(const Params& p, DropletTable* table);

// Matches inside the straight-path tube, per image half (x < 64 | x >= 64).
struct PathPoints {
  std::uint16_t left = 0;
  std::uint16_t right = 0;
};

// The path tube's table (p valid): in the tube when the disparity value is strictly greater than
// max(column[u], row[v]).
void build_path_table(const Params& p, DropletTable* table);

constexpr int kGapBins = 8;
constexpr int kGapBinPx = kWidth / kGapBins;
static_assert(kGapBinPx % 4 == 0, "bins are scanned four entries at a time");
constexpr int kGapMinMatches = 3;     // fewer: nothing is known there (no texture, or nearer than the search reaches)
constexpr int kGapNearTolerance = 2;  // isolated false matches a free bin may hold
constexpr int kGapMinBins = 2;        // 32 px = 0.27 rad: 0.55 m at 2 m, the 0.28 m airframe with room
constexpr float kNoGap = -1.0f;

// Centre column (px, 0..127) of the widest free run of bins, or kNoGap. A match counts when its
// disparity value is above band.row[y] (inside the droplet's height band; the row half of a
// droplet table) and is near when above near_threshold.
float find_free_gap(const DisparityMap& map, const DropletTable& band, std::uint16_t near_threshold);

class Droplet {
 public:
  void configure(const Params& p);  // p must be valid; builds the table, resets the state
  void reset();
  proto::DropletOutput update(const DisparityMap& map);

  const DropletTable& table() const { return table_; }
  const DropletTable& path_table() const { return path_table_; }
  // This frame's path points (update() counts them).
  PathPoints path_points() const { return path_; }
  // Occupied frames after which the turn escalates to max_turn_rate_rps.
  std::uint16_t escalate_frames() const { return escalate_frames_; }
  // This frame's free gap (centre column, px) when the droplet steers at one, else kNoGap.
  float gap_column() const { return gap_column_; }
  // Disparity value of a point at the escape circle's diameter 2 R: nearer is not free.
  std::uint16_t gap_threshold() const { return gap_threshold_; }
  // The turn rate that steers at a free gap centred on `column` (px).
  float gap_turn_rate(float column) const;
  // Threshold of pixel (x, y) for the current turn direction.
  std::uint16_t threshold(int x, int y) const;

 private:
  DropletTable table_{};
  DropletTable path_table_{};
  float avoid_rate_ = 1.0f;
  float max_rate_ = 1.8f;
  std::uint16_t escalate_frames_ = 13;
  std::uint16_t occupied_streak_ = 0;
  PathPoints path_;
  float gap_column_ = kNoGap;
  std::uint16_t gap_threshold_ = 0;
  float gap_gain_ = 2.0f;
  float focal_ = 116.9f;
  std::uint16_t inside_threshold_ = 0;
  std::uint16_t min_side_matches_ = 0;
  std::uint8_t clear_frames_ = 0;
  proto::DropletPhase phase_ = proto::DropletPhase::kStraight;
  std::int8_t dir_ = 1;
  std::uint8_t clear_count_ = 0;
};

}  // namespace stereohil::core
