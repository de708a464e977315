// Shared by the protocol tests and the golden-vector generator: fixed golden messages, a seeded
// PRNG, random messages, field-by-field equality and hex files.
//
// Randomisation and equality list every struct field by hand on purpose: they must not use the
// codec's Layout<> lists, or a field missing from a layout would go unnoticed by the very tests
// meant to catch it.
#pragma once
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "stereohil/protocol/protocol.h"

namespace stereohil::proto::testing {

// ---- PRNG --------------------------------------------------------------------------------

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed != 0 ? seed : 0x9E3779B97F4A7C15ull) {}
  std::uint64_t u64() {  // xorshift64*
    s_ ^= s_ >> 12;
    s_ ^= s_ << 25;
    s_ ^= s_ >> 27;
    return s_ * 0x2545F4914F6CDD1Dull;
  }
  std::uint32_t u32() { return static_cast<std::uint32_t>(u64() >> 32); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u64() >> 48); }
  std::uint8_t u8() { return static_cast<std::uint8_t>(u64() >> 56); }
  std::int8_t i8() { return static_cast<std::int8_t>(u8()); }
  // Uniform in [0, n) (n > 0); the tiny modulo bias does not matter here.
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(u64() % n); }
  // Any bit pattern, NaNs and infinities included: the wire carries bits, not values.
  float f32() {
    float f;
    const std::uint32_t b = u32();
    std::memcpy(&f, &b, sizeof f);
    return f;
  }
  void fill(std::uint8_t* p, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) p[i] = u8();
  }

 private:
  std::uint64_t s_;
};

// ---- equality ----------------------------------------------------------------------------

inline bool same(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }
template <class X>
bool same(const X& a, const X& b) {
  return a == b;
}
template <class X, std::size_t N>
bool same(const X (&a)[N], const X (&b)[N]) {
  for (std::size_t i = 0; i < N; ++i) {
    if (!same(a[i], b[i])) return false;
  }
  return true;
}

#define STEREOHIL_SAME(f) same(a.f, b.f)

