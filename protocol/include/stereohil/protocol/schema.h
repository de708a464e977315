// The schema hash exchanged in HELLO / BOARD_INFO.
//
// kSchemaText is generated at compile time from the very Layout<> lists the codec encodes with
// (detail/layout.h): every message type with its code, and every field in wire order with its
// wire type, enum values and limits. kSchemaHash = FNV-1a-32 of that text. Any change of a wire
// layout therefore changes the hash, and a host and a board built from different layouts refuse
// to talk (PROTOCOL.md, "Handshake").
//
// tests/protocol/schema_test.cc pins the current value, so such a change fails CI until the pin
// (and PROTOCOL.md, which quotes text and hash) is updated deliberately.
#pragma once
#include <cstddef>
#include <cstdint>

#include "stereohil/protocol/detail/layout.h"
#include "stereohil/protocol/frame.h"
#include "stereohil/protocol/messages.h"

namespace stereohil::proto {

namespace detail {

// Appends to a caller's char buffer, or only counts when `buf` is null.
struct SchemaWriter {
  char* buf = nullptr;
  std::size_t cap = 0;
  std::size_t len = 0;

  constexpr void put(char c) {
    if (buf != nullptr && len < cap) buf[len] = c;
    ++len;
  }
  constexpr void put(const char* s) {
    while (*s != '\0') put(*s++);
  }
  constexpr void put_dec(std::size_t v) {
    char digits[20] = {};
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + static_cast<int>(v % 10));
      v /= 10;
    } while (v != 0);
    while (n > 0) put(digits[--n]);
  }
  constexpr void put_hex2(std::uint32_t v) {
    constexpr const char* kHex = "0123456789abcdef";
    put("0x");
    put(kHex[(v >> 4) & 0xF]);
    put(kHex[v & 0xF]);
  }
};

constexpr const char* wire_type(const std::uint8_t&) { return "u8"; }
constexpr const char* wire_type(const std::uint16_t&) { return "u16"; }
constexpr const char* wire_type(const std::uint32_t&) { return "u32"; }
constexpr const char* wire_type(const std::uint64_t&) { return "u64"; }
constexpr const char* wire_type(const std::int8_t&) { return "i8"; }
constexpr const char* wire_type(const float&) { return "f32"; }

class SchemaVisitor {
 public:
  constexpr explicit SchemaVisitor(SchemaWriter* w) : w_(w) {}

  template <class X>
  constexpr void field(const X& x, const char* name) {
    decl(wire_type(x), name);
  }
  template <std::size_t N>
  constexpr void chars(const char (&)[N], const char* name) {
    w_->put("char[");
    w_->put_dec(N);
    w_->put("] ");
    w_->put(name);
    w_->put(';');
  }
  template <class E>
  constexpr void enumeration(const E&, const EnumDesc& desc, const char* name) {
    const __underlying_type(E) raw = 0;
    w_->put(wire_type(raw));
    w_->put(' ');
    w_->put(name);
    w_->put(':');
    w_->put(desc.schema);
    w_->put(';');
  }
  template <class X, std::size_t N>
  constexpr void array(const X (&a)[N], const char* name) {
    w_->put(wire_type(a[0]));
    w_->put('[');
    w_->put_dec(N);
    w_->put("] ");
    w_->put(name);
    w_->put(';');
  }
  constexpr void pad(std::size_t n, const char* name) {
    w_->put("pad[");
    w_->put_dec(n);
    w_->put("] ");
    w_->put(name);
    w_->put(';');
  }
  template <class S>
  constexpr void nested(const S& s, const char* name) {
    w_->put(Layout<S>::kName);
    w_->put(' ');
    w_->put(name);
    w_->put('{');
    Layout<S>::visit(*this, s);
    w_->put("};");
  }
  template <class C, class S, std::size_t N>
  constexpr void counted(const C& count, const S (&items)[N], const char* count_name,
                         const char* name) {
    decl(wire_type(count), count_name);
    w_->put(Layout<S>::kName);
    w_->put('[');
    w_->put(count_name);
    w_->put("<=");
    w_->put_dec(N);
    w_->put("] ");
    w_->put(name);
    w_->put('{');
    Layout<S>::visit(*this, items[0]);
    w_->put("};");
  }
  template <std::size_t N>
  constexpr void text(const std::uint16_t& length, const char (&)[N], const char* length_name,
                      const char* name) {
    decl(wire_type(length), length_name);
    w_->put("char[");
    w_->put(length_name);
    w_->put("<=");
    w_->put_dec(N);
    w_->put("] ");
    w_->put(name);
    w_->put(';');
  }
  constexpr void pixels(const std::uint32_t&, const std::uint8_t* const&, std::uint32_t,
                        const char* bytes_name, const char* name) {
    // The byte count was declared by its own field() just before.
    w_->put("u8[");
    w_->put(bytes_name);
    w_->put("=width*height*2<=");
    w_->put_dec(kMaxPixelBytes);
    w_->put("] ");
    w_->put(name);
    w_->put(';');
  }

 private:
  constexpr void decl(const char* type, const char* name) {
    w_->put(type);
    w_->put(' ');
    w_->put(name);
    w_->put(';');
  }
  SchemaWriter* w_;
};

constexpr void write_schema(SchemaWriter& w) {
  w.put("stereohil wire protocol v");
  w.put_dec(kProtocolVersion);
  w.put('\n');
  w.put("frame=cobs(header|payload|crc32_mpeg2_le),0x00;max_frame=");
  w.put_dec(kMaxFrameBytes);
  w.put('\n');
  w.put("header{u8 version;u8 type;u16 flags;u32 seq;u32 length;}\n");
  for_each_message([&w](const auto& m) {
    using M = typename RemoveCvRef<decltype(m)>::type;
    w.put(Layout<M>::kName);
    w.put('=');
    w.put_hex2(static_cast<std::uint32_t>(Layout<M>::kType));
    w.put('{');
    SchemaVisitor v(&w);
    Layout<M>::visit(v, m);
    w.put("}\n");
  });
}

constexpr std::size_t schema_length() {
  SchemaWriter w;
  write_schema(w);
  return w.len;
}

template <std::size_t N>
struct SchemaText {
  char text[N + 1] = {};  // NUL terminated for convenience; the hash covers `size` bytes
  std::size_t size = 0;
};

constexpr SchemaText<schema_length()> make_schema_text() {
  SchemaText<schema_length()> t;
  SchemaWriter w;
  w.buf = t.text;
  w.cap = schema_length();
  write_schema(w);
  t.size = w.len;
  return t;
}

}  // namespace detail

constexpr std::uint32_t fnv1a32(const char* data, std::size_t size) {
  std::uint32_t h = 2166136261u;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= static_cast<std::uint8_t>(data[i]);
    h *= 16777619u;
  }
  return h;
}

// Only ODR-used when someone prints it; the hash below is folded at compile time.
inline constexpr auto kSchemaText = detail::make_schema_text();

inline constexpr std::uint32_t kSchemaHash = fnv1a32(kSchemaText.text, kSchemaText.size);

}  // namespace stereohil::proto
