// The wire layout of every message, written down once.
//
// Layout<M>::visit() lists the fields of M in wire order. The encoder, the decoder, the size
// calculations and the schema text behind kSchemaHash (schema.h) are all visitors of this one
// list, so the bytes on the wire and the hash that guards them cannot drift apart.
//
// Visitor operations (V is any visitor, T is M or const M):
//   field(x, name)                      u8 / u16 / u32 / u64 / i8 / f32, little-endian
//   chars(arr, name)                    char[N] as-is (zero padded by the sender)
//   enumeration(e, desc, name)          underlying integer; decode rejects values outside desc
//   array(arr, name)                    fixed array of field() values
//   pad(n, name)                        n zero bytes (receivers reject non-zero)
//   nested(obj, name)                   a sub-structure with its own Layout<>
//   counted(count, arr, cname, name)    u8 count, then count elements (count <= N)
//   text(length, arr, lname, name)      u16 length, then length chars (length <= N)
//   pixels(bytes, ptr, expected, bname, name)   the bytes; `bytes` (visited just before as a
//                                       u32 field) must equal expected and be <= kMaxPixelBytes
#pragma once
#include <cstddef>
#include <cstdint>

#include "stereohil/protocol/messages.h"

namespace stereohil::proto::detail {

// Wire description of an enum: schema text of its values and the accepted raw range.
struct EnumDesc {
  const char* schema;
  std::uint32_t min;
  std::uint32_t max;
};

// Largest pixel block of a FRAME_PAIR: one full pair of the board's images. Smaller geometries
// are legal on the wire (tests, other sensors); larger ones are not, so every payload has a
// bound the board can size its buffers by.
constexpr std::size_t kMaxPixelBytes = kFramePairBytes;

template <class E>
constexpr std::uint32_t raw_value(E e) {
  return static_cast<std::uint32_t>(e);
}

// Each EnumDesc restates its enum's values; the asserts make any edit of messages.h that would
// silently change the wire meaning stop the build here instead.
inline constexpr EnumDesc kMsgTypeEnum{
    "MsgType{hello=1,board_info=2,configure=3,ack=4,frame_pair=5,result=6,ping=7,pong=8,"
    "log=9,error=10,link_stats_request=11,link_stats=12,reset=13}",
    1, 13};
static_assert(raw_value(MsgType::kHello) == 1 && raw_value(MsgType::kBoardInfo) == 2 &&
              raw_value(MsgType::kConfigure) == 3 && raw_value(MsgType::kAck) == 4 &&
              raw_value(MsgType::kFramePair) == 5 && raw_value(MsgType::kResult) == 6 &&
              raw_value(MsgType::kPing) == 7 && raw_value(MsgType::kPong) == 8 &&
              raw_value(MsgType::kLog) == 9 && raw_value(MsgType::kError) == 10 &&
              raw_value(MsgType::kLinkStatsRequest) == 11 &&
              raw_value(MsgType::kLinkStats) == 12 && raw_value(MsgType::kReset) == 13);

inline constexpr EnumDesc kClockUnitEnum{"ClockUnit{ns=0,instructions=1,cycles=2}", 0, 2};
static_assert(raw_value(ClockUnit::kNanoseconds) == 0 &&
              raw_value(ClockUnit::kInstructions) == 1 && raw_value(ClockUnit::kCycles) == 2);

inline constexpr EnumDesc kImageFormatEnum{"ImageFormat{gray8_planar=0,gray8_interleaved=1}",
                                           0, 1};
static_assert(raw_value(ImageFormat::kGray8Planar) == 0 &&
              raw_value(ImageFormat::kGray8Interleaved) == 1);

inline constexpr EnumDesc kHeadingSourceEnum{"HeadingSource{none=0,imu=1}", 0, 1};
static_assert(raw_value(HeadingSource::kNone) == 0 && raw_value(HeadingSource::kImu) == 1);

inline constexpr EnumDesc kAckStatusEnum{"AckStatus{ok=0,rejected=1}", 0, 1};
static_assert(raw_value(AckStatus::kOk) == 0 && raw_value(AckStatus::kRejected) == 1);

inline constexpr EnumDesc kDropletPhaseEnum{"DropletPhase{straight=0,avoiding=1,clearing=2}", 0,
                                            2};
static_assert(raw_value(DropletPhase::kStraight) == 0 &&
              raw_value(DropletPhase::kAvoiding) == 1 &&
              raw_value(DropletPhase::kClearing) == 2);

inline constexpr EnumDesc kFlightStateEnum{
    "FlightState{explore=0,track_door=1,traverse=2,offset=3}", 0, 3};
static_assert(raw_value(FlightState::kExplore) == 0 && raw_value(FlightState::kTrackDoor) == 1 &&
              raw_value(FlightState::kTraverse) == 2 && raw_value(FlightState::kOffset) == 3);

inline constexpr EnumDesc kLogLevelEnum{"LogLevel{debug=0,info=1,warn=2,error=3}", 0, 3};
static_assert(raw_value(LogLevel::kDebug) == 0 && raw_value(LogLevel::kInfo) == 1 &&
              raw_value(LogLevel::kWarn) == 2 && raw_value(LogLevel::kError) == 3);

inline constexpr EnumDesc kErrorCodeEnum{
    "ErrorCode{bad_frame=1,bad_version=2,unknown_type=3,bad_payload=4,schema_mismatch=5,"
    "not_configured=6,no_credit=7,bad_image=8,bad_params=9,internal=10}",
    1, 10};
static_assert(raw_value(ErrorCode::kBadFrame) == 1 && raw_value(ErrorCode::kBadVersion) == 2 &&
              raw_value(ErrorCode::kUnknownType) == 3 && raw_value(ErrorCode::kBadPayload) == 4 &&
              raw_value(ErrorCode::kSchemaMismatch) == 5 &&
              raw_value(ErrorCode::kNotConfigured) == 6 && raw_value(ErrorCode::kNoCredit) == 7 &&
              raw_value(ErrorCode::kBadImage) == 8 && raw_value(ErrorCode::kBadParams) == 9 &&
              raw_value(ErrorCode::kInternal) == 10);

// Tripwire for fields added to messages.h but not to a Layout<> below (C++17 cannot enumerate
// members). If one of these fires: add the field to the Layout in wire order, regenerate the
// golden vectors, and bump the pinned schema hash in tests/protocol/schema_test.cc.
static_assert(sizeof(Hello) == 16, "Hello changed: update Layout<Hello>");
static_assert(sizeof(BoardInfo) == 96, "BoardInfo changed: update Layout<BoardInfo>");
static_assert(sizeof(AlgorithmParams) == 112, "AlgorithmParams changed: update its Layout");
static_assert(sizeof(Ack) == 12, "Ack changed: update Layout<Ack>");
static_assert(sizeof(FramePair) == (sizeof(void*) == 8 ? 48 : 40), "FramePair changed: update Layout<FramePair>");
static_assert(sizeof(Gate) == 44, "Gate changed: update Layout<Gate>");
static_assert(sizeof(DropletOutput) == 16, "DropletOutput changed");
static_assert(sizeof(ControlOutput) == 12, "ControlOutput changed");
static_assert(sizeof(Result) == 1240, "Result changed: update Layout<Result>");
static_assert(sizeof(Ping) == 16 && sizeof(Pong) == 24, "Ping/Pong changed");
static_assert(sizeof(Log) == 204, "Log changed: update Layout<Log>");
static_assert(sizeof(Error) == 212, "Error changed: update Layout<Error>");
static_assert(sizeof(LinkStats) == 68, "LinkStats changed: update Layout<LinkStats>");
static_assert(sizeof(float) == 4 && __FLT_MANT_DIG__ == 24, "floats must be IEEE binary32");

template <class M>
struct Layout;  // only the specialisations below exist: an unknown M does not compile

// ---- sub-structures ----------------------------------------------------------------------

template <>
struct Layout<AlgorithmParams> {
  static constexpr const char* kName = "AlgorithmParams";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.seed, "seed");
    v.field(m.min_disparity, "min_disparity");
    v.field(m.disparity_range, "disparity_range");
    v.field(m.gradient_threshold, "gradient_threshold");
    v.field(m.distinct_ratio_q8, "distinct_ratio_q8");
    v.field(m.subpixel, "subpixel");
    v.field(m.speed_mps, "speed_mps");
    v.field(m.avoid_rate_rps, "avoid_rate_rps");
    v.field(m.margin_m, "margin_m");
    v.field(m.reaction_time_s, "reaction_time_s");
    v.field(m.half_height_m, "half_height_m");
    v.field(m.focal_px, "focal_px");
    v.field(m.baseline_m, "baseline_m");
    v.field(m.inside_threshold, "inside_threshold");
    v.field(m.min_side_matches, "min_side_matches");
    v.field(m.clear_frames, "clear_frames");
    v.field(m.n_samples, "n_samples");
    v.field(m.n_max_gates, "n_max_gates");
    v.field(m.min_side_px, "min_side_px");
    v.field(m.gray_min, "gray_min");
    v.field(m.gray_max, "gray_max");
    v.field(m.min_fitness, "min_fitness");
    v.field(m.door_aspect_min, "door_aspect_min");
    v.field(m.door_centerline_max, "door_centerline_max");
    v.field(m.door_sides, "door_sides");
    v.field(m.bearing_lpf_alpha, "bearing_lpf_alpha");
    v.field(m.max_heading_error_rad, "max_heading_error_rad");
    v.field(m.door_confirm_frames, "door_confirm_frames");
    v.field(m.door_close_height_rad, "door_close_height_rad");
    v.field(m.traverse_time_s, "traverse_time_s");
    v.field(m.offset_angle_rad, "offset_angle_rad");
    v.field(m.offset_time_s, "offset_time_s");
    v.field(m.frame_period_s, "frame_period_s");
    v.field(m.heading_gain_per_s, "heading_gain_per_s");
    v.field(m.gray_ratio_q8, "gray_ratio_q8");
    v.field(m.max_turn_rate_rps, "max_turn_rate_rps");
  }
};