inline bool equal(const Hello& a, const Hello& b) {
  return STEREOHIL_SAME(schema_hash) && STEREOHIL_SAME(host_time_ns);
}
inline bool equal(const BoardInfo& a, const BoardInfo& b) {
  return STEREOHIL_SAME(firmware_version) && STEREOHIL_SAME(build_id) &&
         STEREOHIL_SAME(schema_hash) && STEREOHIL_SAME(cpu_hz) && STEREOHIL_SAME(ram_bytes) &&
         STEREOHIL_SAME(ccm_bytes) && STEREOHIL_SAME(static_ram_bytes) &&
         STEREOHIL_SAME(static_ccm_bytes) && STEREOHIL_SAME(max_payload) &&
         STEREOHIL_SAME(capabilities) && STEREOHIL_SAME(frame_buffers) &&
         STEREOHIL_SAME(clock_unit) && STEREOHIL_SAME(clock_hz);
}
inline bool equal(const AlgorithmParams& a, const AlgorithmParams& b) {
  return STEREOHIL_SAME(seed) && STEREOHIL_SAME(min_disparity) &&
         STEREOHIL_SAME(disparity_range) && STEREOHIL_SAME(gradient_threshold) &&
         STEREOHIL_SAME(distinct_ratio_q8) && STEREOHIL_SAME(subpixel) &&
         STEREOHIL_SAME(speed_mps) && STEREOHIL_SAME(avoid_rate_rps) &&
         STEREOHIL_SAME(margin_m) && STEREOHIL_SAME(reaction_time_s) &&
         STEREOHIL_SAME(half_height_m) && STEREOHIL_SAME(focal_px) &&
         STEREOHIL_SAME(baseline_m) && STEREOHIL_SAME(inside_threshold) &&
         STEREOHIL_SAME(min_side_matches) && STEREOHIL_SAME(clear_frames) &&
         STEREOHIL_SAME(n_samples) && STEREOHIL_SAME(n_max_gates) &&
         STEREOHIL_SAME(min_side_px) && STEREOHIL_SAME(gray_min) && STEREOHIL_SAME(gray_max) &&
         STEREOHIL_SAME(min_fitness) && STEREOHIL_SAME(door_aspect_min) &&
         STEREOHIL_SAME(door_centerline_max) && STEREOHIL_SAME(door_sides) &&
         STEREOHIL_SAME(bearing_lpf_alpha) && STEREOHIL_SAME(max_heading_error_rad) &&
         STEREOHIL_SAME(door_confirm_frames) && STEREOHIL_SAME(door_close_height_rad) &&
         STEREOHIL_SAME(traverse_time_s) && STEREOHIL_SAME(offset_angle_rad) &&
         STEREOHIL_SAME(offset_time_s) && STEREOHIL_SAME(frame_period_s) &&
         STEREOHIL_SAME(heading_gain_per_s) && STEREOHIL_SAME(gray_ratio_q8) &&
         STEREOHIL_SAME(max_turn_rate_rps);
}
inline bool equal(const Configure& a, const Configure& b) { return equal(a.params, b.params); }
inline bool equal(const Ack& a, const Ack& b) {
  return STEREOHIL_SAME(acked_type) && STEREOHIL_SAME(acked_seq) && STEREOHIL_SAME(status);
}
inline bool equal(const FramePair& a, const FramePair& b) {
  if (!(STEREOHIL_SAME(frame_seq) && STEREOHIL_SAME(host_time_ns) && STEREOHIL_SAME(width) &&
        STEREOHIL_SAME(height) && STEREOHIL_SAME(format) && STEREOHIL_SAME(heading_source) &&
        STEREOHIL_SAME(heading_rad) && STEREOHIL_SAME(pixel_bytes))) {
    return false;
  }
  if (a.pixel_bytes == 0) return true;
  return a.pixels != nullptr && b.pixels != nullptr &&
         std::memcmp(a.pixels, b.pixels, a.pixel_bytes) == 0;
}
inline bool equal(const Gate& a, const Gate& b) {
  return STEREOHIL_SAME(cx) && STEREOHIL_SAME(cy) && STEREOHIL_SAME(half_width) &&
         STEREOHIL_SAME(half_height) && STEREOHIL_SAME(theta) && STEREOHIL_SAME(fitness) &&
         STEREOHIL_SAME(sides) && STEREOHIL_SAME(bearing_rad) && STEREOHIL_SAME(elevation_rad) &&
         STEREOHIL_SAME(width_rad) && STEREOHIL_SAME(height_rad);
}
inline bool equal(const DropletOutput& a, const DropletOutput& b) {
  return STEREOHIL_SAME(turn_rate_rps) && STEREOHIL_SAME(phase) && STEREOHIL_SAME(low_texture) &&
         STEREOHIL_SAME(turn_direction) && STEREOHIL_SAME(points_inside) &&
         STEREOHIL_SAME(matches_left) && STEREOHIL_SAME(matches_right);
}
inline bool equal(const ControlOutput& a, const ControlOutput& b) {
  return STEREOHIL_SAME(turn_rate_rps) && STEREOHIL_SAME(heading_setpoint_rad) &&
         STEREOHIL_SAME(state);
}
// Gates beyond gate_count are not on the wire; the decoder resets them to defaults.
inline bool equal(const Result& a, const Result& b) {
  if (!(STEREOHIL_SAME(frame_seq) && STEREOHIL_SAME(board_rx_time) &&
        STEREOHIL_SAME(board_done_time) && STEREOHIL_SAME(clock_unit) &&
        STEREOHIL_SAME(stage_time) && STEREOHIL_SAME(stack_high_water_bytes) &&
        STEREOHIL_SAME(stereo_evaluated) && STEREOHIL_SAME(stereo_matched) &&
        STEREOHIL_SAME(gate_count) && STEREOHIL_SAME(door_valid) && equal(a.door, b.door) &&
        equal(a.droplet, b.droplet) && equal(a.control, b.control) &&
        STEREOHIL_SAME(gate_pixel_tests) && STEREOHIL_SAME(gate_budget_exhausted))) {
    return false;
  }
  for (std::size_t i = 0; i < a.gate_count && i < kMaxGates; ++i) {
    if (!equal(a.gates[i], b.gates[i])) return false;
  }
  return true;
}
inline bool equal(const Ping& a, const Ping& b) {
  return STEREOHIL_SAME(nonce) && STEREOHIL_SAME(sender_time);
}
inline bool equal(const Pong& a, const Pong& b) {
  return STEREOHIL_SAME(nonce) && STEREOHIL_SAME(ping_sender_time) &&
         STEREOHIL_SAME(responder_time);
}
// Text beyond length is not on the wire.
inline bool equal(const Log& a, const Log& b) {
  return STEREOHIL_SAME(level) && STEREOHIL_SAME(length) && a.length <= kMaxText &&
         std::memcmp(a.text, b.text, a.length) == 0;
}
inline bool equal(const Error& a, const Error& b) {
  return STEREOHIL_SAME(code) && STEREOHIL_SAME(ref_type) && STEREOHIL_SAME(ref_seq) &&
         STEREOHIL_SAME(length) && a.length <= kMaxText &&
         std::memcmp(a.text, b.text, a.length) == 0;
}
inline bool equal(const LinkStatsRequest&, const LinkStatsRequest&) { return true; }
inline bool equal(const LinkStats& a, const LinkStats& b) {
  return STEREOHIL_SAME(frames_ok) && STEREOHIL_SAME(bytes_received) &&
         STEREOHIL_SAME(bytes_sent) && STEREOHIL_SAME(frames_sent) &&
         STEREOHIL_SAME(rejected_cobs) && STEREOHIL_SAME(rejected_short) &&
         STEREOHIL_SAME(rejected_oversize) && STEREOHIL_SAME(rejected_crc) &&
         STEREOHIL_SAME(rejected_version) && STEREOHIL_SAME(rejected_type) &&
         STEREOHIL_SAME(rejected_length) && STEREOHIL_SAME(rejected_payload) &&
         STEREOHIL_SAME(frames_dropped) && STEREOHIL_SAME(uart_overrun) &&
         STEREOHIL_SAME(uart_framing) && STEREOHIL_SAME(uart_noise) &&
         STEREOHIL_SAME(rx_ring_dropped);
}
inline bool equal(const Reset&, const Reset&) { return true; }

