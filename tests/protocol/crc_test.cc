#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "stereohil/protocol/crc32.h"
#include "test_support.h"

namespace stereohil::proto {
namespace {

ConstByteSpan bytes_of(const char* s) {
  return ConstByteSpan(reinterpret_cast<const std::uint8_t*>(s), std::strlen(s));
}

TEST(Crc32, CheckValueOfCatalogue) {
  EXPECT_EQ(crc32_mpeg2(bytes_of("123456789")), 0x0376E6E7u);
  EXPECT_EQ(crc32_mpeg2(bytes_of("123456789")), kCrc32Check);
}

TEST(Crc32, EmptyInputIsInit) { EXPECT_EQ(crc32_mpeg2(ConstByteSpan()), 0xFFFFFFFFu); }

// Independent bit-serial reference, straight from the parameter set.
std::uint32_t reference_crc(const std::uint8_t* p, std::size_t n) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= std::uint32_t{p[i]} << 24;
    for (int b = 0; b < 8; ++b) crc = (crc & 0x80000000u) ? (crc << 1) ^ 0x04C11DB7u : crc << 1;
  }
  return crc;
}

TEST(Crc32, MatchesBitSerialReference) {
  testing::Rng rng(1);
  std::vector<std::uint8_t> data(4096);
  rng.fill(data.data(), data.size());
  for (std::size_t n : {1u, 2u, 3u, 4u, 5u, 31u, 255u, 256u, 1000u, 4096u}) {
    EXPECT_EQ(crc32_mpeg2(ConstByteSpan(data.data(), n)), reference_crc(data.data(), n)) << n;
  }
}

TEST(Crc32, ContinuesAcrossSplitBuffers) {
  testing::Rng rng(2);
  std::vector<std::uint8_t> data(1000);
  rng.fill(data.data(), data.size());
  const std::uint32_t whole = crc32_mpeg2(ConstByteSpan(data.data(), data.size()));
  for (std::size_t cut = 0; cut <= data.size(); cut += 37) {
    const std::uint32_t a = crc32_mpeg2(ConstByteSpan(data.data(), cut));
    EXPECT_EQ(crc32_mpeg2(ConstByteSpan(data.data() + cut, data.size() - cut), a), whole);
  }
}

TEST(Crc32, Stm32WordModelOfOneWord) {
  // "1234" fed as one big-endian word equals the byte-wise CRC of the four bytes.
  EXPECT_EQ(crc32_stm32_feed_word(0xFFFFFFFFu, 0x31323334u), crc32_mpeg2(bytes_of("1234")));
  static_assert(crc32_stm32_feed_word(0xFFFFFFFFu, 0) != 0, "usable in constant expressions");
}

TEST(Crc32, WordWiseEqualsByteWiseForEveryTailLength) {
  testing::Rng rng(3);
  std::vector<std::uint8_t> data(kFramePairBytes + kFrameOverhead + 24 + 3);
  rng.fill(data.data(), data.size());
  for (std::size_t n = 0; n <= 64; ++n) {
    const ConstByteSpan s(data.data(), n);
    EXPECT_EQ(crc32_mpeg2_words(s), crc32_mpeg2(s)) << n;
  }
  for (std::size_t n : {kFramePairBytes, kFramePairBytes + kFrameOverhead + 24,
                        data.size() - 2, data.size() - 1, data.size()}) {
    const ConstByteSpan s(data.data(), n);
    EXPECT_EQ(crc32_mpeg2_words(s), crc32_mpeg2(s)) << n;
  }
  EXPECT_EQ(crc32_mpeg2_words(bytes_of("123456789")), kCrc32Check);
}

}  // namespace
}  // namespace stereohil::proto
