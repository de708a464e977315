// `stereohil run`: validate everything, open the board, stream, store, summarise.
#include <fmt/format.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <charconv>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "cli.h"
#include "stereohil/session/config.h"
#include "stereohil/session/session.h"
#include "stereohil/session/source.h"
#include "stereohil/store/store.h"
#include "stereohil/transport/qemu.h"
#include "stereohil/transport/transports.h"

namespace stereohil::cli {
namespace {

struct BoardSpec {
  std::string kind;  // stub | serial | tcp | qemu | usb
  std::string path;
  std::uint32_t baud = 921600;
  std::string host;
  std::uint16_t port = 0;
};

template <typename T>
std::optional<T> parse_number(const std::string& s) {
  T value{};
  const auto* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, value);
  if (ec != std::errc() || ptr != end) return std::nullopt;
  return value;
}

BoardSpec parse_board(const std::string& spec) {
  BoardSpec b;
  const auto colon = spec.find(':');
  b.kind = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (b.kind == "stub") {
    if (!rest.empty()) throw UsageError("--board stub takes no argument");
    return b;
  }
  if (b.kind == "serial") {
    if (rest.empty()) throw UsageError("--board serial:PATH[@BAUD]: no device path");
    const auto at = rest.rfind('@');
    b.path = rest.substr(0, at);
    if (at != std::string::npos) {
      auto baud = parse_number<std::uint32_t>(rest.substr(at + 1));
      if (!baud || *baud < 50 || *baud > 20000000) {
        throw UsageError("--board " + spec + ": baud '" + rest.substr(at + 1) + "' is not a number in 50..20000000");
      }
      b.baud = *baud;
    }
    return b;
  }
  if (b.kind == "tcp") {
    const auto last = rest.rfind(':');
    if (last == std::string::npos || last == 0) throw UsageError("--board tcp:HOST:PORT: expected host and port");
    b.host = rest.substr(0, last);
    auto port = parse_number<std::uint16_t>(rest.substr(last + 1));
    if (!port || *port == 0) throw UsageError("--board " + spec + ": port '" + rest.substr(last + 1) + "' is not in 1..65535");
    b.port = *port;
    return b;
  }
  if (b.kind == "qemu") {
    b.path = rest;  // the firmware ELF; empty = the one this build produced
    return b;
  }
  if (b.kind == "usb") {
    throw UsageError("--board " + spec + ": the " + b.kind + " board is not supported by this build yet");
  }
  throw UsageError("--board " + spec + ": unknown board (expected stub, qemu[:ELF], serial:PATH[@BAUD], usb[:SERIAL] or tcp:HOST:PORT)");
}

void parse_rate(const std::string& rate, session::SessionOptions& options) {
  if (rate == "max") {
    options.rate_mode = session::RateMode::kMax;
  } else if (rate == "lockstep") {
    options.rate_mode = session::RateMode::kLockstep;
  } else {
    auto hz = parse_number<double>(rate);
    if (!hz || !(*hz > 0.0) || *hz > 10000.0) {
      throw UsageError("--rate " + rate + ": expected a frequency in Hz (0 < HZ <= 10000), max or lockstep");
    }
    options.rate_mode = session::RateMode::kFixed;
    options.rate_hz = *hz;
  }
}

std::string hostname() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "unknown";
  return name;
}

nlohmann::json percentiles_json(const session::Percentiles& p, bool with_p95 = true) {
  nlohmann::json j = {{"p50", p.p50}, {"p99", p.p99}, {"max", p.max}};
  if (with_p95) j["p95"] = p.p95;
  return j;
}