#undef STEREOHIL_SAME

// ---- random messages ---------------------------------------------------------------------

// Pixel storage for random FRAME_PAIRs (the struct only points at pixels). Tests are
// single-threaded; each randomize() of a FramePair overwrites it.
inline std::uint8_t* random_pixel_storage() {
  static std::uint8_t storage[kFramePairBytes];
  return storage;
}

template <class E>
E random_enum(Rng& r, std::uint32_t min, std::uint32_t max) {
  return static_cast<E>(min + r.below(max - min + 1));
}

inline void randomize(Rng& r, Hello* m) {
  m->schema_hash = r.u32();
  m->host_time_ns = r.u64();
}
inline void randomize(Rng& r, BoardInfo* m) {
  for (char& c : m->firmware_version) c = static_cast<char>(r.u8());
  for (char& c : m->build_id) c = static_cast<char>(r.u8());
  m->schema_hash = r.u32();
  m->cpu_hz = r.u32();
  m->ram_bytes = r.u32();
  m->ccm_bytes = r.u32();
  m->static_ram_bytes = r.u32();
  m->static_ccm_bytes = r.u32();
  m->max_payload = r.u32();
  m->capabilities = r.u32();
  m->frame_buffers = r.u8();
  m->clock_unit = random_enum<ClockUnit>(r, 0, 2);
  m->clock_hz = r.u64();
}
inline void randomize(Rng& r, AlgorithmParams* m) {
  m->seed = r.u32();
  m->min_disparity = r.u8();
  m->disparity_range = r.u8();
  m->gradient_threshold = r.u16();
  m->distinct_ratio_q8 = r.u16();
  m->subpixel = r.u8();
  m->speed_mps = r.f32();
  m->avoid_rate_rps = r.f32();
  m->margin_m = r.f32();
  m->reaction_time_s = r.f32();
  m->half_height_m = r.f32();
  m->focal_px = r.f32();
  m->baseline_m = r.f32();
  m->inside_threshold = r.u16();
  m->min_side_matches = r.u16();
  m->clear_frames = r.u8();
  m->n_samples = r.u16();
  m->n_max_gates = r.u8();
  m->min_side_px = r.u8();
  m->gray_min = r.u8();
  m->gray_max = r.u8();
  m->min_fitness = r.f32();
  m->door_aspect_min = r.f32();
  m->door_centerline_max = r.f32();
  m->door_sides = r.u8();
  m->bearing_lpf_alpha = r.f32();
  m->max_heading_error_rad = r.f32();
  m->door_confirm_frames = r.u8();
  m->door_close_height_rad = r.f32();
  m->traverse_time_s = r.f32();
  m->offset_angle_rad = r.f32();
  m->offset_time_s = r.f32();
  m->frame_period_s = r.f32();
  m->heading_gain_per_s = r.f32();
  m->gray_ratio_q8 = r.u8();
  m->max_turn_rate_rps = r.f32();
}
inline void randomize(Rng& r, Configure* m) { randomize(r, &m->params); }
inline void randomize(Rng& r, Ack* m) {
  m->acked_type = random_enum<MsgType>(r, 1, 13);
  m->acked_seq = r.u32();
  m->status = random_enum<AckStatus>(r, 0, 1);
}
inline void randomize(Rng& r, FramePair* m) {
  m->frame_seq = r.u32();
  m->host_time_ns = r.u64();
  if (r.below(4) == 0) {
    m->width = kImageWidth;
    m->height = kImageHeight;
  } else {  // any geometry up to a full pair, empty images included
    m->width = static_cast<std::uint16_t>(r.below(kImageWidth + 1));
    m->height = static_cast<std::uint16_t>(r.below(kImageHeight + 1));
  }
  m->format = random_enum<ImageFormat>(r, 0, 1);
  m->heading_source = random_enum<HeadingSource>(r, 0, 1);
  m->heading_rad = r.f32();
  m->pixel_bytes = std::uint32_t{m->width} * m->height * 2u;
  std::uint8_t* px = random_pixel_storage();
  r.fill(px, m->pixel_bytes);
  m->pixels = m->pixel_bytes != 0 ? px : nullptr;
}
inline void randomize(Rng& r, Gate* m) {
  m->cx = r.f32();
  m->cy = r.f32();
  m->half_width = r.f32();
  m->half_height = r.f32();
  m->theta = r.f32();
  m->fitness = r.f32();
  m->sides = r.u8();
  m->bearing_rad = r.f32();
  m->elevation_rad = r.f32();
  m->width_rad = r.f32();
  m->height_rad = r.f32();
}
inline void randomize(Rng& r, Result* m) {
  m->frame_seq = r.u32();
  m->board_rx_time = r.u64();
  m->board_done_time = r.u64();
  m->clock_unit = random_enum<ClockUnit>(r, 0, 2);
  for (auto& t : m->stage_time) t = r.u32();
  m->stack_high_water_bytes = r.u32();
  m->stereo_evaluated = r.u16();
  m->stereo_matched = r.u16();
  m->gate_count = static_cast<std::uint8_t>(r.below(kMaxGates + 1));
  for (std::size_t i = 0; i < kMaxGates; ++i) {
    if (i < m->gate_count) {
      randomize(r, &m->gates[i]);
    } else {
      m->gates[i] = Gate{};
    }
  }
  m->door_valid = r.u8();
  randomize(r, &m->door);
  m->droplet.turn_rate_rps = r.f32();
  m->droplet.phase = random_enum<DropletPhase>(r, 0, 2);
  m->droplet.low_texture = r.u8();
  m->droplet.turn_direction = r.i8();
  m->droplet.points_inside = r.u16();
  m->droplet.matches_left = r.u16();
  m->droplet.matches_right = r.u16();
  m->control.turn_rate_rps = r.f32();
  m->control.heading_setpoint_rad = r.f32();
  m->control.state = random_enum<FlightState>(r, 0, 3);
  m->gate_pixel_tests = r.u32();
  m->gate_budget_exhausted = r.u8();
}
inline void randomize(Rng& r, Ping* m) {
  m->nonce = r.u32();
  m->sender_time = r.u64();
}
inline void randomize(Rng& r, Pong* m) {
  m->nonce = r.u32();
  m->ping_sender_time = r.u64();
  m->responder_time = r.u64();
}
template <std::size_t N>
void random_text(Rng& r, std::uint16_t* length, char (&text)[N]) {
  *length = static_cast<std::uint16_t>(r.below(N + 1));
  for (std::size_t i = 0; i < N; ++i) text[i] = i < *length ? static_cast<char>(r.u8()) : '\0';
}
inline void randomize(Rng& r, Log* m) {
  m->level = random_enum<LogLevel>(r, 0, 3);
  random_text(r, &m->length, m->text);
}
inline void randomize(Rng& r, Error* m) {
  m->code = random_enum<ErrorCode>(r, 1, 10);
  m->ref_type = r.u8();
  m->ref_seq = r.u32();
  random_text(r, &m->length, m->text);
}
inline void randomize(Rng&, LinkStatsRequest*) {}
inline void randomize(Rng& r, LinkStats* m) {
  m->frames_ok = r.u32();
  m->bytes_received = r.u32();
  m->bytes_sent = r.u32();
  m->frames_sent = r.u32();
  m->rejected_cobs = r.u32();
  m->rejected_short = r.u32();
  m->rejected_oversize = r.u32();
  m->rejected_crc = r.u32();
  m->rejected_version = r.u32();
  m->rejected_type = r.u32();
  m->rejected_length = r.u32();
  m->rejected_payload = r.u32();
  m->frames_dropped = r.u32();
  m->uart_overrun = r.u32();
  m->uart_framing = r.u32();
  m->uart_noise = r.u32();
  m->rx_ring_dropped = r.u32();
}
inline void randomize(Rng&, Reset*) {}

