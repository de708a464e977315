// Shared pieces of the stereohil subcommands.
#pragma once
#include <cstddef>
#include <stdexcept>
#include <string>
#include <cstdint>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "stereohil/core/params.h"
#include "stereohil/report/report.h"
#include "stereohil/run/run.h"
#include "stereohil/session/records.h"

namespace cv {
class Mat;
}
namespace stereohil::store {
class Store;
}

#ifndef STEREOHIL_VERSION
#define STEREOHIL_VERSION "0.0.0"
#endif
#ifndef STEREOHIL_GIT_SHA
#define STEREOHIL_GIT_SHA "unknown"
#endif

namespace stereohil::cli {

// Bad flags or flag values: exit 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// Bad input files, unreachable boards: exit 2, one line naming the file or device.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct RunArgs {
  run::RunSpec spec;
  bool json = false;
  std::string db;
  std::string server;      // --server URL: submit to a daemon and follow it (remote_run.cc)
  std::string token_file;  // its bearer token
  std::string command_line;         // stored with the run's provenance
  std::vector<std::string> expect;  // --expect, in order
  std::string limits_file;          // --limits: its `expect` lines
};

struct CompareArgs {
  std::string base, run;
  std::string limits_file;
  std::vector<std::string> limits;  // --limit NAME=VALUE
  bool json = false;
  std::string junit;
};

struct SweepArgs {
  run::RunSpec spec;
  std::string seeds;
  unsigned jobs = 1;
  bool json = false;
};

// What `run` prints, locally or from a daemon: the line before the run, and after it the stored
// report on stdout (text or --json), the abort/failure line, and the exit status.
std::string announce_line(long long run_id, const session::RunInfo& info);
// Prints a stored run as `run` does and gives its exit code: 1 for failed checks or a failed run, 2 for a
// parameter the board refused (naming config_file), 130 when aborted.
int report_run(const report::RunReport& stored, session::RunStatus status, const std::string& reason, bool json,
               const std::string& config_file = "");
int remote_run_command(const RunArgs& args);

struct RecordArgs {
  std::string source;
  std::string out;
  std::size_t frames = 0;
  std::size_t stride = 1;  // every stride-th frame of a stored or scripted source
  bool json = false;
};

// An output file the command writes as PNG: a name that says otherwise is refused before any
// work (InputError naming the option and the file); write_png names them when writing fails.
void check_png_name(const std::string& path, const char* option);
void write_png(const std::string& path, const cv::Mat& image, const char* option);

struct RunsArgs {
  std::string label, source, status, since;
  std::size_t limit = 0;
  bool json = false;
};

struct PlotArgs {
  std::string run, out, kind, data;
  bool json = false;
};

struct OverlayArgs {
  std::string run, out, frames;
  bool json = false;
};

struct ExportArgs {
  std::string run, format, out;
  bool images = true;
  bool json = false;
};

struct VisionArgs {
  std::string left, right, image;  // stereo: LEFT RIGHT; gates: IMAGE
  std::string out, preview, overlay, config;
  std::string truth;  // stereo: disparity truth, 16-bit gray PNG, value / 256 = px, 0 = unknown
  bool json = false;
};

// The vision commands' shared pieces (vision_command.cc): a gate as JSON (the `vision gates`
// keys), and --config FILE (or the defaults) checked by the core's own validation.
nlohmann::json gate_json(const proto::Gate& g);
core::Params load_params(const std::string& config);

struct DoorsetArgs {
  std::uint32_t seed = 1;
  int per_condition = 12;
  std::string config, out;
  bool json = false;
};
int vision_doorset_command(const DoorsetArgs& a);

int run_command(const RunArgs& args);
int record_command(const RecordArgs& args);
int world_dump_command(const std::string& what);
int plot_command(const std::string& db, const PlotArgs& args);
int overlay_command(const std::string& db, const OverlayArgs& args);
int export_command(const std::string& db, const ExportArgs& args);
int runs_command(const std::string& db, const RunsArgs& args);
int runs_delete_command(const std::string& db, const std::string& run, bool json);
int runs_prune_command(const std::string& db, const std::string& older_than, bool dry_run, bool json);
int boards_command(bool json);
int show_command(const std::string& db, const std::string& run, bool json);
int vision_stereo_command(const VisionArgs& args);
int vision_gates_command(const VisionArgs& args);
int compare_command(const std::string& db, const CompareArgs& args);
int baseline_set_command(const std::string& db, const std::string& name, const std::string& ref);
int baseline_list_command(const std::string& db, bool json);
int db_merge_command(const std::string& db, const std::string& other, bool json);
int sweep_command(const std::string& db, const SweepArgs& args);

// A run reference ("17", "last", a uuid prefix) to its id; InputError naming the database if none.
std::int64_t resolve_run(store::Store& db, const std::string& ref);
// "A..B", "A.." or "N" (frame_seq, inclusive) to a range; UsageError otherwise.
std::pair<std::int64_t, std::int64_t> parse_frame_range(const std::string& flag, const std::string& text);
// Ages ("30m", "7d") and times ("2025-03-01T12:00Z" or an age ago) in ns since the Unix epoch.
std::int64_t parse_age_ns(const std::string& flag, const std::string& text);
std::int64_t parse_time_ns(const std::string& flag, const std::string& text);
// The command line as a shell would need it typed (arguments with spaces or quotes quoted).
std::string shell_command_line(int argc, char** argv);

}  // namespace stereohil::cli
