#include "stereohil/report/report.h"

#include <fmt/format.h>

#include <functional>

#include "stereohil/protocol/fields.h"

namespace stereohil::report {
namespace {

std::string opt(const std::optional<double>& v) { return v ? fmt::format("{:.3f}", *v) : "-"; }
nlohmann::json opt_json(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }

}  // namespace

nlohmann::json view_json(const store::RunSummary& r) {
  return {{"run_id", r.run_id},       {"uuid", r.uuid},
          {"status", r.status},       {"label", r.label},
          {"transport", r.transport}, {"source", r.source},
          {"started_at", r.started_at}, {"ended_at", r.ended_at},
          {"frames", r.frames},       {"results", r.results},
          {"lost", r.lost},           {"deadline_misses", r.deadline_misses},
          {"doors_detected", r.doors_detected},
          {"latency_ms", {{"p50", opt_json(r.latency_p50_ms)}, {"p95", opt_json(r.latency_p95_ms)},
                          {"p99", opt_json(r.latency_p99_ms)}, {"max", opt_json(r.latency_max_ms)}}},
          {"mission", r.mission}};
}

namespace {

// The LINK_STATS counters of a row, by their wire names.
struct CounterLister {
  std::vector<std::pair<const char*, std::uint32_t>> out;
  void field(const std::uint32_t& v, const char* name) { out.emplace_back(name, v); }
};

double num(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : 0.0;
}

// A text field of a stored row; null (a run still running has no end time) or absent give `dflt`.
std::string text(const nlohmann::json& j, const char* key, const std::string& dflt = "") {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : dflt;
}

// "3 damaged_to_board, 1 timeout" from {cause: count}; empty when nothing was lost.
// A member of a stored summary that may be absent (a summary written by an older version, or a
// report read back over the daemon's API): an empty object then, never an assertion.
const nlohmann::json& at(const nlohmann::json& j, const char* key) {
  static const nlohmann::json kEmpty = nlohmann::json::object();
  if (!j.is_object()) return kEmpty;
  const auto it = j.find(key);
  return it != j.end() ? *it : kEmpty;
}

std::string causes_text(const std::vector<std::pair<std::string, std::int64_t>>& causes) {
  std::string out;
  for (const auto& [cause, n] : causes) {
    if (n == 0) continue;
    out += fmt::format("{}{} {}", out.empty() ? "" : ", ", n, cause);
  }
  return out;
}

constexpr std::size_t kMaxEventsShown = 30;

long long integer(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<long long>() : 0;
}

// A ratio that may be undefined (null): "n/a" rather than a made-up 0.
std::string ratio_text(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? fmt::format("{:.3f}", it->get<double>()) : std::string("n/a");
}

std::string mrad_text(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? fmt::format("{:.1f} mrad", 1000.0 * it->get<double>()) : std::string("n/a");
}

void accuracy_lines(const nlohmann::json& a, const std::function<void(const std::string&)>& line) {
  const long long in_view = integer(a, "frames_with_door_in_view"), misses = integer(a, "misses");
  // Summaries stored before "detected_in_view" existed: it is in_view - misses by definition.
  const long long detected = a.contains("detected_in_view") ? integer(a, "detected_in_view") : in_view - misses;
  const long long tp = integer(a, "true_positives"), fp = integer(a, "false_positives");
  line(fmt::format("  accuracy  {} of {} frames with a door in view detected, {} missed (recall {})", detected, in_view,
                   misses, ratio_text(a, "recall")));
  std::string partial;
  if (a.contains("true_positives_partly_in_view") && integer(a, "true_positives_partly_in_view") > 0) {
    partial = fmt::format(", {} of them on doors partly in view", integer(a, "true_positives_partly_in_view"));
  }
  line(fmt::format("            {} doors reported: {} true{}, {} false (precision {}); {} lost frames", tp + fp, tp,
                   partial, fp, ratio_text(a, "precision"), integer(a, "lost_frames")));
  const nlohmann::json& b = a.contains("bearing_error_rad") ? a["bearing_error_rad"] : nlohmann::json::object();
  line(fmt::format("            bearing error of the true doors: mean {}, p50 {}, p95 {}, max {}", mrad_text(b, "mean"),
                   mrad_text(b, "p50"), mrad_text(b, "p95"), mrad_text(b, "max")));
}

std::string percent_text(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? fmt::format("{:.2f} %", 100.0 * it->get<double>()) : std::string("n/a");
}

// README "Stereo accuracy": pooled over the scored frames, over the left image's pixels with truth.
void stereo_lines(const nlohmann::json& st, const std::function<void(const std::string&)>& line) {
  const auto mae = st.find("mae_px");
  line(fmt::format("  stereo    density {} ({} of {} pixels with truth matched), bad-1px {}, bad-2px {}, MAE {}",
                   ratio_text(st, "density"), integer(st, "matched"), integer(st, "truth_pixels"),
                   percent_text(st, "bad1"), percent_text(st, "bad2"),
                   mae != st.end() && mae->is_number() ? fmt::format("{:.3f} px", mae->get<double>()) : std::string("n/a")));
  const long long unscored = integer(st, "frames_unscored");
  line(fmt::format("            over {} frames{}", integer(st, "frames"),
                   unscored > 0 ? fmt::format("; {} frames not scored (the board's match counts differ from this "
                                              "build's core)",
                                              unscored)
                                : std::string()));
}

// A source read straight from a legacy capture: what the parser had to throw away.
void capture_lines(const nlohmann::json& c, const std::function<void(const std::string&)>& line) {
  line(fmt::format("  capture   {} complete images, {} damaged, {} of {} bytes outside any image", integer(c, "images_complete"),
                   integer(c, "images_damaged"), integer(c, "bytes_outside_images"), integer(c, "bytes")));
}

void mission_lines(const nlohmann::json& mi, const std::function<void(const std::string&)>& line) {
  line(fmt::format("  mission   {} seed {}: {} attempts, {} passages, {} collisions, {} false doors, {} timeouts, "
                   "{} traversals; {:.1f} s ({:.1f} s flying){}",
                   mi.value("scenario", ""), integer(mi, "seed"), integer(mi, "attempts"), integer(mi, "passages"),
                   integer(mi, "collisions"), integer(mi, "false_doors"), integer(mi, "timeouts"),
                   integer(mi, "traversals"), num(mi, "time_s"), num(mi, "flight_time_s"),
                   mi.value("done", true) ? "" : " (not finished: --frames ended it)"));
  if (!mi.contains("attempt_log") || !mi["attempt_log"].is_array()) return;
  for (const auto& a : mi["attempt_log"]) {
    const std::string object = a.value("object", "");
    const std::string kind = a.value("object_kind", "");
    const std::string state = a.value("board_state", "");
    line(fmt::format("    attempt {:>2}  {:<12} frames {}..{}, {:.1f} s flying{}{}{}", integer(a, "index") + 1,
                     a.value("reason", ""), integer(a, "first_frame"), integer(a, "last_frame"), num(a, "flight_time_s"),
                     object.empty() ? "" : ", " + object + (kind.empty() ? "" : " (" + kind + ")"),
                     state.empty() ? "" : ", board in " + state,
                     integer(a, "traversals") > 0 ? fmt::format(", {} traversals", integer(a, "traversals")) : ""));
  }
}

}  // namespace

nlohmann::json memory_regions(const RunReport& r) {
  // The board's regions (BOARD_INFO sizes) against what its image places there; the stack is
  // reported apart: its block is part of the static figure, its high-water mark is measured.
  nlohmann::json out = nlohmann::json::array();
  const nlohmann::json& b = r.meta.contains("board") && r.meta["board"].is_object() ? r.meta["board"] : nlohmann::json::object();
  const nlohmann::json& s = r.summary();
  const nlohmann::json& mem = s.contains("memory") && s["memory"].is_object() ? s["memory"] : nlohmann::json::object();
  auto region = [&](const char* name, const char* size_key, const char* used_key) {
    const long long size = integer(b, size_key), used = integer(b, used_key);
    if (size == 0 && used == 0) return;
    nlohmann::json j = {{"region", name}, {"size_bytes", size}, {"static_bytes", used}};
    j["percent"] = size > 0 ? nlohmann::json(100.0 * static_cast<double>(used) / static_cast<double>(size)) : nlohmann::json(nullptr);
    out.push_back(j);
  };
  region("SRAM", "ram_bytes", "static_ram_bytes");
  region("CCM", "ccm_bytes", "static_ccm_bytes");
  if (mem.contains("stack_high_water_bytes")) {
    out.push_back({{"region", "stack"}, {"high_water_bytes", mem["stack_high_water_bytes"]}});
  }
  return out;
}

bool RunReport::finished() const { return meta.contains("summary") && meta["summary"].is_object(); }

const nlohmann::json& RunReport::summary() const {
  static const nlohmann::json kEmpty = nlohmann::json::object();
  return finished() ? meta["summary"] : kEmpty;
}

RunReport load_report(store::Store& store, std::int64_t run_id) {
  RunReport r;
  r.run_id = run_id;
  r.db_path = store.path();
  r.meta = store.run_meta(run_id);
  if (r.meta.is_null()) throw store::StoreError("run " + std::to_string(run_id) + " not found in " + store.path());
  r.view = store.summary(run_id);
  r.lost_by_cause = store.lost_by_cause(run_id);
  r.events = store.events(run_id);
  r.link_stats = store.link_stats(run_id);
  r.checks = store.checks(run_id);
  return r;
}

std::string render_text(const RunReport& r) {
  const nlohmann::json& m = r.meta;
  const nlohmann::json& s = r.summary();
  std::string t;
  auto line = [&t](const std::string& text) {
    t += text;
    t += '\n';
  };
  const std::string status = text(m, "status");
  line(fmt::format("run {} ({}) {}: {}, {}", r.run_id, text(m, "uuid"), status, text(m, "transport"),
                   text(m, "source")));
  if (s.contains("reason")) line("  reason    " + text(s, "reason"));
  if (s.contains("failure")) line("  failure   " + text(s, "failure"));
  if (!text(m, "label").empty()) line("  label     " + text(m, "label"));
  line(fmt::format("  when      {} .. {}", text(m, "started_at"), text(m, "ended_at", "(running)")));
  if (status == "running") {
    line(fmt::format("  live      still running (pid {} on {}): the figures below are what is stored so far",
                     m.contains("pid") && m["pid"].is_number() ? m["pid"].get<long long>() : 0LL, text(m, "host")));
  }
  line(fmt::format("  harness   stereohil {} ({}) on {}", text(m, "stereohil_version"), text(m, "git_sha"),
                   text(m, "host")));
  if (m.contains("provenance") && m["provenance"].is_object() && !m["provenance"].empty()) {
    const auto& p = m["provenance"];
    const auto prov = [&p](const char* key) {
      return p.contains(key) && p[key].is_string() ? p[key].get<std::string>() : std::string("?");
    };
    const std::string dirty = !p.contains("git_dirty") || p["git_dirty"].is_null() ? "tree state unknown"
                              : p["git_dirty"].get<bool>()                           ? "dirty tree"
                                                                                     : "clean tree";
    line(fmt::format("  build     {}, {}, {}{}", prov("build_type"), prov("compiler"), dirty,
                     p.contains("qemu_version") ? ", " + prov("qemu_version") : ""));
    if (p.contains("command_line")) line("  command   " + prov("command_line"));
  }
  line(fmt::format("  transport {} {}", text(m, "transport"),
                   m.contains("transport_settings") ? m["transport_settings"].dump() : ""));
  if (m.contains("board") && m["board"].is_object() && !m["board"].empty()) {
    const auto& b = m["board"];
    line(fmt::format("  board     firmware {} ({}), clock {}, {} frame buffers, schema {}",
                     b.value("firmware_version", "?"), b.value("build_id", "?"), b.value("clock_unit", "?"),
                     b.value("frame_buffers", 0), b.value("schema_hash", "?")));
  }
  {
    const nlohmann::json& p = m.contains("provenance") && m["provenance"].is_object() ? m["provenance"] : nlohmann::json::object();
    std::string rate = "--rate " + text(m, "rate");
    if (p.contains("rate_requested") && p["rate_requested"].is_string() && p["rate_requested"].get<std::string>() != text(m, "rate")) {
      rate += " (asked for " + p["rate_requested"].get<std::string>() + ")";
    }
    std::string seed;
    if (p.contains("source_seed") && p["source_seed"].is_number()) seed = fmt::format(", seed {}", p["source_seed"].get<long long>());
    line(fmt::format("  source    {} (hash {}{}), {}", text(m, "source"), text(m, "source_hash"), seed, rate));
  }
  if (s.contains("link")) {
    const auto& l = s["link"];
    std::string message = l.value("message", "");
    if (message.rfind("link: ", 0) == 0) message = message.substr(6);
    line("  link      " + message);
    std::string model = fmt::format("            model: {} B per frame pair on the wire", integer(l, "wire_bytes_per_pair"));
    if (l.contains("max_pairs_per_second") && l["max_pairs_per_second"].is_number()) {
      model += fmt::format(", at most {:.1f} pairs/s", l["max_pairs_per_second"].get<double>());
    }
    if (num(l, "requested_hz") > 0) {
      model += fmt::format("; {:.2f} Hz requested, {:.2f} Hz used", num(l, "requested_hz"), num(l, "effective_hz"));
    }
    line(model);
  }
  if (!s.empty()) {
    line(fmt::format("  frames    sent {}, results {}, lost {}, {:.2f} Hz over {:.2f} s", s.value("frames_sent", 0),
                     s.value("results_received", 0), s.value("frames_lost", 0), num(s, "achieved_hz"),
                     num(s, "elapsed_s")));
    if (s.value("frames_lost", 0) > 0 && s.contains("frames_lost_by_cause") && s["frames_lost_by_cause"].is_object()) {
      std::vector<std::pair<std::string, std::int64_t>> causes;
      for (auto it = s["frames_lost_by_cause"].begin(); it != s["frames_lost_by_cause"].end(); ++it) {
        if (it->is_number_integer()) causes.emplace_back(it.key(), it->get<std::int64_t>());
      }
      line(fmt::format("  lost      {} (allowed {:g} % of the frames sent)", causes_text(causes), num(s, "max_loss_pct")));
    }
    if (s.value("control_retries", 0) > 0) {
      line(fmt::format("  retries   {} control message(s) sent again", s.value("control_retries", 0)));
    }
    const auto& lat = at(s, "latency_ms");
    line(fmt::format("  latency   p50 {:.3f}  p95 {:.3f}  p99 {:.3f}  max {:.3f} ms (host clock, send start to result)",
                     num(lat, "p50"), num(lat, "p95"), num(lat, "p99"), num(lat, "max")));
    const nlohmann::json dl = s.value("deadline", nlohmann::json::object());
    if (dl.value("domain", "host") == "board") {
      line(fmt::format("  deadline  {:.2f} ms per frame: {} missed in board time (the host clock of the emulator said {})",
                       num(s, "deadline_ms"), s.value("deadline_misses", 0), dl.value("host_clock_misses", 0)));
      line(fmt::format("            board time p50 {:.3f}  p99 {:.3f}  max {:.3f} ms = compute p99 {:.3f} ms "
                       "(instructions x CPI {:.2f} / {:.0f} MHz) + link p99 {:.3f} ms ({})",
                       num(at(dl, "total_ms"), "p50"), num(at(dl, "total_ms"), "p99"), num(at(dl, "total_ms"), "max"),
                       num(at(dl, "compute_ms"), "p99"), num(dl, "cpi"), num(dl, "cpu_hz") / 1e6, num(at(dl, "link_ms"), "p99"),
                       dl.value("link_model", "")));
    } else {
      line(fmt::format("  deadline  {:.2f} ms per frame: {} missed (host clock)", num(s, "deadline_ms"),
                       s.value("deadline_misses", 0)));
    }
    const auto& link = at(s, "link_ms");
    line(fmt::format("  link      frame write p50 {:.3f}  p99 {:.3f} ms (host clock)", num(link, "p50"), num(link, "p99")));
    const auto& pacing = at(s, "pacing_error_ms");
    if (num(pacing, "max") > 0) {
      line(fmt::format("  pacing    jitter p50 {:.3f}  p99 {:.3f}  max {:.3f} ms from the absolute schedule",
                       num(pacing, "p50"), num(pacing, "p99"), num(pacing, "max")));
    }
    const auto& bt = at(s, "board_time");
    if (num(bt, "max") > 0) {
      const std::string unit = bt.value("unit", "");
      line(fmt::format("  compute   p50 {:.0f}  p99 {:.0f}  max {:.0f} {} (board clock; budget {:.0f} {}, {} over)",
                       num(bt, "p50"), num(bt, "p99"), num(bt, "max"), unit, num(at(s, "budget_per_frame"), "value"), unit,
                       s.value("budget_overruns", 0)));
      const auto& st = at(bt, "stages");
      line(fmt::format("  stages    stereo {:.0f}  droplet {:.0f}  snake-gate {:.0f}  control {:.0f} {} (p50)",
                       num(at(st, "stereo"), "p50"), num(at(st, "droplet"), "p50"), num(at(st, "snake_gate"), "p50"),
                       num(at(st, "control"), "p50"), unit));
    }
    const nlohmann::json regions = memory_regions(r);
    if (regions.empty()) {
      line("  memory    not reported by this board (a host stub has no static memory map)");
    }
    for (const auto& g : regions) {
      if (g.contains("high_water_bytes")) {
        line(fmt::format("  memory    stack high-water {} B (deepest overwritten word of the painted stack)",
                         integer(g, "high_water_bytes")));
      } else {
        if (g["percent"].is_number()) {
          line(fmt::format("  memory    {:<5} {:>7} of {:>7} B static ({:.1f} %)", g.value("region", ""),
                           integer(g, "static_bytes"), integer(g, "size_bytes"), g["percent"].get<double>()));
        } else {
          line(fmt::format("  memory    {:<5} {:>7} B static (the board reports no region size)", g.value("region", ""),
                           integer(g, "static_bytes")));
        }
      }
    }
    if (s.contains("snake_gate") && num(at(at(s, "snake_gate"), "pixel_tests"), "max") > 0) {
      const auto& sg = at(s, "snake_gate");
      line(fmt::format("  gates     pixel tests p50 {:.0f}  p99 {:.0f}  max {:.0f} per frame; {} frames used up the bound",
                       num(at(sg, "pixel_tests"), "p50"), num(at(sg, "pixel_tests"), "p99"), num(at(sg, "pixel_tests"), "max"),
                       sg.value("frames_budget_exhausted", 0)));
    }
    line(fmt::format("  doors     {} frames with a door reported", s.value("doors_detected", 0)));
    if (s.contains("door_detection")) accuracy_lines(s["door_detection"], line);
    if (s.contains("stereo") && s["stereo"].is_object()) stereo_lines(s["stereo"], line);
    if (s.contains("legacy_capture") && s["legacy_capture"].is_object()) capture_lines(s["legacy_capture"], line);
    if (s.contains("mission")) mission_lines(s["mission"], line);
    if (s.contains("mission") || s.contains("board_resets")) {
      line(fmt::format("  resets    {} board resets (RESET + CONFIGURE between attempts)", s.value("board_resets", 0)));
    }
    // Checks (run --expect / --limits) are judged elsewhere and stored in the summary as
    // "checks": [{"expr", "passed", "value", ...}]; this is the one place they are shown.
    if (s.contains("checks") && s["checks"].is_array()) {
      std::size_t failed = 0;
      for (const auto& c : s["checks"]) failed += c.value("passed", false) ? 0 : 1;
      line(fmt::format("  checks    {} of {} passed", s["checks"].size() - failed, s["checks"].size()));
      for (const auto& c : s["checks"]) {
        line(fmt::format("    {} {}{}", c.value("passed", false) ? "pass" : "FAIL", c.value("expr", c.dump()),
                         c.contains("value") ? " (value " + c["value"].dump() + ")" : ""));
      }
    }
  } else if (r.view) {
    line(fmt::format("  frames    {} stored so far, {} results, {} lost, {} deadline misses", r.view->frames,
                     r.view->results, r.view->lost, r.view->deadline_misses));
    if (r.view->lost > 0) line("  lost      " + causes_text(r.lost_by_cause));
    line(fmt::format("  latency   p50 {}  p95 {}  p99 {}  max {} ms (host clock, so far)", opt(r.view->latency_p50_ms),
                     opt(r.view->latency_p95_ms), opt(r.view->latency_p99_ms), opt(r.view->latency_max_ms)));
  }
  t += render_checks(r.checks);
  for (const auto& l : r.link_stats) {
    CounterLister c;
    proto::visit_fields(c, l.counters);
    std::string text = fmt::format("  link {:<5}", l.side);
    for (const auto& [name, value] : c.out) {
      if (value != 0) text += fmt::format(" {} {},", name, value);
    }
    if (text.back() == ',') text.pop_back();
    line(text);
  }
  // The first warnings say how trouble began, the last how the run ended; a faulty link can
  // leave thousands in between (show --json lists them all).
  std::vector<const store::EventRow*> notable;
  for (const auto& e : r.events) {
    if (e.level != "info" && e.level != "debug") notable.push_back(&e);
  }
  if (!notable.empty()) line("  events");
  for (std::size_t i = 0; i < notable.size(); ++i) {
    if (notable.size() > kMaxEventsShown && i == kMaxEventsShown / 2) {
      line(fmt::format("    ... {} more warnings ...", notable.size() - kMaxEventsShown));
      i = notable.size() - kMaxEventsShown / 2;
    }
    const auto& e = *notable[i];
    line(fmt::format("    [{}] {}: {}", e.level, e.kind, e.text));
  }
  line(fmt::format("  stored in {} ({} events)", r.db_path, r.events.size()));
  return t;
}

nlohmann::json to_json(const RunReport& r) {
  nlohmann::json j = r.meta;
  j["memory_regions"] = memory_regions(r);
  if (r.view) j["summary_view"] = view_json(*r.view);
  nlohmann::json ev = nlohmann::json::array();
  for (const auto& e : r.events) ev.push_back({{"t_ns", e.t_ns}, {"kind", e.kind}, {"level", e.level}, {"text", e.text}});
  j["events"] = ev;
  nlohmann::json ls = nlohmann::json::array();
  for (const auto& l : r.link_stats) {
    CounterLister c;
    proto::visit_fields(c, l.counters);
    nlohmann::json row = {{"side", l.side}, {"t_ns", l.t_ns}};
    for (const auto& [name, value] : c.out) row[name] = value;
    ls.push_back(row);
  }
  j["link_stats"] = ls;
  j["checks"] = checks_json(r.checks);
  return j;
}

nlohmann::json checks_json(const std::vector<store::CheckRow>& checks) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& c : checks) {
    out.push_back({{"expr", c.expr},
                   {"origin", c.origin},
                   {"passed", c.passed},
                   {"lhs", opt_json(c.lhs)},
                   {"rhs", opt_json(c.rhs)},
                   {"detail", c.detail}});
  }
  return out;
}