// ---- golden messages ---------------------------------------------------------------------
// Fixed, realistic values. Changing any of them changes a checked-in golden file.

template <std::size_t N>
void set_text(const char* s, std::uint16_t* length, char (&text)[N]) {
  const std::size_t n = std::strlen(s);
  *length = static_cast<std::uint16_t>(n);
  std::memset(text, 0, N);
  std::memcpy(text, s, n);
}

// Deterministic 128x96 pair, planar: left has 255 non-zero bytes between zeros (exercises full
// 254-byte COBS blocks), right is a diagonal ramp with scattered zeros.
inline const std::uint8_t* golden_pixels() {
  static std::uint8_t px[kFramePairBytes];
  static bool init = false;
  if (!init) {
    for (std::size_t i = 0; i < kImagePixels; ++i) {
      px[i] = static_cast<std::uint8_t>(i & 0xFF);
      const std::size_t x = i % kImageWidth, y = i / kImageWidth;
      px[kImagePixels + i] = static_cast<std::uint8_t>((x * 3 + y * 5) & 0xFF);
    }
    init = true;
  }
  return px;
}

template <class M>
M golden();

template <>
inline Hello golden<Hello>() {
  Hello m;
  m.schema_hash = 0xC0FFEE01u;  // fixed, so the vector does not follow the schema hash
  m.host_time_ns = 1234567890123ull;
  return m;
}
template <>
inline BoardInfo golden<BoardInfo>() {
  BoardInfo m;
  std::memcpy(m.firmware_version, "0.1.0", 5);
  std::memcpy(m.build_id, "3f2a9c1d7e6b", 12);
  m.schema_hash = 0xC0FFEE01u;
  m.cpu_hz = 168000000;
  m.ram_bytes = 131072;
  m.ccm_bytes = 65536;
  m.static_ram_bytes = 98304;
  m.static_ccm_bytes = 40960;
  m.max_payload = 24604;
  m.capabilities = kCapStereo | kCapDroplet | kCapSnakeGate | kCapControl | kCapFrameInjection |
                   kCapStackWatermark;
  m.frame_buffers = 2;
  m.clock_unit = ClockUnit::kCycles;
  m.clock_hz = 168000000;
  return m;
}
template <>
inline Configure golden<Configure>() {
  return Configure{};  // the reference parameters
}
template <>
inline Ack golden<Ack>() {
  Ack m;
  m.acked_type = MsgType::kConfigure;
  m.acked_seq = 42;
  m.status = AckStatus::kOk;
  return m;
}
template <>
inline FramePair golden<FramePair>() {
  FramePair m;
  m.frame_seq = 7;
  m.host_time_ns = 1000000000ull + 7 * 38461538ull;
  m.width = kImageWidth;
  m.height = kImageHeight;
  m.format = ImageFormat::kGray8Planar;
  m.heading_source = HeadingSource::kImu;
  m.heading_rad = 1.5f;  // 0x3FC00000
  m.pixels = golden_pixels();
  m.pixel_bytes = static_cast<std::uint32_t>(kFramePairBytes);
  return m;
}
inline Gate golden_gate(float cx, float cy) {
  Gate g;
  g.cx = cx;
  g.cy = cy;
  g.half_width = 12.5f;
  g.half_height = 30.0f;
  g.theta = 0.0625f;
  g.fitness = 0.75f;
  g.sides = 3;
  g.bearing_rad = (cx - 64.0f) / 128.0f * 1.0018f;
  g.elevation_rad = -(cy - 48.0f) / 96.0f * 0.7767f;
  g.width_rad = 0.1957f;
  g.height_rad = 0.4854f;
  return g;
}
template <>
inline Result golden<Result>() {
  Result m;
  m.frame_seq = 7;
  m.board_rx_time = 1000;
  m.board_done_time = 6001000;
  m.clock_unit = ClockUnit::kCycles;
  m.stage_time[0] = 3000000;
  m.stage_time[1] = 250000;
  m.stage_time[2] = 1500000;
  m.stage_time[3] = 12000;
  m.stack_high_water_bytes = 6144;
  m.stereo_evaluated = 1500;
  m.stereo_matched = 900;
  m.gate_count = 2;
  m.gates[0] = golden_gate(70.0f, 40.0f);
  m.gates[1] = golden_gate(20.5f, 60.25f);
  m.door_valid = 1;
  m.door = m.gates[0];
  m.droplet.turn_rate_rps = 1.0f;
  m.droplet.phase = DropletPhase::kAvoiding;
  m.droplet.low_texture = 0;
  m.droplet.turn_direction = -1;
  m.droplet.points_inside = 14;
  m.droplet.matches_left = 420;
  m.droplet.matches_right = 480;
  m.control.turn_rate_rps = -0.25f;
  m.control.heading_setpoint_rad = 0.1f;
  m.control.state = FlightState::kTrackDoor;
  m.gate_pixel_tests = 16000;
  m.gate_budget_exhausted = 1;
  return m;
}
template <>
inline Ping golden<Ping>() {
  Ping m;
  m.nonce = 0xDEADBEEFu;
  m.sender_time = 123456789;
  return m;
}
template <>
inline Pong golden<Pong>() {
  Pong m;
  m.nonce = 0xDEADBEEFu;
  m.ping_sender_time = 123456789;
  m.responder_time = 987654321;
  return m;
}
template <>
inline Log golden<Log>() {
  Log m;
  m.level = LogLevel::kWarn;
  set_text("droplet: low texture, turning", &m.length, m.text);
  return m;
}
template <>
inline Error golden<Error>() {
  Error m;
  m.code = ErrorCode::kNoCredit;
  m.ref_type = static_cast<std::uint8_t>(MsgType::kFramePair);
  m.ref_seq = 99;
  set_text("no free frame buffer", &m.length, m.text);
  return m;
}
template <>
inline LinkStatsRequest golden<LinkStatsRequest>() {
  return {};
}
template <>
inline LinkStats golden<LinkStats>() {
  LinkStats m;
  m.frames_ok = 1000;
  m.bytes_received = 24700000;
  m.bytes_sent = 120000;
  m.frames_sent = 1002;
  m.rejected_cobs = 1;
  m.rejected_short = 2;
  m.rejected_oversize = 3;
  m.rejected_crc = 4;
  m.rejected_version = 5;
  m.rejected_type = 6;
  m.rejected_length = 7;
  m.rejected_payload = 8;
  m.frames_dropped = 9;
  m.uart_overrun = 10;
  m.uart_framing = 11;
  m.uart_noise = 12;
  m.rx_ring_dropped = 13;
  return m;
}
template <>
inline Reset golden<Reset>() {
  return {};
}

