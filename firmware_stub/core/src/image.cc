#include "stereohil/core/image.h"

namespace stereohil::core {

void deinterleave(const std::uint8_t* interleaved, std::uint8_t* left, std::uint8_t* right) {
  for (std::size_t i = 0; i < kPixels; ++i) {
    left[i] = interleaved[2 * i];
    right[i] = interleaved[2 * i + 1];
  }
}

}  // namespace stereohil::core