std::string render_checks(const std::vector<store::CheckRow>& checks) {
  if (checks.empty()) return "";
  std::size_t passed = 0;
  for (const auto& c : checks) passed += c.passed ? 1 : 0;
  std::string t = fmt::format("  checks    {} of {} passed\n", passed, checks.size());
  for (const auto& c : checks) {
    t += fmt::format("    {}  {}  ({}: {})\n", c.passed ? "pass" : "FAIL", c.detail, c.origin, c.expr);
  }
  return t;
}

std::string render_sweep_text(const nlohmann::json& w) {
  std::string t;
  const auto& seeds = w["seeds"];
  t += fmt::format("sweep {} ({}) {}: {} on {}, seeds {}..{}, --jobs {}\n", w.value("sweep_id", 0), w.value("uuid", ""),
                   w.value("status", ""), w.value("source", ""), w.value("board", ""), seeds[0].get<long long>(),
                   seeds[1].get<long long>(), w.value("jobs", 0));
  if (!w.value("label", "").empty()) t += "  label     " + w.value("label", "") + "\n";
  t += fmt::format("  when      {} .. {}", w.value("started_at", ""),
                   w["ended_at"].is_string() ? w["ended_at"].get<std::string>() : std::string("(running)"));
  if (w["elapsed_s"].is_number()) t += fmt::format(" ({:.1f} s)", w["elapsed_s"].get<double>());
  t += "\n";
  const nlohmann::json& s = w["summary"];
  if (!s.is_object()) return t;
  t += fmt::format("  runs      {} ({} completed, {} failed or aborted)\n", s.value("runs", 0), s.value("completed", 0),
                   s.value("not_completed", 0));
  if (s.contains("figures") && !s["figures"].empty()) {
    t += fmt::format("  {:<42} {:>10} {:>10} {:>23} {:>19}\n", "figure", "mean", "sd", "95% CI of the mean",
                     "min .. max");
    for (auto it = s["figures"].begin(); it != s["figures"].end(); ++it) {
      const auto& f = it.value();
      t += fmt::format("  {:<42} {:>10.4g} {:>10.4g} {:>10.4g} .. {:<10.4g} {:>8.4g} .. {:<8.4g}\n", it.key(),
                       num(f, "mean"), num(f, "sd"), num(f, "ci95_lo"), num(f, "ci95_hi"), num(f, "min"), num(f, "max"));
    }
  }
  if (s.contains("interval")) t += "  interval: " + s.value("interval", "") + "\n";
  if (s.contains("ends") && s["ends"].is_array() && !s["ends"].empty()) {
    t += "  how the attempts ended (count, reason, what it was, the board's last flight state):\n";
    for (const auto& e : s["ends"]) {
      const std::string kind = e.value("object_kind", "");
      const std::string state = e.value("board_state", "");
      t += fmt::format("    {:>5}  {:<13} {:<12} {}\n", e.value("count", 0), e.value("reason", ""), kind.empty() ? "-" : kind,
                       state.empty() ? "-" : state);
    }
  }
  return t;
}

