// `stereohil runs` and `stereohil show`: the ground-tool view of the database.
#include <cstdio>
#include <iostream>

#include "cli.h"
#include "stereohil/store/store.h"

namespace stereohil::cli {
namespace {

std::string opt(const std::optional<double>& v) {
  if (!v) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", *v);
  return text;
}

nlohmann::json opt_json(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }

nlohmann::json summary_json(const store::RunSummary& r) {
  return {{"run_id", r.run_id},       {"uuid", r.uuid},
          {"status", r.status},       {"label", r.label},
          {"transport", r.transport}, {"source", r.source},
          {"started_at", r.started_at}, {"ended_at", r.ended_at},
          {"frames", r.frames},       {"results", r.results},
          {"lost", r.lost},           {"deadline_misses", r.deadline_misses},
          {"doors_detected", r.doors_detected},
          {"latency_ms", {{"p50", opt_json(r.latency_p50_ms)}, {"p95", opt_json(r.latency_p95_ms)},
                          {"p99", opt_json(r.latency_p99_ms)}, {"max", opt_json(r.latency_max_ms)}}}};
}

}  // namespace

int runs_command(const std::string& db_path, bool json) {
  auto db = store::Store::open(db_path);
  const auto runs = db->list_runs();
  if (json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& r : runs) list.push_back(summary_json(r));
    std::cout << nlohmann::json{{"db", db->path()}, {"runs", list}}.dump() << std::endl;
    return 0;
  }
  if (runs.empty()) {
    std::printf("no runs in %s\n", db->path().c_str());
    return 0;
  }
  std::printf("%5s  %-8s  %-10s  %-20s  %6s  %6s  %5s  %9s  %9s  %6s  %5s  %s\n", "run", "uuid", "status",
              "started", "frames", "result", "lost", "p50 ms", "p99 ms", "misses", "doors", "source");
  for (const auto& r : runs) {
    std::printf("%5lld  %-8.8s  %-10s  %-20.20s  %6lld  %6lld  %5lld  %9s  %9s  %6lld  %5lld  %s\n",
                static_cast<long long>(r.run_id), r.uuid.c_str(), r.status.c_str(), r.started_at.c_str(),
                static_cast<long long>(r.frames), static_cast<long long>(r.results),
                static_cast<long long>(r.lost), opt(r.latency_p50_ms).c_str(), opt(r.latency_p99_ms).c_str(),
                static_cast<long long>(r.deadline_misses), static_cast<long long>(r.doors_detected),
                r.source.c_str());
  }
  return 0;
}

