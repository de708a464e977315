// Host backend of the timing facade. The only hosted piece of the core (uses <chrono>).
#include <chrono>

#include "stereohil/core/board_clock.h"

namespace stereohil::core {

std::uint64_t board_clock_now() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

::stereohil::proto::ClockUnit board_clock_unit() { return ::stereohil::proto::ClockUnit::kNanoseconds; }

// Not measured on the host: the OS stack is neither painted nor bounded like the board's.
std::uint32_t board_stack_high_water_bytes() { return 0; }

}  // namespace stereohil::core
