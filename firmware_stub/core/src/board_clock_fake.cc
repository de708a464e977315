#include "stereohil/core/board_clock_fake.h"

namespace stereohil::core {
namespace {
std::uint64_t g_now = 0;
std::uint64_t g_step = 0;
std::uint32_t g_reads = 0;
std::uint32_t g_stack = 0;
::stereohil::proto::ClockUnit g_unit = ::stereohil::proto::ClockUnit::kCycles;
}  // namespace

void board_clock_fake_set(std::uint64_t now) { g_now = now; }
void board_clock_fake_set_step(std::uint64_t step_per_read) { g_step = step_per_read; }
void board_clock_fake_set_unit(::stereohil::proto::ClockUnit unit) { g_unit = unit; }
void board_clock_fake_set_stack(std::uint32_t bytes) { g_stack = bytes; }
std::uint32_t board_clock_fake_reads() { return g_reads; }

std::uint64_t board_clock_now() {
  ++g_reads;
  const std::uint64_t t = g_now;
  g_now += g_step;
  return t;
}
::stereohil::proto::ClockUnit board_clock_unit() { return g_unit; }
std::uint32_t board_stack_high_water_bytes() { return g_stack; }

}  // namespace stereohil::core
