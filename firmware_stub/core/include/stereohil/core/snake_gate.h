// Snake-gate detector (docs/DESIGN.md "Snake-gate"; Scheper et al., ICRA 2018) and door filters ("Door filters").
//
// Coordinates: pixels, origin at the top-left pixel centre, x right, y down.
//
// The colour range is gray_min..gray_max, or with gray_ratio_q8 != 0 follows the image per 8 x 8
// block (colour_range, below). One search from a random in-range sample (none from a sample with
// in-range pixels 7 px away on all four sides: it lies inside a filled area):
//  1. snake along the first side (vertical first; if that side or anything after it fails, the
//     same sample is retried with a horizontal first side) to both extremities;
//  2. from both extremities snake perpendicular, both ways; the way with the longer reach is the
//     side the shape lies on; each perpendicular side counts if it is >= min_side_px long;
//  3. from the far end(s) of the perpendicular side(s) snake the closing side, parallel to the
//     first; at least two sides are required;
//  4. each side found is re-measured across its bar at rows/columns of its middle part and fitted
//     with a line through the centre of the bar (the snake runs along the bar's OUTER edge, which
//     made the reference's half width ~1 px too large). Corners are the intersections of adjacent
//     side lines; where a side is missing, the corner is the end of the neighbouring side (a door
//     without a bottom ends where its posts end); a corner with neither neighbour is completed as
//     a parallelogram;
//  5. rectangle fit: centre = mean of the corners, theta = mean direction of the sides, half
//     width/height = half the mean side lengths; fitness = share of in-range pixels on the
//     rectangle's border (one sample per pixel of perimeter). Candidates with fitness > f_min are
//     kept; a candidate whose centre lies inside a gate already kept replaces it only if fitter
//     (so one frame never reports the same gate twice).
// Sampling ends after n_samples samples, n_max_gates gates, or kMaxPixelTests pixel tests.
// Samples falling inside a kept gate (its rectangle grown by the bar half-thickness + 1.5 px,
// corners in TL, TR, BR, BL order, a proper convex-polygon test) are skipped without a search.
//
// Snake neighbour order (docs/DESIGN.md "Snake-gate"), going up (dy < 0):
//   (0,-1), (0,-2), (+1,-1), (-1,-1), (+1,-2), (-1,-2), (+2,-2), (-2,-2), then the straight
//   jumps (0,-3), (0,-4) over the gaps of thin or blurred bars, then a straddled pair one step
//   straight ahead (two half-covered pixels as dark below their flanks as one in-range pixel)
// going down: the same with dy negated; going left/right: the up/down lists transposed
// ((dx,dy) -> (dy,dx)). The first in-range, in-image neighbour is taken; the snake stops when none
// is. The secondary offset is therefore always tried + before -.
//
// Door (§3.4): sides == door_sides, no bottom side unless door_sides == 4 (for 3: exactly the two
// posts and the top; a bottom side whose line runs on past a bottom corner, the top of a dark box
// in front of the door or a skirting board, is not the frame's and is dropped first),
// half_height >= door_aspect_min * half_width, and along neither centre line of the opening
// (inside the bars) more than door_centerline_max of the pixels in range. The door is the fittest
// gate that passes.
//
// Angles: bearing = (cx - 64) / 128 * FOVx (positive = right of the image centre), elevation =
// -(cy - 48) / 96 * FOVy (positive = up), width_rad = 2 * half_width / 128 * FOVx, height_rad =
// 2 * half_height / 96 * FOVy.
#pragma once
#include <cstddef>
#include <cstdint>

#include "stereohil/core/image.h"
#include "stereohil/core/params.h"

namespace stereohil::core {

class Xorshift32 {
 public:
  static constexpr std::uint32_t kZeroSeedReplacement = 0x2545F491u;

  explicit Xorshift32(std::uint32_t seed = kZeroSeedReplacement) { reseed(seed); }
  void reseed(std::uint32_t seed) { state_ = seed != 0 ? seed : kZeroSeedReplacement; }
  std::uint32_t state() const { return state_; }

  std::uint32_t next() {
    std::uint32_t x = state_;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    state_ = x;
    return x;
  }
  // Uniform in [0, n): multiply-shift (uses the high bits; no division on the board).
  std::uint32_t below(std::uint32_t n) {
    return static_cast<std::uint32_t>((static_cast<std::uint64_t>(next()) * n) >> 32);
  }

