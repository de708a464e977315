// Wire protocol v1: message types and their typed payloads.
//
// Every field is little-endian on the wire and encoded field by field (never by memcpy of a
// struct), so padding and host byte order never leak into the byte stream. Floats are IEEE-754
// binary32. PROTOCOL.md gives the byte offsets; the encoders in codec.h are the normative layout.
#pragma once
#include <cstddef>
#include <cstdint>

namespace stereohil::proto {

constexpr std::uint8_t kProtocolVersion = 1;

// Image geometry of the board in stereo mode (docs/DESIGN.md "The board").
constexpr std::uint16_t kImageWidth = 128;
constexpr std::uint16_t kImageHeight = 96;
constexpr std::size_t kImagePixels = std::size_t{kImageWidth} * kImageHeight;  // 12,288
constexpr std::size_t kFramePairBytes = 2 * kImagePixels;                       // 24,576

// Gates reported per result; equal to the largest allowed n_max_gates.
constexpr std::size_t kMaxGates = 25;
// Longest text in LOG / ERROR messages (bytes, no terminator on the wire).
constexpr std::size_t kMaxText = 200;
constexpr std::size_t kVersionTextLen = 16;  // BOARD_INFO firmware_version, zero-padded
constexpr std::size_t kBuildIdLen = 32;      // BOARD_INFO build_id, zero-padded

enum class MsgType : std::uint8_t {
  kHello = 0x01,       // host -> board: start of handshake
  kBoardInfo = 0x02,   // board -> host: identity, capabilities, credits
  kConfigure = 0x03,   // host -> board: all algorithm parameters and the PRNG seed
  kAck = 0x04,         // board -> host: CONFIGURE / RESET accepted
  kFramePair = 0x05,   // host -> board: one stereo pair
  kResult = 0x06,      // board -> host: everything computed for one pair (returns one credit)
  kPing = 0x07,        // either direction
  kPong = 0x08,        // reply to PING
  kLog = 0x09,         // board -> host: text log line
  kError = 0x0A,       // board -> host: NACK of a message, or a fault
  kLinkStatsRequest = 0x0B,  // host -> board
  kLinkStats = 0x0C,   // board -> host: decoder counters of the board side
  kReset = 0x0D,       // host -> board: drop frames and configuration; the handshake stays
};

constexpr bool is_known_type(std::uint8_t t) { return t >= 0x01 && t <= 0x0D; }

// Header flags.
constexpr std::uint16_t kFlagFromBoard = 0x0001;  // set on every board -> host message
constexpr std::uint16_t kFlagKnownMask = 0x0001;  // other bits are reserved, sent as 0, ignored

// Unit of board timestamps and stage timings (docs/DESIGN.md "Timing domains").
enum class ClockUnit : std::uint8_t {
  kNanoseconds = 0,   // host stub: steady clock
  kInstructions = 1,  // emulated board: TIM2 under -icount shift=0
  kCycles = 2,        // real board: DWT CYCCNT
};

// Capability bits in BOARD_INFO.
constexpr std::uint32_t kCapStereo = 1u << 0;
constexpr std::uint32_t kCapDroplet = 1u << 1;
constexpr std::uint32_t kCapSnakeGate = 1u << 2;
constexpr std::uint32_t kCapControl = 1u << 3;
constexpr std::uint32_t kCapFrameInjection = 1u << 4;
constexpr std::uint32_t kCapStackWatermark = 1u << 5;

// Where a FRAME_PAIR's heading comes from (docs/DESIGN.md "Control").
enum class HeadingSource : std::uint8_t {
  kNone = 0,  // no measured heading: heading_rad is 0 and the core dead-reckons its heading
  kImu = 1,   // the autopilot's IMU heading (in HIL: the vehicle model's simulated IMU)
};

enum class ImageFormat : std::uint8_t {
  kGray8Planar = 0,       // left image (row-major) followed by right image
  kGray8Interleaved = 1,  // camera-DMA order: left = even byte, right = odd byte
};

struct Hello {
  std::uint32_t schema_hash = 0;   // kSchemaHash of the host build
  std::uint64_t host_time_ns = 0;  // host steady clock at send
};

struct BoardInfo {
  char firmware_version[kVersionTextLen] = {};  // e.g. "0.1.0"
  char build_id[kBuildIdLen] = {};              // e.g. git sha
  std::uint32_t schema_hash = 0;
  std::uint32_t cpu_hz = 0;           // 168,000,000 on the board; 0 when unknown (host stub)
  std::uint32_t ram_bytes = 0;        // SRAM size
  std::uint32_t ccm_bytes = 0;        // CCM size (0 where absent)
  std::uint32_t static_ram_bytes = 0; // .data + .bss (+ reserved stack) placed in SRAM
  std::uint32_t static_ccm_bytes = 0; // sections placed in CCM
  std::uint32_t max_payload = 0;      // largest payload the board accepts
  std::uint32_t capabilities = 0;     // kCap* bits
  std::uint8_t frame_buffers = 0;     // credits: frames the host may have in flight
  ClockUnit clock_unit = ClockUnit::kNanoseconds;
  std::uint64_t clock_hz = 0;         // board clock ticks per second (0 for instructions)
};

// All algorithm parameters (docs/DESIGN.md "Algorithms", which also gives each default's
// origin). The firmware core uses this very struct as its configuration (core::Params), so
// CONFIGURE maps onto it 1:1.
struct AlgorithmParams {
  // PRNG seed for the snake-gate samples: each frame's xorshift32 stream is seeded from
  // (seed, frame_seq) through a mixing hash (core::frame_seed).
  std::uint32_t seed = 0x2545F491u;

