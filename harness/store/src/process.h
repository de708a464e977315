#pragma once

#include <cstdint>
#include <optional>
#include <string>

// Host facts the store needs to tell a live run from one whose process died.
namespace stereohil::store::detail {

std::string host_name();
// This boot's id (/proc/sys/kernel/random/boot_id), empty where unknown.
std::string boot_id();
// Start time of a process in clock ticks since boot (/proc/PID/stat field 22). Together with the
// boot id it identifies a process even after its pid has been reused.
std::optional<int64_t> process_start_ticks(int64_t pid);

enum class Liveness { Alive, Dead, Unknown };
// Dead when kill(pid, 0) gives ESRCH, the process is a zombie, or it started at another time
// than `start_ticks` (pid reuse) / in another boot than `boot`.
Liveness process_liveness(int64_t pid, std::optional<int64_t> start_ticks, const std::string& boot);

struct WallTime {
  std::string iso;  // UTC ISO-8601 with milliseconds, e.g. 2025-03-01T12:00:00.123Z
  int64_t unix_ns;
};
WallTime wall_now();
int64_t steady_now_ns();

}  // namespace stereohil::store::detail
