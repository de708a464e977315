#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "stereohil/protocol/schema.h"
#include "test_support.h"

#ifndef STEREOHIL_PROTOCOL_MD
#error "STEREOHIL_PROTOCOL_MD must point at protocol/PROTOCOL.md"
#endif

namespace stereohil::proto {
namespace {

// PINNED. This value changes whenever any message layout, enum value or limit changes (the
// schema text is generated from the codec's own layouts). A failure here means the wire format
// changed: if that was deliberate, update this constant AND the hash and schema text quoted in
// protocol/PROTOCOL.md, regenerate the golden vectors (ninja protocol_golden_regen), and say so
// in the commit: every host and board must then be rebuilt together.
constexpr std::uint32_t kPinnedSchemaHash = 0x0350756Fu;

TEST(Schema, HashIsPinned) {
  EXPECT_EQ(kSchemaHash, kPinnedSchemaHash)
      << "wire schema changed; see the comment at kPinnedSchemaHash. New text:\n"
      << kSchemaText.text;
}

TEST(Schema, Fnv1aReferenceValues) {
  EXPECT_EQ(fnv1a32("", 0), 0x811C9DC5u);
  EXPECT_EQ(fnv1a32("a", 1), 0xE40C292Cu);
  EXPECT_EQ(fnv1a32("foobar", 6), 0xBF9CF968u);
  EXPECT_EQ(kSchemaHash, fnv1a32(kSchemaText.text, kSchemaText.size));
}

TEST(Schema, TextListsEveryMessageWithItsCode) {
  const std::string text(kSchemaText.text, kSchemaText.size);
  EXPECT_EQ(std::strlen(kSchemaText.text), kSchemaText.size);
  const char* names[] = {"HELLO",  "BOARD_INFO", "CONFIGURE", "ACK",
                         "FRAME_PAIR", "RESULT", "PING", "PONG", "LOG", "ERROR",
                         "LINK_STATS_REQUEST", "LINK_STATS", "RESET"};
  for (int code = 1; code <= 13; ++code) {
    char needle[64];
    std::snprintf(needle, sizeof needle, "\n%s=0x%02x{", names[code - 1], code);
    EXPECT_NE(text.find(needle), std::string::npos) << needle;
  }
  // Field names, wire types, enum values and limits all take part.
  for (const char* s : {"u32 schema_hash;", "char[16] firmware_version;", "f32 frame_period_s;",
                        "u8 format:ImageFormat{gray8_planar=0,gray8_interleaved=1};",
                        "pad[2] reserved;", "Gate[gate_count<=25] gates{",
                        "char[length<=200] text;", "u32[4] stage_time;", "i8 turn_direction;",
                        "u8[pixel_bytes=width*height*2<=24576] pixels;"}) {
    EXPECT_NE(text.find(s), std::string::npos) << s;
  }
}

TEST(Schema, ProtocolDocQuotesTextAndHash) {
  std::string doc;
  ASSERT_TRUE(testing::read_file(STEREOHIL_PROTOCOL_MD, &doc));
  char hash[16];
  std::snprintf(hash, sizeof hash, "0x%08X", static_cast<unsigned>(kSchemaHash));
  EXPECT_NE(doc.find(hash), std::string::npos) << "PROTOCOL.md does not quote " << hash;
  EXPECT_NE(doc.find(std::string(kSchemaText.text, kSchemaText.size)), std::string::npos)
      << "PROTOCOL.md does not quote the current schema text:\n"
      << kSchemaText.text;
}

}  // namespace
}  // namespace stereohil::proto