  // 3.1 SAD stereo
  std::uint8_t min_disparity = 0;         // calibration offset, px
  std::uint8_t disparity_range = 20;      // 1..20 candidates: min .. min+range-1
  std::uint16_t gradient_threshold = 20;  // |I(x+1)-I(x-1)| local max must exceed this
  std::uint16_t distinct_ratio_q8 = 358;  // second best > ratio * best; 1.4 * 256 = 358
  std::uint8_t subpixel = 1;              // 0 = integer disparities only

  // 3.2 Droplet
  float speed_mps = 0.7f;          // forward trim speed
  float avoid_rate_rps = 1.0f;     // commanded avoidance turn rate
  float margin_m = 0.3f;           // added to the turn radius
  float reaction_time_s = 0.4f;    // straight path flown before the turn takes effect
  float half_height_m = 0.4f;      // vertical half-extent of the droplet volume
  float focal_px = 116.9f;
  float baseline_m = 0.06f;
  std::uint16_t inside_threshold = 10;   // points inside the droplet that trigger a turn
  std::uint16_t min_side_matches = 15;   // fewer matches on a half image = too little texture
  std::uint8_t clear_frames = 3;         // droplet clear this many frames -> straight flight

  // 3.3 Snake-gate
  std::uint16_t n_samples = 1000;
  std::uint8_t n_max_gates = 25;   // <= kMaxGates
  std::uint8_t min_side_px = 10;
  std::uint8_t gray_min = 5;       // target colour range, inclusive
  std::uint8_t gray_max = 108;
  float min_fitness = 0.15f;       // f_min

  // 3.4 Door filters
  float door_aspect_min = 1.2f;          // half_height >= aspect * half_width
  float door_centerline_max = 0.5f;      // > this share of a centre line in range = not open
  std::uint8_t door_sides = 3;