namespace {

struct CounterReader {
  const nlohmann::json& row;
  void field(std::uint32_t& v, const char* name) { v = row.value(name, 0u); }
};

std::optional<double> opt_num(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? std::optional<double>(it->get<double>()) : std::nullopt;
}

}  // namespace

RunReport from_json(const nlohmann::json& j) {
  RunReport r;
  r.meta = j;
  for (const char* key : {"summary_view", "events", "link_stats", "db", "job"}) r.meta.erase(key);
  r.run_id = j.value("run_id", std::int64_t{0});
  r.db_path = j.value("db", "");
  if (j.contains("summary_view") && j["summary_view"].is_object()) {
    const auto& v = j["summary_view"];
    store::RunSummary s;
    s.run_id = v.value("run_id", std::int64_t{0});
    s.uuid = v.value("uuid", "");
    s.status = v.value("status", "");
    s.label = v.value("label", "");
    s.transport = v.value("transport", "");
    s.source = v.value("source", "");
    s.started_at = v.value("started_at", "");
    s.ended_at = v.value("ended_at", "");
    s.frames = v.value("frames", std::int64_t{0});
    s.results = v.value("results", std::int64_t{0});
    s.lost = v.value("lost", std::int64_t{0});
    s.deadline_misses = v.value("deadline_misses", std::int64_t{0});
    s.doors_detected = v.value("doors_detected", std::int64_t{0});
    const auto& lat = v.value("latency_ms", nlohmann::json::object());
    s.latency_p50_ms = opt_num(lat, "p50");
    s.latency_p95_ms = opt_num(lat, "p95");
    s.latency_p99_ms = opt_num(lat, "p99");
    s.latency_max_ms = opt_num(lat, "max");
    r.view = s;
  }
  for (const auto& e : j.value("events", nlohmann::json::array())) {
    r.events.push_back({e.value("t_ns", std::int64_t{0}), e.value("kind", ""), e.value("level", ""), e.value("text", "")});
  }
  for (const auto& l : j.value("link_stats", nlohmann::json::array())) {
    store::LinkStatsRow row;
    row.t_ns = l.value("t_ns", std::int64_t{0});
    row.side = l.value("side", "");
    CounterReader c{l};
    proto::visit_fields(c, row.counters);
    r.link_stats.push_back(std::move(row));
  }
  return r;
}

nlohmann::json run_json(const RunReport& r) {
  nlohmann::json j = r.summary();
  if (!r.checks.empty()) j["checks"] = checks_json(r.checks);
  if (r.finished()) j["memory_regions"] = memory_regions(r);
  j["run_id"] = r.run_id;
  j["uuid"] = r.meta.value("uuid", "");
  j["db"] = r.db_path;
  return j;
}

}  // namespace stereohil::report