nlohmann::json outcome_json(const session::SessionOutcome& o) {
  static const char* stage_names[] = {"stereo", "droplet", "snake_gate", "control"};
  nlohmann::json stages = nlohmann::json::object();
  for (std::size_t s = 0; s < proto::kStageCount; ++s) stages[stage_names[s]] = percentiles_json(o.stage[s]);
  nlohmann::json j = {
      {"status", o.status},
      {"frames_sent", o.frames_sent},
      {"results_received", o.results_received},
      {"frames_lost", o.frames_lost},
      {"latency_ms", percentiles_json(o.latency_ms)},
      {"link_ms", percentiles_json(o.link_ms)},
      {"pacing_error_ms", percentiles_json(o.pacing_error_ms)},
      {"deadline_ms", o.deadline_ms},
      {"deadline_misses", o.deadline_misses},
      {"deadline_miss_rate", o.frames_sent ? static_cast<double>(o.deadline_misses) / static_cast<double>(o.frames_sent) : 0.0},
      {"board_time", {{"unit", o.board_time_unit}, {"p50", o.board_compute.p50}, {"p95", o.board_compute.p95},
                      {"p99", o.board_compute.p99}, {"max", o.board_compute.max}, {"stages", stages},
                      {"receive_to_done", percentiles_json(o.board_total)}}},
      {"budget_per_frame", {{"unit", o.board_time_unit}, {"value", o.budget_per_frame}}},
      {"budget_overruns", o.budget_overruns},
      {"doors_detected", o.doors_detected},
      {"errors_from_board", o.errors_from_board},
      {"elapsed_s", o.elapsed_s},
      {"achieved_hz", o.achieved_hz},
      {"link", {{"message", o.link_budget.message},
                {"wire_bytes_per_pair", o.link_budget.wire_bytes_per_pair},
                {"max_pairs_per_second", o.link_budget.max_pairs_per_second ? nlohmann::json(*o.link_budget.max_pairs_per_second) : nlohmann::json(nullptr)},
                {"requested_hz", o.link_budget.requested_hz},
                {"effective_hz", o.link_budget.effective_hz},
                {"host", session::link_stats_to_json(o.host_link)},
                {"board", o.board_link ? session::link_stats_to_json(*o.board_link) : nlohmann::json(nullptr)}}},
  };
  nlohmann::json memory = nlohmann::json::object();
  if (o.board_info.is_object()) {
    if (o.board_info.value("static_ram_bytes", 0u) != 0) memory["static_ram_bytes"] = o.board_info["static_ram_bytes"];
    if (o.board_info.value("static_ccm_bytes", 0u) != 0 || o.board_info.value("ccm_bytes", 0u) != 0) {
      memory["static_ccm_bytes"] = o.board_info["static_ccm_bytes"];
    }
  }
  if (o.stack_high_water_bytes) memory["stack_high_water_bytes"] = *o.stack_high_water_bytes;
  j["memory"] = memory;
  if (!o.reason.empty()) j["reason"] = o.reason;
  if (o.evaluation.is_object()) {
    for (auto it = o.evaluation.begin(); it != o.evaluation.end(); ++it) j[it.key()] = it.value();
  }
  if (o.board_resets > 0) j["board_resets"] = o.board_resets;
  return j;
}

void print_summary(const session::SessionOutcome& o, std::int64_t run_id, const std::string& uuid,
                   const std::string& board_desc, const std::string& source, const std::string& db) {
  std::printf("run %lld (%s) %s: %s, %s\n", static_cast<long long>(run_id), uuid.c_str(), o.status.c_str(),
              board_desc.c_str(), source.c_str());
  if (!o.reason.empty()) std::printf("  reason    %s\n", o.reason.c_str());
  if (o.board_info.is_object()) {
    std::printf("  board     firmware %s (%s), clock %s, %d frame buffers\n",
                o.board_info.value("firmware_version", "?").c_str(), o.board_info.value("build_id", "?").c_str(),
                o.board_time_unit.c_str(), o.board_info.value("frame_buffers", 0));
  }
  std::printf("  %s\n", o.link_budget.message.c_str());
  std::printf("  frames    sent %zu, results %zu, lost %zu, %.2f Hz over %.2f s\n", o.frames_sent,
              o.results_received, o.frames_lost, o.achieved_hz, o.elapsed_s);
  std::printf("  latency   p50 %.3f  p95 %.3f  p99 %.3f  max %.3f ms (host clock, send start to result)\n",
              o.latency_ms.p50, o.latency_ms.p95, o.latency_ms.p99, o.latency_ms.max);
  std::printf("  deadline  %.2f ms per frame: %zu missed\n", o.deadline_ms, o.deadline_misses);
  std::printf("  link      frame write p50 %.3f  p99 %.3f ms (host clock)\n", o.link_ms.p50, o.link_ms.p99);
  if (o.pacing_error_ms.count > 0) {
    std::printf("  pacing    jitter p50 %.3f  p99 %.3f  max %.3f ms from the absolute schedule\n",
                o.pacing_error_ms.p50, o.pacing_error_ms.p99, o.pacing_error_ms.max);
  }
  if (o.board_compute.count > 0) {
    std::printf("  compute   p50 %.0f  p99 %.0f  max %.0f %s (board clock; budget %.0f %s, %zu over)\n",
                o.board_compute.p50, o.board_compute.p99, o.board_compute.max, o.board_time_unit.c_str(),
                o.budget_per_frame, o.board_time_unit.c_str(), o.budget_overruns);
    std::printf("  stages    stereo %.0f  droplet %.0f  snake-gate %.0f  control %.0f %s (p50)\n",
                o.stage[0].p50, o.stage[1].p50, o.stage[2].p50, o.stage[3].p50, o.board_time_unit.c_str());
  }
  std::printf("  doors     %zu frames with a door\n", o.doors_detected);
  if (o.evaluation.contains("door_detection")) {
    const auto& a = o.evaluation["door_detection"];
    std::printf("  accuracy  %d true / %d false positives, %d misses over %d frames with a door in view; "
                "bearing error mean %.3f rad\n",
                a.value("true_positives", 0), a.value("false_positives", 0), a.value("misses", 0),
                a.value("frames_with_door_in_view", 0), a["bearing_error_rad"].value("mean", 0.0));
  }
  if (o.evaluation.contains("mission")) {
    const auto& m = o.evaluation["mission"];
    std::printf("  mission   %s: %d attempts, %d passages, %d collisions, %d false doors, %d traversals, %.1f s\n",
                m.value("scenario", "").c_str(), m.value("attempts", 0), m.value("passages", 0),
                m.value("collisions", 0), m.value("false_doors", 0), m.value("traversals", 0), m.value("time_s", 0.0));
  }
  std::printf("  stored in %s\n", db.c_str());
}

}  // namespace