// Header fields of the golden frames: a seq per type, the board flag on board -> host types.
template <class M>
std::uint32_t golden_seq() {
  return 0x100u + static_cast<std::uint32_t>(kTypeOf<M>);
}
template <class M>
std::uint16_t golden_flags() {
  switch (kTypeOf<M>) {
    case MsgType::kBoardInfo:
    case MsgType::kAck:
    case MsgType::kResult:
    case MsgType::kLog:
    case MsgType::kError:
    case MsgType::kLinkStats:
      return kFlagFromBoard;
    default:
      return 0;
  }
}

// "FRAME_PAIR" -> "frame_pair"
template <class M>
std::string file_stem() {
  std::string s = detail::Layout<M>::kName;
  for (char& c : s) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return s;
}

template <class M>
std::vector<std::uint8_t> encode_to_vector(const M& msg, std::uint32_t seq, std::uint16_t flags) {
  std::vector<std::uint8_t> out(max_frame_size<M>());
  std::size_t n = 0;
  if (encode_frame(msg, seq, flags, ByteSpan(out.data(), out.size()), &n) != Status::kOk) {
    return {};
  }
  out.resize(n);
  return out;
}

// ---- hex files ---------------------------------------------------------------------------

inline std::string to_hex(const std::uint8_t* p, std::size_t n, std::size_t per_line = 32) {
  static const char* kHex = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    s += kHex[p[i] >> 4];
    s += kHex[p[i] & 0xF];
    s += (i + 1) % per_line == 0 || i + 1 == n ? '\n' : ' ';
  }
  return s;
}