template <>
struct Layout<Gate> {
  static constexpr const char* kName = "Gate";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.cx, "cx");
    v.field(m.cy, "cy");
    v.field(m.half_width, "half_width");
    v.field(m.half_height, "half_height");
    v.field(m.theta, "theta");
    v.field(m.fitness, "fitness");
    v.field(m.sides, "sides");
    v.field(m.bearing_rad, "bearing_rad");
    v.field(m.elevation_rad, "elevation_rad");
    v.field(m.width_rad, "width_rad");
    v.field(m.height_rad, "height_rad");
  }
};

template <>
struct Layout<DropletOutput> {
  static constexpr const char* kName = "DropletOutput";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.turn_rate_rps, "turn_rate_rps");
    v.enumeration(m.phase, kDropletPhaseEnum, "phase");
    v.field(m.low_texture, "low_texture");
    v.field(m.turn_direction, "turn_direction");
    v.field(m.points_inside, "points_inside");
    v.field(m.matches_left, "matches_left");
    v.field(m.matches_right, "matches_right");
  }
};

template <>
struct Layout<ControlOutput> {
  static constexpr const char* kName = "ControlOutput";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.turn_rate_rps, "turn_rate_rps");
    v.field(m.heading_setpoint_rad, "heading_setpoint_rad");
    v.enumeration(m.state, kFlightStateEnum, "state");
  }
};