int run_command(const RunArgs& args) {
  // Everything that can be wrong with the request is found before the run row exists.
  const BoardSpec board = parse_board(args.board);
  session::SessionOptions options;
  parse_rate(args.rate, options);
  options.progress = !args.json && ::isatty(STDERR_FILENO);
  if (!args.config.empty()) {
    try {
      options.params = session::load_params_file(args.config);
    } catch (const session::ConfigError& e) {
      throw InputError(e.what());
    }
  }
  std::unique_ptr<session::FrameSource> source;
  try {
    source = session::open_source(args.source);
  } catch (const session::SourceError& e) {
    throw InputError(e.what());
  }
  if (source->size() == 0 && !source->closed_loop()) throw InputError("--source " + args.source + ": no frames");
  options.frames = args.frames;
  options.instructions_cpi = args.cpi;

  boost::asio::io_context io;
  std::unique_ptr<transport::StubProcess> stub;
  std::unique_ptr<transport::QemuProcess> qemu;
  std::unique_ptr<transport::ByteStream> stream;
  std::string board_desc;
  try {
    if (board.kind == "stub") {
      stub = std::make_unique<transport::StubProcess>(io, transport::find_stub_executable());
      stream = stub->take_stream();
      board_desc = "stub (pid " + std::to_string(stub->pid()) + ") on " + stub->slave_path();
    } else if (board.kind == "qemu") {
      const std::string qemu_path = transport::find_qemu_executable();
      const std::string elf = board.path.empty() ? transport::find_firmware_elf() : board.path;
      qemu = std::make_unique<transport::QemuProcess>(io, qemu_path, elf);
      stream = qemu->take_stream();
      board_desc = "qemu (pid " + std::to_string(qemu->pid()) + ") " + elf;
      // QEMU's TCG runs the firmware at ~350 M instructions/s here (~15 ms per frame), a loaded CI
      // machine several times slower: give a result far more time than silicon would need.
      options.result_timeout = std::max(options.result_timeout, std::chrono::milliseconds(5000));
    } else if (board.kind == "serial") {
      stream = transport::open_serial(io, board.path, board.baud);
      board_desc = "serial " + board.path + " @ " + std::to_string(board.baud);
    } else {
      stream = transport::connect_tcp(io, board.host, board.port);
      board_desc = "tcp " + board.host + ":" + std::to_string(board.port);
    }
  } catch (const transport::TransportError& e) {
    throw InputError(e.what());
  }

  auto db = store::Store::open(args.db);
  store::RunMeta meta;
  meta.label = args.label;
  meta.stereohil_version = STEREOHIL_VERSION;
  meta.git_sha = STEREOHIL_GIT_SHA;
  meta.transport = board.kind;
  meta.transport_settings = stream->settings();
  meta.source = source->spec();
  meta.source_hash = source->content_hash();
  meta.config = session::params_to_json(options.params);
  meta.host = hostname();
  meta.rate = args.rate;
  meta.deadline_ms = options.rate_mode == session::RateMode::kFixed ? 1e3 / options.rate_hz : 1e3 / 26.0;
  const std::int64_t run_id = db->begin_run(meta);
  const std::string uuid = db->run_meta(run_id).value("uuid", "");

  session::Session session(io, *stream, *source, *db, run_id, options);
  session.on_board_info = [&](const nlohmann::json& info, const std::string& unit, double budget) {
    db->set_run_board(run_id, info, unit, budget);
  };
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int signo) {
    if (!ec) session.abort(signo == SIGINT ? "interrupted (SIGINT)" : "terminated (SIGTERM)");
  });
  session.on_end = [&] { signals.cancel(); };
  if (!args.json) {
    const std::string count = args.frames ? std::to_string(args.frames)
                              : source->closed_loop() ? std::string("mission")
                                                      : std::to_string(source->size());
    std::fprintf(stderr, "stereohil: run %lld on %s, %s frames from %s at --rate %s\n",
                 static_cast<long long>(run_id), board_desc.c_str(), count.c_str(), args.source.c_str(),
                 source->closed_loop() ? "lockstep (closed loop)" : args.rate.c_str());
  }
  session::SessionOutcome outcome = session.run();

  if (stub) {
    const auto exit = stub->stop();
    for (const auto& line : stub->drain_stderr()) db->add_event(run_id, {0, "stub-stderr", "info", line});
    const std::string how = exit.exited ? "exit code " + std::to_string(exit.code)
                                        : "signal " + std::to_string(exit.signal);
    db->add_event(run_id, {0, "stub-exit", exit.exited && exit.code == 0 ? "info" : "warn", "stub ended: " + how});
  }
  if (qemu) {
    // The session closed the stream: the firmware reads EOF and exits QEMU with its status.
    const auto exit = qemu->stop();
    for (const auto& line : qemu->drain_console()) db->add_event(run_id, {0, "qemu-console", "info", line});
    const std::string how = exit.exited ? "exit code " + std::to_string(exit.code)
                                        : "signal " + std::to_string(exit.signal);
    db->add_event(run_id, {0, "qemu-exit", exit.exited && exit.code == 0 ? "info" : "warn", "qemu ended: " + how});
  }
  db->add_link_stats(run_id, store::LinkStatsRow{0, "host", outcome.host_link.frames_ok, outcome.host_link.bytes_received,
                                                 outcome.host_link.bytes_sent, outcome.host_link.frames_sent,
                                                 outcome.host_link.rejected_cobs, outcome.host_link.rejected_short,
                                                 outcome.host_link.rejected_oversize, outcome.host_link.rejected_crc,
                                                 outcome.host_link.rejected_version, outcome.host_link.rejected_type,
                                                 outcome.host_link.rejected_length, outcome.host_link.rejected_payload,
                                                 outcome.host_link.frames_dropped});
  if (outcome.board_link) {
    const auto& b = *outcome.board_link;
    db->add_link_stats(run_id, store::LinkStatsRow{0, "board", b.frames_ok, b.bytes_received, b.bytes_sent, b.frames_sent,
                                                   b.rejected_cobs, b.rejected_short, b.rejected_oversize, b.rejected_crc,
                                                   b.rejected_version, b.rejected_type, b.rejected_length,
                                                   b.rejected_payload, b.frames_dropped});
  }
  if (source->closed_loop()) {
    std::vector<store::TrajectoryRow> rows;
    for (const auto& t : source->trajectory()) {
      rows.push_back({static_cast<std::int64_t>(t.frame), t.t_s, t.x, t.y, t.z, t.yaw, t.attempt, t.held, t.state,
                      t.command_rps});
    }
    db->add_trajectory(run_id, std::move(rows));
  }
  nlohmann::json summary = outcome_json(outcome);
  db->finish_run(run_id, outcome.status, summary);

  if (args.json) {
    summary["run_id"] = run_id;
    summary["uuid"] = uuid;
    summary["db"] = db->path();
    std::cout << summary.dump() << std::endl;
  } else {
    print_summary(outcome, run_id, uuid, board_desc, args.source, db->path());
  }
  if (outcome.status == "completed") return 0;
  if (outcome.status == "aborted") {
    if (!args.json) std::fprintf(stderr, "stereohil: run %lld aborted: %s\n", static_cast<long long>(run_id), outcome.reason.c_str());
    return 130;
  }
  std::fprintf(stderr, "stereohil: run %lld failed: %s\n", static_cast<long long>(run_id), outcome.reason.c_str());
  return 1;
}

}  // namespace stereohil::cli