// Lines starting with '#' are comments; everything else is whitespace-separated hex bytes.
inline bool parse_hex(const std::string& text, std::vector<std::uint8_t>* out) {
  out->clear();
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '#') continue;
    std::istringstream words(line);
    std::string w;
    while (words >> w) {
      if (w.size() != 2) return false;
      std::size_t used = 0;
      const unsigned long v = std::stoul(w, &used, 16);
      if (used != 2) return false;
      out->push_back(static_cast<std::uint8_t>(v));
    }
  }
  return true;
}

inline bool read_file(const std::string& path, std::string* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::ostringstream ss;
  ss << f.rdbuf();
  *out = ss.str();
  return true;
}

// Applies f.template operator()<M>() for every message type.
template <class F>
void for_each_message_type(F&& f) {
  f.template operator()<Hello>();
  f.template operator()<BoardInfo>();
  f.template operator()<Configure>();
  f.template operator()<Ack>();
  f.template operator()<FramePair>();
  f.template operator()<Result>();
  f.template operator()<Ping>();
  f.template operator()<Pong>();
  f.template operator()<Log>();
  f.template operator()<Error>();
  f.template operator()<LinkStatsRequest>();
  f.template operator()<LinkStats>();
  f.template operator()<Reset>();
}

}  // namespace stereohil::proto::testing