// ---- messages ------------------------------------------------------------------------------

template <>
struct Layout<Hello> {
  static constexpr MsgType kType = MsgType::kHello;
  static constexpr const char* kName = "HELLO";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.schema_hash, "schema_hash");
    v.field(m.host_time_ns, "host_time_ns");
  }
};

template <>
struct Layout<BoardInfo> {
  static constexpr MsgType kType = MsgType::kBoardInfo;
  static constexpr const char* kName = "BOARD_INFO";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.chars(m.firmware_version, "firmware_version");
    v.chars(m.build_id, "build_id");
    v.field(m.schema_hash, "schema_hash");
    v.field(m.cpu_hz, "cpu_hz");
    v.field(m.ram_bytes, "ram_bytes");
    v.field(m.ccm_bytes, "ccm_bytes");
    v.field(m.static_ram_bytes, "static_ram_bytes");
    v.field(m.static_ccm_bytes, "static_ccm_bytes");
    v.field(m.max_payload, "max_payload");
    v.field(m.capabilities, "capabilities");
    v.field(m.frame_buffers, "frame_buffers");
    v.enumeration(m.clock_unit, kClockUnitEnum, "clock_unit");
    v.field(m.clock_hz, "clock_hz");
  }
};

template <>
struct Layout<Configure> {
  static constexpr MsgType kType = MsgType::kConfigure;
  static constexpr const char* kName = "CONFIGURE";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.nested(m.params, "params");
  }
};