int show_command(const std::string& db_path, const std::string& ref, bool json) {
  auto db = store::Store::open(db_path);
  const auto id = db->resolve_run(ref);
  if (!id) throw InputError("run '" + ref + "' not found in " + db->path() + " (use a run id, 'last' or a uuid prefix)");
  const auto summary = db->summary(*id);
  nlohmann::json meta = db->run_meta(*id);
  const auto events = db->events(*id);
  const auto links = db->link_stats(*id);
  if (json) {
    nlohmann::json j = meta;
    if (summary) j["summary_view"] = summary_json(*summary);
    nlohmann::json ev = nlohmann::json::array();
    for (const auto& e : events) ev.push_back({{"t_ns", e.t_ns}, {"kind", e.kind}, {"level", e.level}, {"text", e.text}});
    j["events"] = ev;
    nlohmann::json ls = nlohmann::json::array();
    for (const auto& l : links) {
      ls.push_back({{"side", l.side}, {"frames_ok", l.frames_ok}, {"bytes_received", l.bytes_received},
                    {"bytes_sent", l.bytes_sent}, {"rejected_crc", l.rejected_crc}, {"rejected_cobs", l.rejected_cobs},
                    {"rejected_short", l.rejected_short}, {"rejected_oversize", l.rejected_oversize},
                    {"rejected_version", l.rejected_version}, {"rejected_type", l.rejected_type},
                    {"rejected_length", l.rejected_length}, {"rejected_payload", l.rejected_payload},
                    {"frames_dropped", l.frames_dropped}});
    }
    j["link_stats"] = ls;
    std::cout << j.dump() << std::endl;
    return 0;
  }
  std::printf("run %lld  %s  %s\n", static_cast<long long>(*id), meta.value("uuid", "").c_str(),
              meta.value("status", "").c_str());
  std::printf("  label       %s\n", meta.value("label", "").c_str());
  std::printf("  started     %s   ended %s\n", meta.value("started_at", "").c_str(), meta.value("ended_at", "").c_str());
  std::printf("  stereohil   %s (%s) on %s\n", meta.value("stereohil_version", "").c_str(),
              meta.value("git_sha", "").c_str(), meta.value("host", "").c_str());
  std::printf("  transport   %s %s\n", meta.value("transport", "").c_str(),
              meta.contains("transport_settings") ? meta["transport_settings"].dump().c_str() : "");
  if (meta.contains("board") && meta["board"].is_object() && !meta["board"].empty()) {
    const auto& b = meta["board"];
    std::printf("  board       firmware %s (%s), clock %s, %d frame buffers, schema %s\n",
                b.value("firmware_version", "").c_str(), b.value("build_id", "").c_str(),
                b.value("clock_unit", "").c_str(), b.value("frame_buffers", 0), b.value("schema_hash", "").c_str());
  }
  std::printf("  source      %s (hash %s)\n", meta.value("source", "").c_str(), meta.value("source_hash", "").c_str());
  std::printf("  rate        %s\n", meta.value("rate", "").c_str());
  if (summary) {
    std::printf("  frames      %lld sent, %lld results, %lld lost, %lld deadline misses\n",
                static_cast<long long>(summary->frames), static_cast<long long>(summary->results),
                static_cast<long long>(summary->lost), static_cast<long long>(summary->deadline_misses));
    std::printf("  latency     p50 %s  p95 %s  p99 %s  max %s ms (host clock)\n", opt(summary->latency_p50_ms).c_str(),
                opt(summary->latency_p95_ms).c_str(), opt(summary->latency_p99_ms).c_str(),
                opt(summary->latency_max_ms).c_str());
    std::printf("  doors       %lld frames with a door\n", static_cast<long long>(summary->doors_detected));
  }
  if (meta.contains("summary") && meta["summary"].is_object()) {
    const auto& s = meta["summary"];
    if (s.contains("board_time")) {
      const auto& bt = s["board_time"];
      std::printf("  compute     p50 %.0f  p99 %.0f  max %.0f %s (board clock)\n", bt.value("p50", 0.0),
                  bt.value("p99", 0.0), bt.value("max", 0.0), bt.value("unit", "").c_str());
    }
    if (s.contains("memory") && !s["memory"].empty()) std::printf("  memory      %s\n", s["memory"].dump().c_str());
    if (s.contains("reason")) std::printf("  reason      %s\n", s.value("reason", "").c_str());
  }
  for (const auto& l : links) {
    std::printf("  link %-6s frames ok %lld, bytes in %lld / out %lld, rejected crc %lld cobs %lld short %lld "
                "oversize %lld length %lld type %lld, dropped %lld\n",
                l.side.c_str(), static_cast<long long>(l.frames_ok), static_cast<long long>(l.bytes_received),
                static_cast<long long>(l.bytes_sent), static_cast<long long>(l.rejected_crc),
                static_cast<long long>(l.rejected_cobs), static_cast<long long>(l.rejected_short),
                static_cast<long long>(l.rejected_oversize), static_cast<long long>(l.rejected_length),
                static_cast<long long>(l.rejected_type), static_cast<long long>(l.frames_dropped));
  }
  std::printf("  events      %zu\n", events.size());
  for (const auto& e : events) {
    if (e.level == "info" && e.kind != "stub-exit" && e.kind != "link") continue;
    std::printf("    [%s] %s: %s\n", e.level.c_str(), e.kind.c_str(), e.text.c_str());
  }
  return 0;
}

}  // namespace stereohil::cli
