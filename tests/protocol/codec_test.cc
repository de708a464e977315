#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "message_types.h"
#include "test_support.h"

namespace stereohil::proto {
namespace {

using testing::equal;
using testing::golden;
using testing::Rng;
using Bytes = std::vector<std::uint8_t>;

template <class M>
Bytes encode_payload_vec(const M& m) {
  Bytes out(max_payload_size<M>() + 8);
  std::size_t n = 0;
  EXPECT_EQ(encode_payload(m, ByteSpan(out.data(), out.size()), &n), Status::kOk);
  out.resize(n);
  return out;
}

template <class M>
Status decode_vec(const Bytes& b, M* out) {
  return decode_payload(ConstByteSpan(b.data(), b.size()), out);
}

template <class M>
class CodecTyped : public ::testing::Test {};
TYPED_TEST_SUITE(CodecTyped, testing::AllMessages, testing::MessageName);

TYPED_TEST(CodecTyped, RandomPayloadRoundTrip) {
  using M = TypeParam;
  Rng rng(0xC0DEC000u + static_cast<unsigned>(kTypeOf<M>));
  for (int i = 0; i < testing::random_iterations<M>(); ++i) {
    M m{};
    testing::randomize(rng, &m);
    const Bytes payload = encode_payload_vec(m);
    ASSERT_EQ(payload.size(), payload_size(m));
    ASSERT_LE(payload.size(), max_payload_size<M>());
    M back{};
    ASSERT_EQ(decode_vec(payload, &back), Status::kOk) << "iteration " << i;
    ASSERT_TRUE(equal(m, back)) << "iteration " << i;
  }
}

TYPED_TEST(CodecTyped, RandomFrameRoundTrip) {
  using M = TypeParam;
  Rng rng(0xF4A3E000u + static_cast<unsigned>(kTypeOf<M>));
  Bytes scratch(kMaxFrameBytes);
  for (int i = 0; i < testing::random_iterations<M>() / 3; ++i) {
    M m{};
    testing::randomize(rng, &m);
    const std::uint32_t seq = rng.u32();
    const std::uint16_t flags = rng.u16();
    const Bytes wire = testing::encode_to_vector(m, seq, flags);
    ASSERT_FALSE(wire.empty());
    ASSERT_LE(wire.size(), encoded_frame_capacity(payload_size(m)));
    ASSERT_EQ(wire.back(), 0);
    for (std::size_t k = 0; k + 1 < wire.size(); ++k) ASSERT_NE(wire[k], 0) << k;
    Frame f;
    ASSERT_EQ(decode_frame(ConstByteSpan(wire.data(), wire.size()),
                           ByteSpan(scratch.data(), scratch.size()), &f),
              Status::kOk);
    EXPECT_EQ(f.header.version, kProtocolVersion);
    EXPECT_EQ(f.header.type, kTypeOf<M>);
    EXPECT_EQ(f.header.seq, seq);
    EXPECT_EQ(f.header.flags, flags);
    EXPECT_EQ(f.header.length, payload_size(m));
    M back{};
    ASSERT_EQ(decode(f, &back), Status::kOk);
    ASSERT_TRUE(equal(m, back)) << "iteration " << i;
  }
}

TYPED_TEST(CodecTyped, EveryTruncationIsTruncated) {
  using M = TypeParam;
  const Bytes payload = encode_payload_vec(golden<M>());
  const std::size_t step = payload.size() > 2000 ? 97 : 1;
  for (std::size_t n = 0; n < payload.size(); n += step) {
    M back{};
    EXPECT_EQ(decode_payload(ConstByteSpan(payload.data(), n), &back), Status::kTruncated) << n;
  }
}

TYPED_TEST(CodecTyped, TrailingBytesAreBadLength) {
  using M = TypeParam;
  Bytes payload = encode_payload_vec(golden<M>());
  payload.push_back(0);
  M back{};
  EXPECT_EQ(decode_vec(payload, &back), Status::kBadLength);
  payload.push_back(0x55);
  EXPECT_EQ(decode_vec(payload, &back), Status::kBadLength);
}

TYPED_TEST(CodecTyped, ShortOutputIsBufferTooSmall) {
  using M = TypeParam;
  const M m = golden<M>();
  const std::size_t need = payload_size(m);
  Bytes out(need + 1, 0xEE);
  for (std::size_t cap : {std::size_t{0}, need / 2, need == 0 ? 0 : need - 1}) {
    if (cap >= need) continue;
    std::size_t n = 7;
    EXPECT_EQ(encode_payload(m, ByteSpan(out.data(), cap), &n), Status::kBufferTooSmall) << cap;
    EXPECT_EQ(n, 0u);
    EXPECT_EQ(out[cap], 0xEE);
  }
  std::size_t n = 0;
  EXPECT_EQ(encode_payload(m, ByteSpan(out.data(), need), &n), Status::kOk);
  EXPECT_EQ(n, need);

  // Whole frames need encoded_frame_capacity(), not a byte less.
  const std::size_t cap = encoded_frame_capacity(need);
  Bytes wire(cap);
  EXPECT_EQ(encode_frame(m, 1, 0, ByteSpan(wire.data(), cap - 1), &n), Status::kBufferTooSmall);
  EXPECT_EQ(encode_frame(m, 1, 0, ByteSpan(wire.data(), cap), &n), Status::kOk);
}

TYPED_TEST(CodecTyped, TypedDecodeChecksTheType) {
  using M = TypeParam;
  const Bytes wire = testing::encode_to_vector(golden<M>(), 5, 0);
  Bytes scratch(wire.size());
  Frame f;
  ASSERT_EQ(decode_frame(ConstByteSpan(wire.data(), wire.size()),
                         ByteSpan(scratch.data(), scratch.size()), &f),
            Status::kOk);
  M ok{};
  EXPECT_EQ(decode(f, &ok), Status::kOk);
  if (kTypeOf<M> != MsgType::kPing) {
    Ping other;
    EXPECT_EQ(decode(f, &other), Status::kWrongType);
  } else {
    Pong other;
    EXPECT_EQ(decode(f, &other), Status::kWrongType);
  }
}

TEST(Codec, PayloadSizes) {
  // The byte counts PROTOCOL.md tabulates.
  EXPECT_EQ(max_payload_size<Hello>(), 12u);
  EXPECT_EQ(max_payload_size<BoardInfo>(), 90u);
  EXPECT_EQ(max_payload_size<Configure>(), 101u);
  EXPECT_EQ(max_payload_size<Ack>(), 6u);
  EXPECT_EQ(max_payload_size<FramePair>(), 28u + kFramePairBytes);
  EXPECT_EQ(max_payload_size<Result>(), 115u + 41u * kMaxGates);
  EXPECT_EQ(max_payload_size<Ping>(), 12u);
  EXPECT_EQ(max_payload_size<Pong>(), 20u);
  EXPECT_EQ(max_payload_size<Log>(), 3u + kMaxText);
  EXPECT_EQ(max_payload_size<Error>(), 9u + kMaxText);
  EXPECT_EQ(max_payload_size<LinkStatsRequest>(), 0u);
  EXPECT_EQ(max_payload_size<LinkStats>(), 68u);
  EXPECT_EQ(max_payload_size<Reset>(), 0u);
  Result r;
  r.gate_count = 3;
  EXPECT_EQ(payload_size(r), 115u + 3u * 41u);
  Log l;
  l.length = 17;
  EXPECT_EQ(payload_size(l), 20u);
}

TEST(Codec, LinkBudgetOfAFramePair) {
  // 12 header + 24,604 payload + 4 crc = 24,620 raw; COBS adds at most 97, plus the delimiter.
  EXPECT_EQ(kFrameOverhead + max_payload_size<FramePair>(), 24620u);
  EXPECT_EQ(max_frame_size<FramePair>(), 24718u);
  EXPECT_EQ(kMaxEncodedFrame, 32899u);
  EXPECT_EQ(kMaxPayload, 32752u);
}

TEST(Codec, KnownFieldOffsets) {
  // Spot checks of PROTOCOL.md's tables against the encoder.
  Ping p;
  p.nonce = 0x04030201u;
  p.sender_time = 0x0C0B0A0908070605ull;
  EXPECT_EQ(encode_payload_vec(p), Bytes({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}));

  Ack a;
  a.acked_type = MsgType::kReset;
  a.acked_seq = 0x11223344u;
  a.status = AckStatus::kRejected;
  EXPECT_EQ(encode_payload_vec(a), Bytes({0x0D, 0x44, 0x33, 0x22, 0x11, 0x01}));

  Error e;
  e.code = ErrorCode::kBadImage;
  e.ref_type = 5;
  e.ref_seq = 0x01020304u;
  testing::set_text("ab", &e.length, e.text);
  EXPECT_EQ(encode_payload_vec(e), Bytes({0x08, 0x00, 0x05, 0x04, 0x03, 0x02, 0x01, 0x02, 0x00,
                                          'a', 'b'}));

  Configure c;  // seed first, then the u8/u16 stereo fields, then floats (0.7f = 0x3F333333)
  const Bytes cb = encode_payload_vec(c);
  EXPECT_EQ(Bytes(cb.begin(), cb.begin() + 15),
            Bytes({0x91, 0xF4, 0x45, 0x25, 0, 20, 20, 0, 0x66, 0x01, 1, 0x33, 0x33, 0x33, 0x3F}));

  const Bytes fb = encode_payload_vec(golden<FramePair>());
  // width, height, format planar, heading_source imu, 2 reserved, heading 1.5f, pixel_bytes 24,576.
  EXPECT_EQ(Bytes(fb.begin() + 12, fb.begin() + 28),
            Bytes({128, 0, 96, 0, 0, 1, 0, 0, 0x00, 0x00, 0xC0, 0x3F, 0x00, 0x60, 0x00, 0x00}));
}

TEST(Codec, FramePairPixelsAreAViewIntoThePayload) {
  const Bytes payload = encode_payload_vec(golden<FramePair>());
  FramePair fp;
  ASSERT_EQ(decode_vec(payload, &fp), Status::kOk);
  EXPECT_EQ(fp.pixels, payload.data() + 28);
  EXPECT_EQ(fp.heading_source, HeadingSource::kImu);
  EXPECT_EQ(fp.heading_rad, 1.5f);
  EXPECT_EQ(fp.pixel_bytes, kFramePairBytes);
  EXPECT_EQ(std::memcmp(fp.pixels, testing::golden_pixels(), kFramePairBytes), 0);
}

TEST(Codec, FramePairSizeChecks) {
  FramePair m = golden<FramePair>();
  Bytes out(max_payload_size<FramePair>() + 64);
  std::size_t n = 0;
  auto enc = [&](const FramePair& x) {
    return encode_payload(x, ByteSpan(out.data(), out.size()), &n);
  };
  m.pixel_bytes -= 1;
  EXPECT_EQ(enc(m), Status::kBadValue);
  m = golden<FramePair>();
  m.pixels = nullptr;
  EXPECT_EQ(enc(m), Status::kBadValue);
  m = golden<FramePair>();
  m.width = 160;  // 160 x 96 x 2 = 30,720 bytes: fits a frame, but exceeds a pair
  m.pixel_bytes = 160u * 96u * 2u;
  std::vector<std::uint8_t> big(m.pixel_bytes);
  m.pixels = big.data();
  EXPECT_EQ(enc(m), Status::kBadValue);
  m = golden<FramePair>();
  m.width = 0;
  m.pixel_bytes = 0;
  m.pixels = nullptr;
  EXPECT_EQ(enc(m), Status::kOk);
  EXPECT_EQ(n, 28u);

  const Bytes good = encode_payload_vec(golden<FramePair>());
  FramePair back;
  Bytes bad = good;
  bad[24] = 0x01;  // pixel_bytes one too many...
  EXPECT_EQ(decode_vec(bad, &back), Status::kBadValue);
  bad = good;
  bad[12] = 127;  // width no longer matches pixel_bytes
  EXPECT_EQ(decode_vec(bad, &back), Status::kBadValue);
  for (std::size_t pad = 18; pad < 20; ++pad) {  // reserved bytes must be zero
    bad = good;
    bad[pad] = 0x80;
    EXPECT_EQ(decode_vec(bad, &back), Status::kBadValue) << pad;
  }
  // 160 x 96 with its pixels present: consistent, but above the pair limit.
  Bytes over(28 + 160 * 96 * 2, 0x11);
  std::copy(good.begin(), good.begin() + 28, over.begin());
  over[12] = 160;
  over[24] = 0x00;
  over[25] = 0x78;  // 30,720
  over[26] = 0x00;
  over[27] = 0x00;
  EXPECT_EQ(decode_vec(over, &back), Status::kBadValue);
}

// Writes one raw byte at `offset` of the golden payload of M and expects kBadValue.
template <class M>
void expect_bad_value_at(std::size_t offset, std::uint8_t value, const char* what) {
  Bytes b = encode_payload_vec(golden<M>());
  ASSERT_LT(offset, b.size()) << what;
  b[offset] = value;
  M back{};
  EXPECT_EQ(decode_vec(b, &back), Status::kBadValue) << what;
}

TEST(Codec, EnumsOutOfRangeAreBadValue) {
  expect_bad_value_at<BoardInfo>(81, 3, "BoardInfo.clock_unit");
  expect_bad_value_at<Ack>(0, 0, "Ack.acked_type 0");
  expect_bad_value_at<Ack>(0, 14, "Ack.acked_type 14");
  expect_bad_value_at<Ack>(5, 2, "Ack.status");
  expect_bad_value_at<FramePair>(16, 2, "FramePair.format");
  expect_bad_value_at<FramePair>(17, 2, "FramePair.heading_source");
  expect_bad_value_at<Result>(20, 3, "Result.clock_unit");
  const std::size_t after_gates = 46 + 2 * 41;  // golden Result has 2 gates
  expect_bad_value_at<Result>(after_gates + 1 + 41 + 4, 3, "Result.droplet.phase");
  expect_bad_value_at<Result>(after_gates + 1 + 41 + 13 + 8, 4, "Result.control.state");
  expect_bad_value_at<Log>(0, 4, "Log.level");
  expect_bad_value_at<Error>(0, 0, "Error.code 0");
  expect_bad_value_at<Error>(0, 11, "Error.code 11");
  expect_bad_value_at<Error>(1, 1, "Error.code 257");
}

TEST(Codec, CountsAndLengthsOverTheLimitAreBadValue) {
  expect_bad_value_at<Result>(45, 26, "Result.gate_count 26");
  expect_bad_value_at<Result>(45, 255, "Result.gate_count 255");
  {
    Bytes b = encode_payload_vec(golden<Log>());
    b[1] = 201;
    b[2] = 0;
    b.resize(3 + 201, 'x');
    Log back;
    EXPECT_EQ(decode_vec(b, &back), Status::kBadValue);
  }
  expect_bad_value_at<Error>(8, 0x01, "Error.length 256+");

  Result r = golden<Result>();
  r.gate_count = kMaxGates + 1;
  Bytes out(2000);
  std::size_t n = 0;
  EXPECT_EQ(encode_payload(r, ByteSpan(out.data(), out.size()), &n), Status::kBadValue);
  Log l;
  l.length = kMaxText + 1;
  EXPECT_EQ(encode_payload(l, ByteSpan(out.data(), out.size()), &n), Status::kBadValue);
  Error e;
  e.length = 0xFFFF;
  EXPECT_EQ(encode_payload(e, ByteSpan(out.data(), out.size()), &n), Status::kBadValue);
  Ack a;
  a.acked_type = static_cast<MsgType>(0x42);
  EXPECT_EQ(encode_payload(a, ByteSpan(out.data(), out.size()), &n), Status::kBadValue);
  ControlOutput bad_state;
  bad_state.state = static_cast<FlightState>(9);
  r = golden<Result>();
  r.control = bad_state;
  EXPECT_EQ(encode_payload(r, ByteSpan(out.data(), out.size()), &n), Status::kBadValue);
}

TEST(Codec, UnusedSlotsDecodeToDefaults) {
  Result r = golden<Result>();
  const Bytes b = encode_payload_vec(r);
  Result back;
  for (auto& g : back.gates) g.cx = 99.0f;  // stale values from an earlier decode
  ASSERT_EQ(decode_vec(b, &back), Status::kOk);
  for (std::size_t i = r.gate_count; i < kMaxGates; ++i) {
    EXPECT_TRUE(equal(back.gates[i], Gate{})) << i;
  }
  Log l = golden<Log>();
  Log lb;
  std::memset(lb.text, 'z', sizeof lb.text);
  ASSERT_EQ(decode_vec(encode_payload_vec(l), &lb), Status::kOk);
  for (std::size_t i = l.length; i < kMaxText; ++i) EXPECT_EQ(lb.text[i], '\0');
}

TEST(Frame, HeaderLayout) {
  Header h;
  h.version = 1;
  h.type = MsgType::kResult;
  h.flags = 0x0201;
  h.seq = 0x06050403u;
  h.length = 0x0A090807u;
  std::uint8_t b[kHeaderBytes];
  ASSERT_EQ(write_header(h, ByteSpan(b)), Status::kOk);
  EXPECT_EQ(Bytes(b, b + 12), Bytes({1, 6, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}));
  Header back;
  ASSERT_EQ(read_header(ConstByteSpan(b), &back), Status::kOk);
  EXPECT_EQ(back.seq, h.seq);
  EXPECT_EQ(back.length, h.length);
  EXPECT_EQ(back.flags, h.flags);
  EXPECT_EQ(back.type, h.type);
  EXPECT_EQ(read_header(ConstByteSpan(b, 11), &back), Status::kTruncated);
  EXPECT_EQ(write_header(h, ByteSpan(b, 11)), Status::kBufferTooSmall);
}

TEST(Frame, RawPayloadFraming) {
  const Bytes payload = {0x00, 0x11, 0x00, 0x22};
  Bytes out(encoded_frame_capacity(payload.size()));
  std::size_t n = 0;
  ASSERT_EQ(encode_frame_bytes(MsgType::kLog, 3, 0, ConstByteSpan(payload.data(), payload.size()),
                               ByteSpan(out.data(), out.size()), &n),
            Status::kOk);
  Frame f;
  Bytes scratch(64);
  ASSERT_EQ(decode_frame(ConstByteSpan(out.data(), n), ByteSpan(scratch.data(), scratch.size()),
                         &f),
            Status::kOk);
  EXPECT_EQ(Bytes(f.payload.begin(), f.payload.end()), payload);
  // Without the delimiter, and decoded in place.
  ASSERT_EQ(decode_frame(ConstByteSpan(out.data(), n - 1), ByteSpan(out.data(), n - 1), &f),
            Status::kOk);
  EXPECT_EQ(Bytes(f.payload.begin(), f.payload.end()), payload);

  Bytes huge(kMaxPayload + 1);
  Bytes big_out(encoded_frame_capacity(huge.size()));
  EXPECT_EQ(encode_frame_bytes(MsgType::kLog, 0, 0, ConstByteSpan(huge.data(), huge.size()),
                               ByteSpan(big_out.data(), big_out.size()), &n),
            Status::kOversize);
  EXPECT_EQ(encode_frame_bytes(MsgType::kLog, 0, 0, ConstByteSpan(huge.data(), kMaxPayload),
                               ByteSpan(big_out.data(), big_out.size()), &n),
            Status::kOk);
  EXPECT_LE(n, kMaxEncodedFrame);
}

TEST(Frame, ParseFrameReasons) {
  auto raw_frame = [](std::uint8_t version, std::uint8_t type, std::uint32_t length,
                      std::size_t payload_bytes) {
    Bytes b(kHeaderBytes + payload_bytes, 0x5A);
    b[0] = version;
    b[1] = type;
    b[2] = b[3] = 0;
    for (int i = 0; i < 4; ++i) b[4 + static_cast<std::size_t>(i)] = 0;
    for (int i = 0; i < 4; ++i) {
      b[8 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(length >> (8 * i));
    }
    const std::uint32_t crc = crc32_mpeg2(ConstByteSpan(b.data(), b.size()));
    for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
    return b;
  };
  Frame f;
  auto parse = [&](const Bytes& b) { return parse_frame(ConstByteSpan(b.data(), b.size()), &f); };
  EXPECT_EQ(parse(raw_frame(1, 7, 12, 12)), Status::kOk);
  EXPECT_EQ(parse(raw_frame(2, 7, 12, 12)), Status::kBadVersion);
  EXPECT_EQ(parse(raw_frame(0, 7, 12, 12)), Status::kBadVersion);
  EXPECT_EQ(parse(raw_frame(1, 0, 12, 12)), Status::kUnknownType);
  EXPECT_EQ(parse(raw_frame(1, 14, 12, 12)), Status::kUnknownType);
  EXPECT_EQ(parse(raw_frame(1, 7, 11, 12)), Status::kBadLength);
  EXPECT_EQ(parse(raw_frame(1, 7, 13, 12)), Status::kBadLength);
  EXPECT_EQ(parse(raw_frame(1, 7, 0xFFFFFFFFu, 12)), Status::kBadLength);
  Bytes bad_crc = raw_frame(1, 7, 12, 12);
  bad_crc[20] ^= 0x01;
  EXPECT_EQ(parse(bad_crc), Status::kBadCrc);
  for (std::size_t n = 0; n < kFrameOverhead; ++n) {
    EXPECT_EQ(parse_frame(ConstByteSpan(bad_crc.data(), n), &f), Status::kTruncated) << n;
  }
  Bytes too_big(kMaxFrameBytes + 1);
  EXPECT_EQ(parse(too_big), Status::kOversize);
}

}  // namespace
}  // namespace stereohil::proto
