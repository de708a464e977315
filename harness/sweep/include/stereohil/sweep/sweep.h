// `stereohil sweep`: one rendered source over a range of seeds, a run per seed, as many at once
// as --jobs allows (each on its own thread, io_context and board: stub processes, emulators or
// in-process boards), every run stored with the sweep's id. A mission's outcome for one seed is
// one draw from a distribution; the sweep reports the distribution: for every mission and
// accuracy figure the mean, the standard deviation and the 95 % confidence interval of the mean.
#pragma once
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "stereohil/run/run.h"
#include "stereohil/store/store.h"

namespace stereohil::sweep {

// A sweep that cannot run (seed range, jobs, a source without seeds): exit 2.
struct SweepError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct SweepSpec {
  run::RunSpec run;  // run.source without a seed
  std::uint32_t seed_first = 1, seed_last = 1;
  unsigned jobs = 1;
};

struct SeedRun {
  std::uint32_t seed = 0;
  std::int64_t run_id = 0;  // 0 when the run never started
  std::string status;       // completed | aborted | failed
  std::string reason;
};

struct SweepOutcome {
  std::int64_t sweep_id = 0;
  std::string uuid;
  std::vector<SeedRun> runs;  // by seed
  nlohmann::json summary;     // sweep_statistics()
  double elapsed_s = 0;
  bool all_completed() const;
};

// "A..B" (A <= B, at most 100,000 seeds) or a single "N".
std::pair<std::uint32_t, std::uint32_t> parse_seeds(const std::string& text);

// The source spec with ",seed=N"; SweepError if it is not a rendered source or already has one.
std::string source_with_seed(const std::string& source, std::uint32_t seed);

// Validates everything before the first run (SweepError, run::RunError), then runs every seed and
// stores the sweep. `progress` hears one line per finished run (from the worker threads, one at
// a time). Ctrl-C ends the runs in flight as aborted and starts no more.
SweepOutcome run_sweep(const SweepSpec& spec, store::Store& store,
                       const std::function<void(const std::string&)>& progress = {});

// The statistics of the completed runs' summaries: every numeric figure under "mission" and
// "door_detection" (the seed itself excepted) and a few run figures, each with n, mean, sd,
// ci95_lo, ci95_hi (Student t), min and max; and "ends": how the attempts ended (every entry of
// mission.attempt_log), one row per (reason, object_kind, board_state) with its count, the most
// frequent first (ties in that key's order).
nlohmann::json sweep_statistics(const std::vector<nlohmann::json>& summaries);

}  // namespace stereohil::sweep
