#include "stereohil/sweep/sweep.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <map>
#include <mutex>
#include <thread>
#include <tuple>

#include "stereohil/run/recorder.h"
#include "stereohil/stats/inference.h"
#include "stereohil/transport/board.h"

namespace stereohil::sweep {
namespace {

std::optional<std::uint32_t> parse_u32(const std::string& s) {
  std::uint32_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

void collect(const nlohmann::json& j, const std::string& prefix, std::map<std::string, std::vector<double>>* out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path = prefix + "." + it.key();
    if (it->is_object()) {
      collect(*it, path, out);
    } else if (it->is_number() || it->is_boolean()) {
      (*out)[path].push_back(it->is_boolean() ? (it->get<bool>() ? 1.0 : 0.0) : it->get<double>());
    }
  }
}

}  // namespace

bool SweepOutcome::all_completed() const {
  for (const auto& r : runs) {
    if (r.status != "completed") return false;
  }
  return !runs.empty();
}

std::pair<std::uint32_t, std::uint32_t> parse_seeds(const std::string& text) {
  const auto dots = text.find("..");
  const auto a = parse_u32(text.substr(0, dots));
  const auto b = dots == std::string::npos ? a : parse_u32(text.substr(dots + 2));
  if (!a || !b) throw SweepError("--seeds " + text + ": expected A..B (e.g. 1..50) or one seed");
  if (*a > *b) throw SweepError("--seeds " + text + ": the first seed is larger than the last");
  if (*b - *a >= 100000) throw SweepError("--seeds " + text + ": more than 100,000 seeds");
  return {*a, *b};
}

std::string source_with_seed(const std::string& source, std::uint32_t seed) {
  const auto colon = source.find(':');
  const std::string kind = source.substr(0, colon);
  if (kind != "synthetic" && kind != "closed-loop") {
    throw SweepError("--source " + source + ": a sweep varies the seed of a rendered source (synthetic:SCENE or "
                     "closed-loop:SCENARIO); stored frames have none");
  }
  if (source.find("seed=") != std::string::npos) {
    throw SweepError("--source " + source + ": leave the seed out, --seeds gives it");
  }
  return source + ",seed=" + std::to_string(seed);
}

nlohmann::json sweep_statistics(const std::vector<nlohmann::json>& summaries) {
  std::map<std::string, std::vector<double>> values;
  for (const auto& s : summaries) {
    for (const char* group : {"mission", "door_detection"}) {
      if (s.contains(group) && s[group].is_object()) collect(s[group], group, &values);
    }
    for (const char* path : {"frames_sent", "deadline_misses", "doors_detected"}) {
      if (s.contains(path) && s[path].is_number()) values[path].push_back(s[path].get<double>());
    }
    for (const char* stat : {"p50", "p99"}) {
      if (s.contains("board_time") && s["board_time"].contains(stat)) {
        values[std::string("board_time.") + stat].push_back(s["board_time"][stat].get<double>());
      }
    }
    if (s.contains("snake_gate")) values["snake_gate.frames_budget_exhausted"].push_back(s["snake_gate"].value("frames_budget_exhausted", 0.0));
  }
  values.erase("mission.seed");  // what varies, not what is measured
  // How the attempts ended, tallied by what ended them, what it was and what the board was doing.
  std::map<std::tuple<std::string, std::string, std::string>, int> ends;
  for (const auto& s : summaries) {
    if (!s.contains("mission") || !s["mission"].is_object()) continue;
    const nlohmann::json& log = s["mission"].value("attempt_log", nlohmann::json::array());
    if (!log.is_array()) continue;
    for (const auto& a : log) {
      if (!a.is_object()) continue;
      ++ends[{a.value("reason", ""), a.value("object_kind", ""), a.value("board_state", "")}];
    }
  }
  std::vector<std::pair<std::tuple<std::string, std::string, std::string>, int>> by_count(ends.begin(), ends.end());
  std::stable_sort(by_count.begin(), by_count.end(), [](const auto& x, const auto& y) { return x.second > y.second; });
  nlohmann::json end_rows = nlohmann::json::array();
  for (const auto& [key, n] : by_count) {
    end_rows.push_back({{"reason", std::get<0>(key)}, {"object_kind", std::get<1>(key)},
                        {"board_state", std::get<2>(key)}, {"count", n}});
  }
  nlohmann::json figures = nlohmann::json::object();
  for (const auto& [name, v] : values) {
    const stats::MeanInterval m = stats::mean_interval(v);
    figures[name] = {{"n", m.n},       {"mean", m.mean}, {"sd", m.sd}, {"ci95_lo", m.lo},
                     {"ci95_hi", m.hi}, {"min", m.min},   {"max", m.max}};
  }
  return {{"runs", summaries.size()},
          {"interval", "95 % confidence interval of the mean: Student t with n - 1 degrees of freedom; "
                       "sd is the sample standard deviation over the seeds"},
          {"figures", figures},
          {"ends", end_rows}};
}

SweepOutcome run_sweep(const SweepSpec& spec, store::Store& store, const std::function<void(const std::string&)>& progress) {
  if (spec.jobs == 0 || spec.jobs > 64) throw SweepError("--jobs " + std::to_string(spec.jobs) + ": expected 1..64");
  transport::BoardSpec board;
  try {
    board = transport::parse_board_spec(spec.run.board);
  } catch (const transport::BoardSpecError& e) {
    throw run::RunError(run::RunError::Kind::kUsage, e.what());
  }
  if (spec.jobs > 1 && board.kind != "stub" && board.kind != "qemu" && board.kind != "inproc") {
    throw SweepError("--jobs " + std::to_string(spec.jobs) + " with --board " + spec.run.board +
                     ": only stub, qemu and inproc boards run side by side (one physical board takes one run)");
  }
  // Everything a run would refuse is refused now, before the sweep row exists.
  run::RunSpec first = spec.run;
  first.source = source_with_seed(spec.run.source, spec.seed_first);
  run::validate(first);

  store::SweepMeta meta;
  meta.label = spec.run.label;
  meta.source = spec.run.source;
  meta.board = spec.run.board;
  meta.seed_first = spec.seed_first;
  meta.seed_last = spec.seed_last;
  meta.jobs = static_cast<int>(spec.jobs);
  SweepOutcome out;
  out.sweep_id = store.begin_sweep(meta);
  out.uuid = store.sweep_meta(out.sweep_id).value("uuid", "");

  const std::uint32_t count = spec.seed_last - spec.seed_first + 1;
  out.runs.resize(count);
  std::atomic<std::uint32_t> next{0};
  std::atomic<bool> stop{false};
  std::atomic<std::uint32_t> finished{0};
  std::mutex progress_mutex;
  const auto t0 = std::chrono::steady_clock::now();

  auto worker = [&] {
    for (;;) {
      const std::uint32_t k = next.fetch_add(1);
      if (k >= count || stop.load()) return;
      SeedRun& r = out.runs[k];
      r.seed = spec.seed_first + k;
      run::RunSpec rs = spec.run;
      rs.source = source_with_seed(spec.run.source, r.seed);
      if (rs.label.empty()) rs.label = fmt::format("sweep {} seed {}", out.sweep_id, r.seed);
      run::Recorder recorder(store);
      run::RunControl control;
      control.handle_signals = true;
      try {
        const session::RunOutcome o = run::run(rs, {&recorder}, &control);
        r.run_id = recorder.run_id();
        r.status = session::to_string(o.status);
        r.reason = o.reason;
        if (o.status == session::RunStatus::kAborted) stop = true;
      } catch (const std::exception& e) {
        r.run_id = recorder.run_id();
        r.status = "failed";
        r.reason = e.what();
      }
      if (r.run_id != 0) store.add_sweep_run(out.sweep_id, r.seed, r.run_id);
      const std::uint32_t done = ++finished;
      if (progress) {
        std::lock_guard lk(progress_mutex);
        progress(fmt::format("sweep {}: seed {} run {} {}{} ({}/{})", out.sweep_id, r.seed, r.run_id, r.status,
                             r.reason.empty() ? "" : ": " + r.reason, done, count));
      }
    }
  };
  std::vector<std::thread> threads;
  const unsigned n = std::min<unsigned>(spec.jobs, count);
  for (unsigned i = 0; i < n; ++i) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  out.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<nlohmann::json> summaries;
  std::size_t completed = 0;
  for (const auto& r : out.runs) {
    if (r.status != "completed") continue;
    ++completed;
    summaries.push_back(store.run_meta(r.run_id)["summary"]);
  }
  out.summary = sweep_statistics(summaries);
  out.summary["completed"] = completed;
  out.summary["not_completed"] = count - completed;
  const bool aborted = stop.load();
  store.finish_sweep(out.sweep_id, aborted ? "aborted" : (completed == count ? "completed" : "failed"), out.elapsed_s,
                     out.summary);
  return out;
}

}  // namespace stereohil::sweep
