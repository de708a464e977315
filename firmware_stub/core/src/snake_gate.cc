#include "stereohil/core/snake_gate.h"

#include "stereohil/core/fmath.h"

namespace stereohil::core {
namespace {

// foreign_bottom: first sample this far (px) beyond a bottom corner, then +2 and +4.
constexpr int kForeignReach = 7;
// A bar wider than this, measured across a side, is a filled area rather than a frame line.
constexpr int kMaxBarWidth = 12;
// A sample with in-range pixels this far away on all four sides lies inside a filled area (no
// bar is that wide in both directions): no search starts there.
constexpr int kFilledReach = kMaxBarWidth / 2 + 1;
// Skip-test margin beyond the bar's half thickness (px).
constexpr float kSkipMargin = 1.5f;
// Share of each half-extent of the opening that the door centre-line test looks at: stays clear
// of the bars without knowing their thickness.
constexpr float kCenterLineSpan = 0.7f;

struct Pt {
  int x;
  int y;
};

enum Dir : std::uint8_t { kUp = 0, kDown = 1, kLeft = 2, kRight = 3 };

// Neighbour order, going up (docs/DESIGN.md "Snake-gate"): the specified eight, then straight
// jumps over a gap of 2 and 3 px. A bar about 1 px wide whose pixels straddle two columns is
// half-covered there, lighter than the range, for a few pixels at a time; so is a blurred bar.
// The jumps are tried last and straight only, so they bridge such gaps without letting the snake
// turn into anything the eight would not reach.
constexpr int kSnakeSteps = 10;
constexpr std::int8_t kUpOffsets[kSnakeSteps][2] = {{0, -1}, {0, -2}, {1, -1},  {-1, -1}, {1, -2},
                                                    {-1, -2}, {2, -2}, {-2, -2}, {0, -3}, {0, -4}};

constexpr Pt step(Dir d, int i) {
  const int dx = kUpOffsets[i][0];
  const int dy = kUpOffsets[i][1];
  switch (d) {
    case kUp: return {dx, dy};
    case kDown: return {dx, -dy};
    case kLeft: return {dy, dx};    // up, transposed
    case kRight: return {-dy, dx};  // down, transposed
  }
  return {0, 0};
}

// The snake's inner loop reads its neighbour offsets from a table rather than mapping them per
// test: the detector's work is dominated by these tests.
struct StepTable {
  Pt d[4][kSnakeSteps];
};
constexpr StepTable make_steps() {
  StepTable t{};
  for (int dir = 0; dir < 4; ++dir)
    for (int i = 0; i < kSnakeSteps; ++i) t.d[dir][i] = step(static_cast<Dir>(dir), i);
  return t;
}
constexpr StepTable kSteps = make_steps();

struct Ctx {
  const std::uint8_t* img;
  const std::uint8_t* hi;  // upper bound per range block (GateWorkspace::range_hi)
  std::uint8_t lo;
  int min_side;
  mutable std::uint32_t tests = 0;  // pixel tests so far: the detector's work measure
  // Tests allowed; once they are used up every test fails, so a search that is under way ends
  // within a few steps (its fitness is then 0 and nothing is kept): a hard bound, not a check
  // between samples that one long search could overrun.
  std::uint32_t budget = 0xFFFFFFFFu;