template <>
struct Layout<Ack> {
  static constexpr MsgType kType = MsgType::kAck;
  static constexpr const char* kName = "ACK";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.enumeration(m.acked_type, kMsgTypeEnum, "acked_type");
    v.field(m.acked_seq, "acked_seq");
    v.enumeration(m.status, kAckStatusEnum, "status");
  }
};

template <>
struct Layout<FramePair> {
  static constexpr MsgType kType = MsgType::kFramePair;
  static constexpr const char* kName = "FRAME_PAIR";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.frame_seq, "frame_seq");
    v.field(m.host_time_ns, "host_time_ns");
    v.field(m.width, "width");
    v.field(m.height, "height");
    v.enumeration(m.format, kImageFormatEnum, "format");
    v.enumeration(m.heading_source, kHeadingSourceEnum, "heading_source");
    // Puts heading_rad at payload offset 20 and the pixels at payload offset 28 = frame offset 40:
    // word aligned in a word-aligned receive buffer, so the board's vision code may use 32-bit
    // loads on them directly.
    v.pad(2, "reserved");
    v.field(m.heading_rad, "heading_rad");
    v.field(m.pixel_bytes, "pixel_bytes");
    // width and height were visited above, so a decoder has already filled them in here.
    v.pixels(m.pixel_bytes, m.pixels,
             std::uint32_t{m.width} * std::uint32_t{m.height} * std::uint32_t{2},
             "pixel_bytes", "pixels");
  }
};

template <>
struct Layout<Result> {
  static constexpr MsgType kType = MsgType::kResult;
  static constexpr const char* kName = "RESULT";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.frame_seq, "frame_seq");
    v.field(m.board_rx_time, "board_rx_time");
    v.field(m.board_done_time, "board_done_time");
    v.enumeration(m.clock_unit, kClockUnitEnum, "clock_unit");
    v.array(m.stage_time, "stage_time");
    v.field(m.stack_high_water_bytes, "stack_high_water_bytes");
    v.field(m.stereo_evaluated, "stereo_evaluated");
    v.field(m.stereo_matched, "stereo_matched");
    v.counted(m.gate_count, m.gates, "gate_count", "gates");
    v.field(m.door_valid, "door_valid");
    v.nested(m.door, "door");
    v.nested(m.droplet, "droplet");
    v.nested(m.control, "control");
    v.field(m.gate_pixel_tests, "gate_pixel_tests");
    v.field(m.gate_budget_exhausted, "gate_budget_exhausted");
  }
};

template <>
struct Layout<Ping> {
  static constexpr MsgType kType = MsgType::kPing;
  static constexpr const char* kName = "PING";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.nonce, "nonce");
    v.field(m.sender_time, "sender_time");
  }
};

template <>
struct Layout<Pong> {
  static constexpr MsgType kType = MsgType::kPong;
  static constexpr const char* kName = "PONG";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.nonce, "nonce");
    v.field(m.ping_sender_time, "ping_sender_time");
    v.field(m.responder_time, "responder_time");
  }
};

template <>
struct Layout<Log> {
  static constexpr MsgType kType = MsgType::kLog;
  static constexpr const char* kName = "LOG";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.enumeration(m.level, kLogLevelEnum, "level");
    v.text(m.length, m.text, "length", "text");
  }
};

template <>
struct Layout<Error> {
  static constexpr MsgType kType = MsgType::kError;
  static constexpr const char* kName = "ERROR";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.enumeration(m.code, kErrorCodeEnum, "code");
    v.field(m.ref_type, "ref_type");
    v.field(m.ref_seq, "ref_seq");
    v.text(m.length, m.text, "length", "text");
  }
};

template <>
struct Layout<LinkStatsRequest> {
  static constexpr MsgType kType = MsgType::kLinkStatsRequest;
  static constexpr const char* kName = "LINK_STATS_REQUEST";
  template <class V, class T>
  static constexpr void visit(V&, T&) {}
};