  // 3.5 Heading control and state machine
  float bearing_lpf_alpha = 0.3f;        // set-point += alpha * (door bearing - set-point)
  float max_heading_error_rad = 0.5f;    // integrator limit of the rate-command set-point
  std::uint8_t door_confirm_frames = 3;  // consecutive detections EXPLORE -> TRACK_DOOR
  float door_close_height_rad = 0.6f;    // door angular height that ends TRACK_DOOR
  float traverse_time_s = 5.0f;
  float offset_angle_rad = 0.785398f;    // 45 degrees
  float offset_time_s = 1.0f;
  float frame_period_s = 1.0f / 26.0f;   // time step of the state machine
  // With a measured heading (FRAME_PAIR heading_source imu): turn rate = feed-forward +
  // gain * (set-point - measured heading), 1/s. 2 /s damps the vehicle's 0.25 s yaw lag at
  // zeta = 0.7 (docs/DESIGN.md "Control"). Unused without a measured heading.
  float heading_gain_per_s = 2.0f;
  // 3.3 Snake-gate, exposure-following colour range: when non-zero, the range's upper bound at a
  // pixel is min(gray_max, gray_ratio_q8 / 256 x the local bright level: the brightest pixel within
  // about 20 px), so the range follows auto-exposure gain and vignetting; 0 = the fixed range
  // gray_min..gray_max (docs/DESIGN.md "Snake-gate").
  std::uint8_t gray_ratio_q8 = 115;  // 0.45
  // 3.2 / 3.5 The airframe's fastest turn, rad/s: the limit of every turn-rate command, and the
  // escape turn's rate once the droplet has stayed occupied for the frames the avoid_rate_rps turn
  // takes to sweep half the field of view (docs/DESIGN.md "Droplet"). >= avoid_rate_rps.
  float max_turn_rate_rps = 1.8f;
};

struct Configure {
  AlgorithmParams params;
};

enum class AckStatus : std::uint8_t { kOk = 0, kRejected = 1 };

struct Ack {
  MsgType acked_type = MsgType::kConfigure;
  std::uint32_t acked_seq = 0;
  AckStatus status = AckStatus::kOk;
};

// FRAME_PAIR payload refers to pixel bytes in the caller's buffer (encoder) or in the decoder's
// frame buffer (decoder): no copy, valid as long as that buffer is.
struct FramePair {
  std::uint32_t frame_seq = 0;
  std::uint64_t host_time_ns = 0;  // host steady clock at send start
  std::uint16_t width = kImageWidth;
  std::uint16_t height = kImageHeight;
  ImageFormat format = ImageFormat::kGray8Planar;
  // The vehicle's heading as its autopilot measures it (IMU, gyro integrated: drifts), rad, + =
  // left / counter-clockwise, unwrapped or wrapped (the core uses only its frame-to-frame change).
  // kNone: the source has no attitude (recordings, scripted paths); the core then dead-reckons.
  HeadingSource heading_source = HeadingSource::kNone;
  float heading_rad = 0.0f;
  const std::uint8_t* pixels = nullptr;  // width * height * 2 bytes
  std::uint32_t pixel_bytes = 0;
};

struct Gate {
  float cx = 0, cy = 0;                 // px, origin at the top-left pixel centre
  float half_width = 0, half_height = 0;
  float theta = 0;                      // rad
  float fitness = 0;                    // 0..1
  std::uint8_t sides = 0;
  float bearing_rad = 0, elevation_rad = 0;
  float width_rad = 0, height_rad = 0;
};

enum class DropletPhase : std::uint8_t {
  kStraight = 0,
  kAvoiding = 1,     // turning because the droplet is occupied or texture is too low
  kClearing = 2,     // droplet clear, counting clear_frames before straight flight
};

struct DropletOutput {
  float turn_rate_rps = 0;         // signed: + = left (counter-clockwise seen from above)
  DropletPhase phase = DropletPhase::kStraight;
  std::uint8_t low_texture = 0;    // 1 when the decision came from too few matches
  std::int8_t turn_direction = 1;  // +1 / -1
  std::uint16_t points_inside = 0;
  std::uint16_t matches_left = 0, matches_right = 0;  // matches per image half
};

enum class FlightState : std::uint8_t {
  kExplore = 0,
  kTrackDoor = 1,
  kTraverse = 2,
  kOffset = 3,
};

struct ControlOutput {
  float turn_rate_rps = 0;
  float heading_setpoint_rad = 0;  // relative to the heading at the start of the run
  FlightState state = FlightState::kExplore;
};

enum class Stage : std::uint8_t { kStereo = 0, kDroplet = 1, kSnakeGate = 2, kControl = 3 };
constexpr std::size_t kStageCount = 4;

struct Result {
  std::uint32_t frame_seq = 0;
  std::uint64_t board_rx_time = 0;    // board clock, result.clock_unit units
  std::uint64_t board_done_time = 0;
  ClockUnit clock_unit = ClockUnit::kNanoseconds;
  std::uint32_t stage_time[kStageCount] = {};  // per-stage board time, same unit
  std::uint32_t stack_high_water_bytes = 0;    // 0 when not measured
  std::uint16_t stereo_evaluated = 0;
  std::uint16_t stereo_matched = 0;
  std::uint8_t gate_count = 0;                 // <= kMaxGates
  Gate gates[kMaxGates];
  std::uint8_t door_valid = 0;
  Gate door;
  DropletOutput droplet;
  ControlOutput control;
  std::uint32_t gate_pixel_tests = 0;     // snake-gate work this frame, pixel tests
  std::uint8_t gate_budget_exhausted = 0; // 1 when the pixel-test bound ended the search
};

struct Ping {
  std::uint32_t nonce = 0;
  std::uint64_t sender_time = 0;
};

struct Pong {
  std::uint32_t nonce = 0;
  std::uint64_t ping_sender_time = 0;  // echoed
  std::uint64_t responder_time = 0;    // responder's clock
};

enum class LogLevel : std::uint8_t { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

struct Log {
  LogLevel level = LogLevel::kInfo;
  std::uint16_t length = 0;
  char text[kMaxText] = {};
};

enum class ErrorCode : std::uint16_t {
  kBadFrame = 1,        // damaged frame (CRC, COBS, length): ref_* unknown
  kBadVersion = 2,
  kUnknownType = 3,
  kBadPayload = 4,      // known type, payload does not decode
  kSchemaMismatch = 5,
  kNotConfigured = 6,   // FRAME_PAIR before CONFIGURE
  kNoCredit = 7,        // FRAME_PAIR while every frame buffer is busy
  kBadImage = 8,        // wrong size or format
  kBadParams = 9,       // CONFIGURE values out of range
  kInternal = 10,
};

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::uint8_t ref_type = 0;   // type of the offending message (0 = unknown)
  std::uint32_t ref_seq = 0;   // its header sequence number (0 = unknown)
  std::uint16_t length = 0;
  char text[kMaxText] = {};
};

struct LinkStatsRequest {};

// Counters of a stream decoder, also the LINK_STATS payload.
struct LinkStats {
  std::uint32_t frames_ok = 0;
  std::uint32_t bytes_received = 0;
  std::uint32_t bytes_sent = 0;
  std::uint32_t frames_sent = 0;
  std::uint32_t rejected_cobs = 0;
  std::uint32_t rejected_short = 0;
  std::uint32_t rejected_oversize = 0;
  std::uint32_t rejected_crc = 0;
  std::uint32_t rejected_version = 0;
  std::uint32_t rejected_type = 0;
  std::uint32_t rejected_length = 0;  // header length field disagrees with the frame
  std::uint32_t rejected_payload = 0; // set by the receiver when a typed decode fails
  std::uint32_t frames_dropped = 0;   // board: FRAME_PAIR without a free buffer
  // The board's link driver (0 where a link has no such thing: USB, the stub, the host's side).
  std::uint32_t uart_overrun = 0;     // USART overrun: a byte arrived before the last was read
  std::uint32_t uart_framing = 0;     // USART framing error: no stop bit (baud mismatch, break)
  std::uint32_t uart_noise = 0;       // USART noise flag: the bit samples disagreed
  std::uint32_t rx_ring_dropped = 0;  // bytes lost because the driver's receive ring was full
};

struct Reset {};

}  // namespace stereohil::proto
