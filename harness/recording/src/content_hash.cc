#include <array>
#include <cstdio>

#include "internal.h"

namespace stereohil::recording::detail {

namespace {
constexpr std::string_view kDomain = "stereohil-recording-hash v1";
}

ContentHasher::ContentHasher() {
  // A domain string first, so a future v2 framing can never collide with v1 by accident.
  crc_.process_bytes(kDomain.data(), kDomain.size());
}

void ContentHasher::add(std::string_view name, std::span<const uint8_t> bytes) {
  crc_.process_bytes(name.data(), name.size());
  const uint8_t nul = 0;
  crc_.process_byte(nul);
  std::array<uint8_t, 8> len{};
  uint64_t n = bytes.size();
  for (auto& b : len) {
    b = static_cast<uint8_t>(n & 0xFFu);
    n >>= 8;
  }
  crc_.process_bytes(len.data(), len.size());
  crc_.process_bytes(bytes.data(), bytes.size());
}

std::string ContentHasher::hex() const {
  std::array<char, 17> buf{};
  std::snprintf(buf.data(), buf.size(), "%016llx", static_cast<unsigned long long>(crc_.checksum()));
  return std::string(buf.data(), 16);
}

uint64_t crc64_xz(std::span<const uint8_t> bytes) {
  Crc64Xz crc;
  crc.process_bytes(bytes.data(), bytes.size());
  return crc.checksum();
}

}  // namespace stereohil::recording::detail
