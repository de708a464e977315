#include "process.h"

#include <cerrno>
#include <csignal>
#include <ctime>
#include <fstream>
#include <iterator>
#include <sstream>

#include <signal.h>
#include <unistd.h>

#include <chrono>

#include <fmt/format.h>

namespace stereohil::store::detail {

namespace {

std::optional<std::string> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

struct ProcStat {
  char state;
  int64_t start_ticks;
};

std::optional<ProcStat> proc_stat(int64_t pid) {
  auto text = read_file(fmt::format("/proc/{}/stat", pid));
  if (!text) return std::nullopt;
  // comm (field 2) is in parentheses and may itself contain spaces and ')': the fields that
  // follow start after the last ')'.
  auto close = text->rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream rest(text->substr(close + 1));
  ProcStat st{};
  rest >> st.state;  // field 3
  std::string skip;
  for (int field = 4; field < 22; ++field) rest >> skip;
  rest >> st.start_ticks;  // field 22
  if (!rest) return std::nullopt;
  return st;
}

}  // namespace

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

std::string boot_id() {
  auto text = read_file("/proc/sys/kernel/random/boot_id");
  if (!text) return {};
  while (!text->empty() && (text->back() == '\n' || text->back() == ' ')) text->pop_back();
  return *text;
}

std::optional<int64_t> process_start_ticks(int64_t pid) {
  auto st = proc_stat(pid);
  if (!st) return std::nullopt;
  return st->start_ticks;
}

Liveness process_liveness(int64_t pid, std::optional<int64_t> start_ticks, const std::string& boot) {
  if (pid <= 0 || pid > INT32_MAX) return Liveness::Dead;
  // A run recorded in an earlier boot cannot have a live process, whatever the pid is now.
  if (!boot.empty()) {
    std::string now = boot_id();
    if (!now.empty() && now != boot) return Liveness::Dead;
  }
  if (kill(static_cast<pid_t>(pid), 0) != 0) {
    if (errno == ESRCH) return Liveness::Dead;
    if (errno != EPERM) return Liveness::Unknown;
    // EPERM: exists but belongs to another user; the start time below still tells reuse apart.
  }
  auto st = proc_stat(pid);
  if (!st) return Liveness::Unknown;  // no /proc: trust kill()
  if (st->state == 'Z' || st->state == 'X') return Liveness::Dead;
  if (start_ticks && st->start_ticks != *start_ticks) return Liveness::Dead;
  return Liveness::Alive;
}

WallTime wall_now() {
  auto now = std::chrono::system_clock::now();
  int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count();
  std::time_t secs = static_cast<std::time_t>(ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  int ms = static_cast<int>((ns / 1'000'000) % 1000);
  std::string iso = fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900,
                                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return {std::move(iso), ns};
}

int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace stereohil::store::detail
