// Golden byte vectors: tests/protocol/golden/<type>.hex holds the complete wire frame of
// testing::golden<M>() (COBS-encoded, with the 0x00 delimiter). The encoder must reproduce each
// file byte for byte and the decoder must read each one back to the same field values.
// After a deliberate layout change: `ninja protocol_golden_regen` rewrites the files; review the
// diff, then bump the schema hash pin.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "message_types.h"
#include "test_support.h"

#ifndef STEREOHIL_PROTOCOL_GOLDEN_DIR
#error "STEREOHIL_PROTOCOL_GOLDEN_DIR must point at tests/protocol/golden"
#endif

namespace stereohil::proto {
namespace {

using Bytes = std::vector<std::uint8_t>;

template <class M>
Bytes load_golden() {
  const std::string path =
      std::string(STEREOHIL_PROTOCOL_GOLDEN_DIR) + "/" + testing::file_stem<M>() + ".hex";
  std::string text;
  Bytes bytes;
  EXPECT_TRUE(testing::read_file(path, &text)) << "missing " << path;
  EXPECT_TRUE(testing::parse_hex(text, &bytes)) << "malformed hex in " << path;
  EXPECT_FALSE(bytes.empty()) << path;
  return bytes;
}

template <class M>
class Golden : public ::testing::Test {};
TYPED_TEST_SUITE(Golden, testing::AllMessages, testing::MessageName);

TYPED_TEST(Golden, EncoderReproducesCheckedInBytes) {
  using M = TypeParam;
  const Bytes expected = load_golden<M>();
  const Bytes actual =
      testing::encode_to_vector(testing::golden<M>(), testing::golden_seq<M>(),
                                testing::golden_flags<M>());
  ASSERT_EQ(actual.size(), expected.size()) << "encoded size differs from the golden file";
  for (std::size_t i = 0; i < actual.size(); ++i) {
    ASSERT_EQ(actual[i], expected[i]) << "first difference at wire byte " << i;
  }
}

TYPED_TEST(Golden, DecoderReadsCheckedInBytes) {
  using M = TypeParam;
  const Bytes golden_bytes = load_golden<M>();
  std::vector<std::uint8_t> buffer(kMaxFrameBytes);
  StreamDecoder decoder(ByteSpan(buffer.data(), buffer.size()));
  int frames = 0;
  decoder.feed(ConstByteSpan(golden_bytes.data(), golden_bytes.size()), [&](const Frame& f) {
    ++frames;
    EXPECT_EQ(f.header.version, kProtocolVersion);
    EXPECT_EQ(f.header.type, kTypeOf<M>);
    EXPECT_EQ(f.header.seq, testing::golden_seq<M>());
    EXPECT_EQ(f.header.flags, testing::golden_flags<M>());
    M m{};
    ASSERT_EQ(decode(f, &m), Status::kOk);
    EXPECT_TRUE(testing::equal(m, testing::golden<M>())) << "decoded fields differ";
  });
  EXPECT_EQ(frames, 1);
  EXPECT_EQ(decoder.stats().frames_ok, 1u);
}

}  // namespace
}  // namespace stereohil::proto