 private:
  std::uint32_t state_ = kZeroSeedReplacement;
};

// Seed of one frame's sample stream, from the configuration seed and the host's frame sequence
// number: each frame draws from its own stream, so a frame that stops early (the pixel-test
// bound, n_max_gates) leaves every later frame's samples unchanged. xorshift32 is linear over
// GF(2): seeds seed ^ k for consecutive k would start correlated streams, so the pair goes
// through a mixing hash first (the SplitMix64 finaliser, a bijection on 64-bit words with full
// avalanche), folded to 32 bits; 0 becomes kZeroSeedReplacement as in reseed().
constexpr std::uint32_t frame_seed(std::uint32_t config_seed, std::uint32_t frame_seq) {
  std::uint64_t z = ((static_cast<std::uint64_t>(config_seed) << 32) | frame_seq) + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  const std::uint32_t folded = static_cast<std::uint32_t>(z >> 32) ^ static_cast<std::uint32_t>(z);
  return folded != 0 ? folded : Xorshift32::kZeroSeedReplacement;
}

struct PointF {
  float x = 0;
  float y = 0;
};

// Convex quadrilateral, corners in TL, TR, BR, BL order (a closed, non-crossing boundary).
struct Quad {
  PointF c[4];
};
bool point_in_quad(const Quad& q, float x, float y);

// One snake from (x, y) in direction dir, with the neighbour order above, over pixels in
// [lo, hi]; returns the last pixel reached (the start itself if it cannot move). Exposed for tests.
enum class SnakeDir : std::uint8_t { kUp = 0, kDown = 1, kLeft = 2, kRight = 3 };
struct PointI {
  int x = 0;
  int y = 0;
};
PointI snake_end(const std::uint8_t* image, std::uint8_t lo, std::uint8_t hi, int x, int y, SnakeDir dir);

// Side bits of a candidate.
constexpr std::uint8_t kSideTop = 1;
constexpr std::uint8_t kSideBottom = 2;
constexpr std::uint8_t kSideLeft = 4;
constexpr std::uint8_t kSideRight = 8;

// Work bound of one detector run, in pixel tests (the inner operation of snakes, bar measurements
// and fitness); the door filters on the kept gates run outside it. A hard bound: once it is used
// up every test fails, so the search under way ends at once (fitness 0, nothing kept) and
// sampling stops (deterministic: it counts operations, not time). Ordinary scenes need 2,000 -
// 10,000 tests; a door that fills the view (every sample lands on a thick bar and no shape
// closes) or a uniformly dark area would otherwise take 200,000+. Sized from the frame budget:
// the goal is half of the 6.46 M cycles, stereo takes ~2.6-2.75 M instructions and the droplet
// ~0.09 M, which leaves ~0.45 M instructions for the detector, ~25-35 per test on the M4.
constexpr std::uint32_t kMaxPixelTests = 16000;

struct GateStats {
  std::uint16_t samples = 0;          // samples drawn (2 PRNG draws each)
  std::uint16_t skipped_inside = 0;   // samples inside a kept gate, not searched
  std::uint16_t skipped_filled = 0;   // in-range samples inside a filled area, not searched
  std::uint16_t searches = 0;         // in-range samples that started a snake
  std::uint16_t candidates = 0;       // searches that produced a shape with >= 2 sides
  std::uint16_t replaced = 0;         // candidates that replaced a weaker duplicate
  std::uint8_t budget_exhausted = 0;  // 1 when sampling stopped at kMaxPixelTests
  std::uint32_t pixel_tests = 0;      // work done
};

// Everything one frame's detector run produces.
struct GateDetection {
  std::size_t gate_count = 0;
  bool door_found = false;
  proto::Gate door;
  std::uint8_t door_index = 0;  // index into the gates array when door_found
  std::uint8_t side_mask[proto::kMaxGates] = {};  // kSide* bits of each gate
  GateStats stats;
};

// The exposure-following colour range (docs/DESIGN.md "Snake-gate", gray_ratio_q8) works on
// blocks of 8 x 8 px: each block's upper bound is min(gray_max, ratio x the brightest pixel of the
// 5 x 5 blocks around it, a 40 x 40 px neighbourhood), at least gray_min. A dark frame is dark
// against the wall next to it, whatever the sensor's gain and the lens's fall-off at that spot;
// a neighbourhood much wider than a frame bar keeps a bar from lowering its own bound.
constexpr int kRangeBlockPx = 8;
constexpr int kRangeBlockCols = kWidth / kRangeBlockPx;   // 16
constexpr int kRangeBlockRows = kHeight / kRangeBlockPx;  // 12
constexpr int kRangeBlocks = kRangeBlockCols * kRangeBlockRows;
constexpr int kRangeReachBlocks = 2;  // the neighbourhood: +-2 blocks

// Caller-owned working memory of one detector run (the board's Pipeline keeps one in SRAM .bss,
// off the small stack); nothing in it carries over from one run to the next.
struct GateWorkspace {
  std::uint8_t range_hi[kRangeBlocks];   // upper bound of the colour range per block
  std::uint8_t bright[kRangeBlocks];     // colour_range's scratch: block maxima, then bright levels
  Quad skip_quad[proto::kMaxGates];      // kept gates' skip areas (grown quads) ...
  float skip_box[proto::kMaxGates][4];   // ... and their bounding boxes x0, x1, y0, y1
  std::uint8_t masks[proto::kMaxGates];  // kSide* bits of each kept gate
};

// Fills ws->range_hi for `image` (detect_gates does this first): gray_max everywhere when
// gray_ratio_q8 is 0, else the exposure-following bounds above.
void colour_range(const std::uint8_t* image, const Params& params, GateWorkspace* ws);

// Runs the detector on one 128 x 96 gray image. Writes up to n_max_gates gates to `gates`, an
// array of proto::kMaxGates (in the order found, duplicates replaced in place), and returns the
// summary. (Six arguments: on x86-64 a seventh, with the hidden result pointer, would go on the
// stack as a push, which -fstack-usage reports as a dynamic frame.) The PRNG is
// advanced by two draws per sample (it is the caller's; Pipeline::process seeds it per frame with
// frame_seed()). Stack use about 0.3 KiB; the rest is in `ws`.
GateDetection detect_gates(const std::uint8_t* image, const Params& params, Xorshift32& rng,
                           proto::Gate* gates, GateWorkspace* ws);

// Door filters alone, for tools: also reports which test failed (0 = door, 1 = sides,
// 2 = aspect, 3 = centre line). ws->range_hi must hold the image's colour range (colour_range).
int door_filter(const std::uint8_t* image, const Params& params, const proto::Gate& gate,
                std::uint8_t side_mask, const GateWorkspace& ws);

// Fills the angle fields of a gate from its pixel geometry.
void gate_angles(proto::Gate* g);

}  // namespace stereohil::core