  bool in(int x, int y) const {
    if (tests >= budget) return false;
    ++tests;
    if (static_cast<unsigned>(x) >= static_cast<unsigned>(kWidth) ||
        static_cast<unsigned>(y) >= static_cast<unsigned>(kHeight)) {
      return false;
    }
    // lo <= bound (colour_range keeps every bound >= gray_min): one unsigned compare tests both.
    const unsigned bound = hi[(y / kRangeBlockPx) * kRangeBlockCols + x / kRangeBlockPx];
    return static_cast<unsigned>(img[y * kWidth + x] - lo) <= bound - lo;
  }
  // A bar about 1 px wide straddling two pixels, (x, y) and the next one across the bar (ax, ay):
  // each is only partly covered and lighter than the range, but together they are as dark, below
  // the background on either side of the pair, as one in-range pixel: (b - v0) + (b - v1) >=
  // b - bound, b the darker of the two flanking pixels. A wall's texture has flanks like itself
  // and fails; the flanks, not the block's bright level, are the background. Counts 1 test.
  bool in_pair(int x, int y, int ax, int ay) const {
    if (tests >= budget) return false;
    ++tests;
    const int x0 = x - ax, y0 = y - ay, x3 = x + 2 * ax, y3 = y + 2 * ay;
    if (x0 < 0 || y0 < 0 || x3 >= kWidth || y3 >= kHeight || x < 0 || y < 0) return false;
    const int v0 = img[y * kWidth + x], v1 = img[(y + ay) * kWidth + (x + ax)];
    const int f0 = img[y0 * kWidth + x0], f1 = img[y3 * kWidth + x3];
    const int b = f0 < f1 ? f0 : f1;
    const int bound = hi[(y / kRangeBlockPx) * kRangeBlockCols + x / kRangeBlockPx];
    return v0 >= lo && v1 >= lo && v0 + v1 <= b + bound;
  }
};

Pt snake(const Ctx& c, Pt p, Dir d) {
  const Pt* const o = kSteps.d[d];
  for (;;) {
    int i = 0;
    while (i < kSnakeSteps && !c.in(p.x + o[i].x, p.y + o[i].y)) ++i;
    if (i < kSnakeSteps) {
      p.x += o[i].x;
      p.y += o[i].y;
      continue;
    }
    // Last, one step straight ahead onto a straddled pair (Ctx::in_pair), on either side across
    // the direction; the snake goes on at the darker pixel of the pair.
    const int qx = p.x + o[0].x, qy = p.y + o[0].y;
    const int ax = o[0].y != 0 ? 1 : 0, ay = o[0].x != 0 ? 1 : 0;
    if (c.in_pair(qx, qy, ax, ay)) {
      const bool second = c.img[(qy + ay) * kWidth + qx + ax] < c.img[qy * kWidth + qx];
      p.x = second ? qx + ax : qx;
      p.y = second ? qy + ay : qy;
    } else if (c.in_pair(qx - ax, qy - ay, ax, ay)) {
      const bool first = c.img[(qy - ay) * kWidth + qx - ax] < c.img[qy * kWidth + qx];
      p.x = first ? qx - ax : qx;
      p.y = first ? qy - ay : qy;
    } else {
      return p;
    }
  }
}

struct Side {
  bool present = false;
  Pt a{0, 0};  // end with the smaller coordinate along the side (top / left end)
  Pt b{0, 0};
};

// Line of a side: vertical sides x = a + b * y, horizontal sides y = a + b * x.
struct Line {
  float a = 0;
  float b = 0;
};

enum SideIndex : int { kTop = 0, kBottom = 1, kLeftSide = 2, kRightSide = 3 };

inline bool side_vertical(int s) { return s == kLeftSide || s == kRightSide; }

struct Candidate {
  Side side[4];
  Line line[4];
  float half_thickness = 0;
  std::uint8_t mask = 0;
  int sides = 0;
};

inline int prim(const Pt& p, bool vert) { return vert ? p.y : p.x; }
inline int sec(const Pt& p, bool vert) { return vert ? p.x : p.y; }
inline int iabs(int v) { return v < 0 ? -v : v; }

Side make_side(Pt p, Pt q, bool vert) {
  Side s;
  s.present = true;
  if (prim(p, vert) <= prim(q, vert)) {
    s.a = p;
    s.b = q;
  } else {
    s.a = q;
    s.b = p;
  }
  return s;
}

// Steps 1-3 of the header, with the first side vertical (vert) or horizontal.
bool trace(const Ctx& c, Pt s, bool vert, Candidate* cand) {
  const Dir along_neg = vert ? kUp : kLeft;
  const Dir along_pos = vert ? kDown : kRight;
  const Dir perp_neg = vert ? kLeft : kUp;
  const Dir perp_pos = vert ? kRight : kDown;

  const Pt a0 = snake(c, s, along_neg);
  const Pt a1 = snake(c, s, along_pos);
  if (prim(a1, vert) - prim(a0, vert) < c.min_side) return false;

  const Pt n0 = snake(c, a0, perp_neg);
  const Pt q0 = snake(c, a0, perp_pos);
  const Pt n1 = snake(c, a1, perp_neg);
  const Pt q1 = snake(c, a1, perp_pos);
  const int ext_neg0 = sec(a0, vert) - sec(n0, vert);
  const int ext_neg1 = sec(a1, vert) - sec(n1, vert);
  const int ext_pos0 = sec(q0, vert) - sec(a0, vert);
  const int ext_pos1 = sec(q1, vert) - sec(a1, vert);
  const int ext_neg = ext_neg0 > ext_neg1 ? ext_neg0 : ext_neg1;
  const int ext_pos = ext_pos0 > ext_pos1 ? ext_pos0 : ext_pos1;
  const bool pos = ext_pos >= ext_neg;
  const Pt e0 = pos ? q0 : n0;
  const Pt e1 = pos ? q1 : n1;
  const bool b0 = iabs(sec(e0, vert) - sec(a0, vert)) >= c.min_side;
  const bool b1 = iabs(sec(e1, vert) - sec(a1, vert)) >= c.min_side;
  if (!b0 && !b1) return false;

  // Closing side, parallel to the first, snaked from the far end(s) of the perpendicular side(s).
  bool closing = false;
  Pt ca = e0;
  Pt cb = e1;
  if (b0) {
    const Pt end = snake(c, e0, along_pos);
    if (prim(end, vert) - prim(e0, vert) >= c.min_side) closing = true;
    if (!b1) cb = end;
  }
  if (b1) {
    const Pt end = snake(c, e1, along_neg);
    if (prim(e1, vert) - prim(end, vert) >= c.min_side) closing = true;
    if (!b0) ca = end;
  }

  for (Side& sd : cand->side) sd = Side{};
  // Image roles of the pieces.
  int first;
  int near_perp;
  int far_perp;
  int closing_side;
  if (vert) {
    first = pos ? kLeftSide : kRightSide;
    closing_side = pos ? kRightSide : kLeftSide;
    near_perp = kTop;  // at a0 (smaller y)
    far_perp = kBottom;
  } else {
    first = pos ? kTop : kBottom;
    closing_side = pos ? kBottom : kTop;
    near_perp = kLeftSide;  // at a0 (smaller x)
    far_perp = kRightSide;
  }
  cand->side[first] = make_side(a0, a1, vert);
  if (b0) cand->side[near_perp] = make_side(a0, e0, !vert);
  if (b1) cand->side[far_perp] = make_side(a1, e1, !vert);
  if (closing) cand->side[closing_side] = make_side(ca, cb, vert);
  return true;
}

// Step 4: centre line of one side's bar by a least-squares fit of run midpoints measured across
// the bar in the middle part of the side (the ends run into the neighbouring bars).
void fit_side(const Ctx& c, const Side& sd, bool vert, Line* line, int* thick_sum, int* thick_n) {
  const int p0 = prim(sd.a, vert);
  const int p1 = prim(sd.b, vert);
  const int len = p1 - p0;
  const int s0 = sec(sd.a, vert);
  const int s1 = sec(sd.b, vert);
  int skip = len / 5;
  if (skip < 3) skip = 3;
  // Sums of p, m2 (twice the midpoint), p*p, p*m2: exact in integers.
  std::int32_t n = 0, sp = 0, sm = 0, spp = 0, spm = 0;
  for (int p = p0 + skip; p <= p1 - skip; ++p) {
    const int guess = len > 0 ? s0 + ((s1 - s0) * (p - p0) * 2 + len) / (2 * len) : s0;
    int hit = -1;
    const int tries[5] = {0, 1, -1, 2, -2};
    for (int t : tries) {
      const int q = guess + t;
      if (vert ? c.in(q, p) : c.in(p, q)) {
        hit = q;
        break;
      }
    }
    if (hit < 0) continue;
    int lo = hit;
    int hi = hit;
    while (hi - lo < kMaxBarWidth && (vert ? c.in(lo - 1, p) : c.in(p, lo - 1))) --lo;
    while (hi - lo < kMaxBarWidth && (vert ? c.in(hi + 1, p) : c.in(p, hi + 1))) ++hi;
    if (hi - lo + 1 > kMaxBarWidth) continue;
    const int m2 = lo + hi;
    ++n;
    sp += p;
    sm += m2;
    spp += p * p;
    spm += p * m2;
    *thick_sum += hi - lo + 1;
    ++*thick_n;
  }
  if (n >= 2) {
    // Bounds (n <= 128 samples, p <= 127, m2 <= 254) keep every product below 2^31.
    const std::int32_t den = n * spp - sp * sp;
    const std::int32_t num = n * spm - sp * sm;
    const float slope = den > 0 ? 0.5f * static_cast<float>(num) / static_cast<float>(den) : 0.0f;
    line->b = slope;
    line->a = (0.5f * static_cast<float>(sm) - slope * static_cast<float>(sp)) / static_cast<float>(n);
    return;
  }
  if (n == 1) {
    line->b = 0.0f;
    line->a = 0.5f * static_cast<float>(sm);
    return;
  }
  // No clean cross-section: the line through the snake's end points.
  line->b = len > 0 ? static_cast<float>(s1 - s0) / static_cast<float>(len) : 0.0f;
  line->a = static_cast<float>(s0) - line->b * static_cast<float>(p0);
}

// Point on a side's line at coordinate `along` (y for vertical sides, x for horizontal ones).
inline PointF on_line(const Line& l, bool vert, float along) {
  const float other = l.a + l.b * along;
  return vert ? PointF{other, along} : PointF{along, other};
}

// Intersection of a vertical line x = av + bv*y with a horizontal one y = ah + bh*x.
inline PointF intersect(const Line& v, const Line& h) {
  const float den = 1.0f - v.b * h.b;
  const float x = den != 0.0f ? (v.a + v.b * h.a) / den : v.a;
  return PointF{x, h.a + h.b * x};
}

struct Rect {
  float cx, cy, hw, hh, cos_t, sin_t, theta;
};

inline PointF rect_point(const Rect& r, float u, float v) {
  return PointF{r.cx + u * r.cos_t - v * r.sin_t, r.cy + u * r.sin_t + v * r.cos_t};
}

Quad rect_quad(const Rect& r, float grow) {
  const float u = r.hw + grow;
  const float v = r.hh + grow;
  Quad q;
  q.c[0] = rect_point(r, -u, -v);  // TL
  q.c[1] = rect_point(r, u, -v);   // TR
  q.c[2] = rect_point(r, u, v);    // BR
  q.c[3] = rect_point(r, -u, v);   // BL
  return q;
}

inline float min4(float a, float b, float c, float d) {
  const float ab = a < b ? a : b;
  const float cd = c < d ? c : d;
  return ab < cd ? ab : cd;
}
inline float max4(float a, float b, float c, float d) {
  const float ab = a > b ? a : b;
  const float cd = c > d ? c : d;
  return ab > cd ? ab : cd;
}

// Area of a kept gate in which samples are skipped: its grown quad, plus the quad's bounding box.
// Most samples fall outside every kept gate's box, which is four compares instead of the four
// cross products of point_in_quad; a point outside the box is outside the convex quad, so the box
// only short-cuts the exact test.
void set_skip(GateWorkspace* ws, std::size_t k, const Quad& q) {
  ws->skip_quad[k] = q;
  float* b = ws->skip_box[k];
  b[0] = min4(q.c[0].x, q.c[1].x, q.c[2].x, q.c[3].x);
  b[1] = max4(q.c[0].x, q.c[1].x, q.c[2].x, q.c[3].x);
  b[2] = min4(q.c[0].y, q.c[1].y, q.c[2].y, q.c[3].y);
  b[3] = max4(q.c[0].y, q.c[1].y, q.c[2].y, q.c[3].y);
}
inline bool in_skip(const GateWorkspace& ws, std::size_t k, float x, float y) {
  const float* b = ws.skip_box[k];
  return x >= b[0] && x <= b[1] && y >= b[2] && y <= b[3] && point_in_quad(ws.skip_quad[k], x, y);
}

inline bool in_at(const Ctx& c, PointF p) {
  return c.in(round_to_int(p.x), round_to_int(p.y));
}

// In-range share of pixels sampled once per pixel of length along p0 -> p1; adds to the totals.
void sample_segment(const Ctx& c, PointF p0, PointF p1, int* hits, int* total) {
  const float dx = p1.x - p0.x;
  const float dy = p1.y - p0.y;
  int n = round_to_int(sqrt_f(dx * dx + dy * dy));
  if (n < 1) n = 1;
  for (int k = 0; k < n; ++k) {
    const float t = (static_cast<float>(k) + 0.5f) / static_cast<float>(n);
    if (in_at(c, PointF{p0.x + t * dx, p0.y + t * dy})) ++*hits;
    ++*total;
  }
}

float fitness_of(const Ctx& c, const Rect& r) {
  const Quad q = rect_quad(r, 0.0f);
  int hits = 0;
  int total = 0;
  for (int i = 0; i < 4; ++i) sample_segment(c, q.c[i], q.c[(i + 1) & 3], &hits, &total);
  return total > 0 ? static_cast<float>(hits) / static_cast<float>(total) : 0.0f;
}

// Step 4-5: corners, rectangle, fitness. Returns false for a degenerate shape.
bool shape(const Ctx& c, Candidate* cand, Rect* rect) {
  int thick_sum = 0;
  int thick_n = 0;
  cand->mask = 0;
  cand->sides = 0;
  for (int s = 0; s < 4; ++s) {
    if (!cand->side[s].present) continue;
    fit_side(c, cand->side[s], side_vertical(s), &cand->line[s], &thick_sum, &thick_n);
    cand->mask = static_cast<std::uint8_t>(cand->mask | (1u << s));
    ++cand->sides;
  }
  cand->half_thickness = thick_n > 0 ? 0.5f * static_cast<float>(thick_sum) / static_cast<float>(thick_n) : 1.0f;

  const Side* sd = cand->side;
  const Line* ln = cand->line;
  const bool top = sd[kTop].present, bot = sd[kBottom].present;
  const bool lft = sd[kLeftSide].present, rgt = sd[kRightSide].present;
  PointF tl{}, tr{}, br{}, bl{};
  bool has_tl = true, has_tr = true, has_br = true, has_bl = true;
  // Ends of sides (snake extremities) along each side's own axis.
  auto fy = [](const Pt& p) { return static_cast<float>(p.y); };
  auto fx = [](const Pt& p) { return static_cast<float>(p.x); };

  if (lft && top) tl = intersect(ln[kLeftSide], ln[kTop]);
  else if (lft) tl = on_line(ln[kLeftSide], true, fy(sd[kLeftSide].a));
  else if (top) tl = on_line(ln[kTop], false, fx(sd[kTop].a));
  else has_tl = false;

  if (rgt && top) tr = intersect(ln[kRightSide], ln[kTop]);
  else if (rgt) tr = on_line(ln[kRightSide], true, fy(sd[kRightSide].a));
  else if (top) tr = on_line(ln[kTop], false, fx(sd[kTop].b));
  else has_tr = false;

  if (rgt && bot) br = intersect(ln[kRightSide], ln[kBottom]);
  else if (rgt) br = on_line(ln[kRightSide], true, fy(sd[kRightSide].b));
  else if (bot) br = on_line(ln[kBottom], false, fx(sd[kBottom].b));
  else has_br = false;

  if (lft && bot) bl = intersect(ln[kLeftSide], ln[kBottom]);
  else if (lft) bl = on_line(ln[kLeftSide], true, fy(sd[kLeftSide].b));
  else if (bot) bl = on_line(ln[kBottom], false, fx(sd[kBottom].a));
  else has_bl = false;

  // Two adjacent sides leave the opposite corner open: complete the parallelogram.
  if (!has_tl) tl = PointF{tr.x + bl.x - br.x, tr.y + bl.y - br.y};
  if (!has_tr) tr = PointF{tl.x + br.x - bl.x, tl.y + br.y - bl.y};
  if (!has_br) br = PointF{tr.x + bl.x - tl.x, tr.y + bl.y - tl.y};
  if (!has_bl) bl = PointF{tl.x + br.x - tr.x, tl.y + br.y - tr.y};

  const PointF et{tr.x - tl.x, tr.y - tl.y};
  const PointF eb{br.x - bl.x, br.y - bl.y};
  const PointF el{bl.x - tl.x, bl.y - tl.y};
  const PointF er{br.x - tr.x, br.y - tr.y};
  // Vertical edges rotated by -90 degrees ((x, y) -> (y, -x)) point the same way as horizontal ones.
  const float vx = et.x + eb.x + el.y + er.y;
  const float vy = et.y + eb.y - el.x - er.x;
  const float vn = sqrt_f(vx * vx + vy * vy);
  if (vn <= 0.0f) return false;
  rect->cos_t = vx / vn;
  rect->sin_t = vy / vn;
  rect->theta = atan2_f(vy, vx);
  rect->cx = 0.25f * (tl.x + tr.x + br.x + bl.x);
  rect->cy = 0.25f * (tl.y + tr.y + br.y + bl.y);
  rect->hw = 0.25f * (sqrt_f(et.x * et.x + et.y * et.y) + sqrt_f(eb.x * eb.x + eb.y * eb.y));
  rect->hh = 0.25f * (sqrt_f(el.x * el.x + el.y * el.y) + sqrt_f(er.x * er.x + er.y * er.y));
  return rect->hw >= 1.0f && rect->hh >= 1.0f;
}

float centerline_share(const Ctx& c, const Rect& r, bool vertical_line) {
  const float half = (vertical_line ? r.hh : r.hw) * kCenterLineSpan;
  const PointF p0 = vertical_line ? rect_point(r, 0.0f, -half) : rect_point(r, -half, 0.0f);
  const PointF p1 = vertical_line ? rect_point(r, 0.0f, half) : rect_point(r, half, 0.0f);
  int hits = 0;
  int total = 0;
  sample_segment(c, p0, p1, &hits, &total);
  return total > 0 ? static_cast<float>(hits) / static_cast<float>(total) : 0.0f;
}

Rect rect_of(const proto::Gate& g) {
  Rect r;
  r.cx = g.cx;
  r.cy = g.cy;
  r.hw = g.half_width;
  r.hh = g.half_height;
  r.theta = g.theta;
  sincos_f(g.theta, &r.sin_t, &r.cos_t);
  return r;
}

// A bottom side that is not the frame's own: the line it lies on goes on past a bottom corner on
// either side (kForeignReach, +2 and +4 px beyond it, all in range), as the top edge of a dark box
// in front of the door or a dark skirting board does. A window's or a picture's bottom bar ends
// at its corners (unless something dark stands right beside it: the trade this rule makes).
bool foreign_bottom(const Ctx& c, const Rect& r) {
  for (int side = -1; side <= 1; side += 2) {
    int hits = 0;
    for (int k = 0; k < 3; ++k) {
      const float u = static_cast<float>(side) * (r.hw + static_cast<float>(kForeignReach + 2 * k));
      if (in_at(c, rect_point(r, u, r.hh))) ++hits;
    }
    if (hits == 3) return true;
  }
  return false;
}

int door_test(const Ctx& c, const Params& p, const Rect& r, std::uint8_t mask) {
  if (p.door_sides == 3 && mask == (kSideTop | kSideBottom | kSideLeft | kSideRight) && foreign_bottom(c, r)) {
    mask = static_cast<std::uint8_t>(mask & ~kSideBottom);
  }
  int sides = 0;
  for (int s = 0; s < 4; ++s) sides += (mask >> s) & 1;
  if (sides != p.door_sides) return 1;
  if (p.door_sides < 4 && (mask & kSideBottom) != 0) return 1;
  if (r.hh < p.door_aspect_min * r.hw) return 2;
  if (centerline_share(c, r, true) > p.door_centerline_max) return 3;
  if (centerline_share(c, r, false) > p.door_centerline_max) return 3;
  return 0;
}

proto::Gate to_gate(const Rect& r, float fitness, int sides) {
  proto::Gate g;
  g.cx = r.cx;
  g.cy = r.cy;
  g.half_width = r.hw;
  g.half_height = r.hh;
  g.theta = r.theta;
  g.fitness = fitness;
  g.sides = static_cast<std::uint8_t>(sides);
  gate_angles(&g);
  return g;
}

}  // namespace

PointI snake_end(const std::uint8_t* image, std::uint8_t lo, std::uint8_t hi, int x, int y, SnakeDir dir) {
  std::uint8_t bounds[kRangeBlocks];
  for (std::uint8_t& b : bounds) b = hi;
  const Ctx c{image, bounds, lo, 0, 0};
  const Pt e = snake(c, Pt{x, y}, static_cast<Dir>(dir));
  PointI r;
  r.x = e.x;
  r.y = e.y;
  return r;
}

bool point_in_quad(const Quad& q, float x, float y) {
  // Inside a convex polygon: the same side of every edge (TL->TR->BR->BL is clockwise on screen,
  // y down, so every cross product is >= 0 inside).
  for (int i = 0; i < 4; ++i) {
    const PointF a = q.c[i];
    const PointF b = q.c[(i + 1) & 3];
    const float cross = (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
    if (cross < 0.0f) return false;
  }
  return true;
}

void gate_angles(proto::Gate* g) {
  g->bearing_rad = (g->cx - 64.0f) / 128.0f * kFovXRad;
  g->elevation_rad = -(g->cy - 48.0f) / 96.0f * kFovYRad;
  g->width_rad = 2.0f * g->half_width / 128.0f * kFovXRad;
  g->height_rad = 2.0f * g->half_height / 96.0f * kFovYRad;
}

int door_filter(const std::uint8_t* image, const Params& params, const proto::Gate& gate,
                std::uint8_t side_mask, const GateWorkspace& ws) {
  const Ctx c{image, ws.range_hi, params.gray_min, params.min_side_px, 0};
  return door_test(c, params, rect_of(gate), side_mask);
}

namespace {

// Maximum over +-kRangeReachBlocks along each of `lines` lines of `len` blocks (strides in
// blocks: between lines, and between neighbours along a line).
void block_max_filter(const std::uint8_t* in, std::uint8_t* out, int lines, int len, int line_stride,
                      int step) {
  for (int l = 0; l < lines; ++l) {
    for (int i = 0; i < len; ++i) {
      std::uint8_t m = 0;
      for (int d = -kRangeReachBlocks; d <= kRangeReachBlocks; ++d) {
        const int j = i + d;
        if (j < 0 || j >= len) continue;
        const std::uint8_t v = in[l * line_stride + j * step];
        m = v > m ? v : m;
      }
      out[l * line_stride + i * step] = m;
    }
  }
}

}  // namespace

void colour_range(const std::uint8_t* image, const Params& p, GateWorkspace* ws) {
  std::uint8_t* const hi = ws->range_hi;
  if (p.gray_ratio_q8 == 0) {
    for (int i = 0; i < kRangeBlocks; ++i) hi[i] = p.gray_max;
    return;
  }
  // Block maxima, row by row (one pass over the image in memory order).
  std::uint8_t* const bm = ws->bright;
  for (int i = 0; i < kRangeBlocks; ++i) bm[i] = 0;
  for (int y = 0; y < kHeight; ++y) {
    const std::uint8_t* row = image + y * kWidth;
    std::uint8_t* const brow = bm + (y / kRangeBlockPx) * kRangeBlockCols;
    for (int bx = 0; bx < kRangeBlockCols; ++bx) {
      std::uint8_t m = brow[bx];
      for (int i = 0; i < kRangeBlockPx; ++i) {
        const std::uint8_t v = row[bx * kRangeBlockPx + i];
        m = v > m ? v : m;
      }
      brow[bx] = m;
    }
  }
  // Separable dilation over +-kRangeReachBlocks: rows into hi, then columns back into bm.
  block_max_filter(bm, hi, kRangeBlockRows, kRangeBlockCols, kRangeBlockCols, 1);
  block_max_filter(hi, bm, kRangeBlockCols, kRangeBlockRows, 1, kRangeBlockCols);
  for (int i = 0; i < kRangeBlocks; ++i) {
    unsigned v = (static_cast<unsigned>(p.gray_ratio_q8) * bm[i]) >> 8;
    if (v > p.gray_max) v = p.gray_max;
    if (v < p.gray_min) v = p.gray_min;
    hi[i] = static_cast<std::uint8_t>(v);
  }
}

GateDetection detect_gates(const std::uint8_t* image, const Params& p, Xorshift32& rng,
                           proto::Gate* gates, GateWorkspace* ws) {
  GateDetection det;
  colour_range(image, p, ws);
  const Ctx c{image, ws->range_hi, p.gray_min, p.min_side_px, 0, kMaxPixelTests};
  std::size_t cap = p.n_max_gates;
  if (cap > proto::kMaxGates) cap = proto::kMaxGates;
  std::uint8_t* const masks = ws->masks;
  std::size_t count = 0;

  for (std::uint32_t i = 0; i < p.n_samples && count < cap; ++i) {
    if (c.tests >= kMaxPixelTests) {
      det.stats.budget_exhausted = 1;
      break;
    }
    const int x = static_cast<int>(rng.below(kWidth));
    const int y = static_cast<int>(rng.below(kHeight));
    ++det.stats.samples;
    const float fx = static_cast<float>(x);
    const float fy = static_cast<float>(y);
    bool inside = false;
    for (std::size_t g = 0; g < count && !inside; ++g) inside = in_skip(*ws, g, fx, fy);
    if (inside) {
      ++det.stats.skipped_inside;
      continue;
    }
    if (!c.in(x, y)) continue;
    if (c.in(x - kFilledReach, y) && c.in(x + kFilledReach, y) && c.in(x, y - kFilledReach) &&
        c.in(x, y + kFilledReach)) {
      ++det.stats.skipped_filled;
      continue;
    }
    ++det.stats.searches;

    Candidate cand;
    if (!trace(c, Pt{x, y}, true, &cand) && !trace(c, Pt{x, y}, false, &cand)) continue;
    Rect r;
    if (!shape(c, &cand, &r)) continue;
    ++det.stats.candidates;
    const float fit = fitness_of(c, r);
    if (!(fit > p.min_fitness)) continue;

    const proto::Gate g = to_gate(r, fit, cand.sides);
    const Quad q = rect_quad(r, cand.half_thickness + kSkipMargin);
    std::size_t dup = count;
    for (std::size_t k = 0; k < count; ++k) {
      if (in_skip(*ws, k, r.cx, r.cy)) {
        dup = k;
        break;
      }
    }
    if (dup < count) {
      if (fit > gates[dup].fitness) {
        gates[dup] = g;
        set_skip(ws, dup, q);
        masks[dup] = cand.mask;
        ++det.stats.replaced;
      }
      continue;
    }
    gates[count] = g;
    set_skip(ws, count, q);
    masks[count] = cand.mask;
    ++count;
  }

  det.gate_count = count;
  det.stats.pixel_tests = c.tests;
  for (std::size_t k = 0; k < count; ++k) det.side_mask[k] = masks[k];
  // The door filters run outside the sampling budget (at most two centre lines per kept gate):
  // with an exhausted budget every test would fail and a closed door would pass.
  const Ctx door_ctx{image, ws->range_hi, p.gray_min, p.min_side_px, 0};
  for (std::size_t k = 0; k < count; ++k) {
    if (det.door_found && !(gates[k].fitness > det.door.fitness)) continue;
    Rect r = rect_of(gates[k]);
    if (door_test(door_ctx, p, r, masks[k]) != 0) continue;
    det.door_found = true;
    det.door = gates[k];
    det.door_index = static_cast<std::uint8_t>(k);
  }
  return det;
}

}  // namespace stereohil::core