template <>
struct Layout<LinkStats> {
  static constexpr MsgType kType = MsgType::kLinkStats;
  static constexpr const char* kName = "LINK_STATS";
  template <class V, class T>
  static constexpr void visit(V& v, T& m) {
    v.field(m.frames_ok, "frames_ok");
    v.field(m.bytes_received, "bytes_received");
    v.field(m.bytes_sent, "bytes_sent");
    v.field(m.frames_sent, "frames_sent");
    v.field(m.rejected_cobs, "rejected_cobs");
    v.field(m.rejected_short, "rejected_short");
    v.field(m.rejected_oversize, "rejected_oversize");
    v.field(m.rejected_crc, "rejected_crc");
    v.field(m.rejected_version, "rejected_version");
    v.field(m.rejected_type, "rejected_type");
    v.field(m.rejected_length, "rejected_length");
    v.field(m.rejected_payload, "rejected_payload");
    v.field(m.frames_dropped, "frames_dropped");
    v.field(m.uart_overrun, "uart_overrun");
    v.field(m.uart_framing, "uart_framing");
    v.field(m.uart_noise, "uart_noise");
    v.field(m.rx_ring_dropped, "rx_ring_dropped");
  }
};

template <>
struct Layout<Reset> {
  static constexpr MsgType kType = MsgType::kReset;
  static constexpr const char* kName = "RESET";
  template <class V, class T>
  static constexpr void visit(V&, T&) {}
};

// <type_traits> is not part of the freestanding set this library limits itself to.
template <class X>
struct RemoveCvRef {
  using type = X;
};
template <class X>
struct RemoveCvRef<const X&> {
  using type = X;
};
template <class X>
struct RemoveCvRef<X&> {
  using type = X;
};

// Calls f(M{}) for every message type in type order; the schema text and tests iterate with it.
template <class F>
constexpr void for_each_message(F&& f) {
  f(Hello{});
  f(BoardInfo{});
  f(Configure{});
  f(Ack{});
  f(FramePair{});
  f(Result{});
  f(Ping{});
  f(Pong{});
  f(Log{});
  f(Error{});
  f(LinkStatsRequest{});
  f(LinkStats{});
  f(Reset{});
}

// ---- size visitors -------------------------------------------------------------------------

// Exact payload size of a given message (counts and lengths as they are, clamped to their
// maxima so a bad message never yields an absurd size; encoding such a message fails anyway).
// With worst_case = true: the largest payload any message of the type can have.
class SizeVisitor {
 public:
  constexpr explicit SizeVisitor(bool worst_case) : worst_case_(worst_case) {}
  constexpr std::size_t size() const { return size_; }

  template <class X>
  constexpr void field(const X&, const char*) {
    size_ += sizeof(X);
  }
  template <std::size_t N>
  constexpr void chars(const char (&)[N], const char*) {
    size_ += N;
  }
  template <class E>
  constexpr void enumeration(const E&, const EnumDesc&, const char*) {
    size_ += sizeof(E);
  }
  template <class X, std::size_t N>
  constexpr void array(const X (&)[N], const char*) {
    size_ += sizeof(X) * N;
  }
  constexpr void pad(std::size_t n, const char*) { size_ += n; }
  template <class S>
  constexpr void nested(const S& s, const char*) {
    Layout<S>::visit(*this, s);
  }
  template <class C, class S, std::size_t N>
  constexpr void counted(const C& count, const S (&items)[N], const char*, const char*) {
    size_ += sizeof(C);
    const std::size_t n = worst_case_ ? N : (count < N ? std::size_t{count} : N);
    for (std::size_t i = 0; i < n; ++i) Layout<S>::visit(*this, items[i]);
  }
  template <std::size_t N>
  constexpr void text(const std::uint16_t& length, const char (&)[N], const char*, const char*) {
    size_ += sizeof(std::uint16_t);
    size_ += worst_case_ ? N : (length < N ? std::size_t{length} : N);
  }
  constexpr void pixels(const std::uint32_t& bytes, const std::uint8_t* const&, std::uint32_t,
                        const char*, const char*) {
    // The pixel_bytes field itself was counted by its own field() call.
    const std::size_t n = bytes < kMaxPixelBytes ? std::size_t{bytes} : kMaxPixelBytes;
    size_ += worst_case_ ? kMaxPixelBytes : n;
  }

 private:
  bool worst_case_;
  std::size_t size_ = 0;
};

template <class M>
constexpr std::size_t payload_size_of(const M& m) {
  SizeVisitor v(false);
  Layout<M>::visit(v, m);
  return v.size();
}

template <class M>
constexpr std::size_t max_payload_size_of() {
  const M m{};
  SizeVisitor v(true);
  Layout<M>::visit(v, m);
  return v.size();
}

}  // namespace stereohil::proto::detail
