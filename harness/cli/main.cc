// stereohil: the bench and CI tool for the DelFly Explorer stereo board (see README.md).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "cli.h"
#include "import_command.h"
#include "stereohil/serve/serve.h"
#include "stereohil/store/store.h"

constexpr const char* PROGRAM_NAME = "stereohil";

int main(int argc, char** argv) {
  using namespace stereohil::cli;
  CLI::App app{"stereohil: stream stereo frame pairs to a board (or its firmware stub), time them "
               "against 26 Hz, and keep every run in SQLite"};
  app.require_subcommand(1);
  // --db is accepted before or after the subcommand.
  app.fallthrough();
  app.set_version_flag("--version", std::string(STEREOHIL_VERSION) + " (" + STEREOHIL_GIT_SHA + ")");
  std::string db;
  if (const char* env = std::getenv("STEREOHIL_DB"); env != nullptr && *env != '\0') db = env;
  if (db.empty()) db = "runs.db";
  app.add_option("--db", db, "runs database (default ./runs.db, or $STEREOHIL_DB)")->capture_default_str();

  RunArgs run;
  auto* run_cmd = app.add_subcommand("run", "stream a source to a board and store the run");
  run.command_line = shell_command_line(argc, argv);
  run_cmd->add_option("--board", run.spec.board, "stub | qemu[:ELF] | serial:PATH[@BAUD] | usb[:SERIAL] | tcp:HOST:PORT | inproc")
      ->capture_default_str();
  run_cmd->add_option("--source", run.spec.source,
                      "recording:DIR | folder:DIR | legacy:FILE | synthetic:SCENE[,seed=N][,camera=ideal|board] | closed-loop:SCENARIO[,seed=N][,camera=ideal|board]")->required();
  run_cmd->add_option("--frames", run.spec.frames, "frames to send (default: one pass; more loops the source)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000000}));
  run_cmd->add_option("--rate", run.spec.rate, "26 | HZ | max | lockstep")->capture_default_str();
  run_cmd->add_option("--config", run.spec.config_file, "algorithm parameters, JSON (defaults: the paper's)");
  run_cmd->add_option("--label", run.spec.label, "free text stored with the run");
  run_cmd->add_option("--cpi", run.spec.cpi,
                      "cycles per instruction for judging emulator instruction counts against the cycle budget")
      ->check(CLI::Range(0.5, 10.0))
      ->capture_default_str();
  run_cmd->add_option("--reconnect-timeout", run.spec.reconnect_timeout_s,
                      "serial/usb boards: wait up to S seconds for a board that went away mid-run, then resume")
      ->check(CLI::Range(0.0, 86400.0));
  run_cmd->add_option("--board-timeout", run.spec.board_timeout_s,
                      "fail the run when no result came for this many seconds while frames were out "
                      "(never less than the per-frame result timeout)")
      ->capture_default_str();
  run_cmd->add_option("--max-loss", run.spec.max_loss_pct,
                      "fail the run (exit 1) when more than this percentage of the frames sent got no result")
      ->capture_default_str();
  run_cmd->add_option("--link-faults", run.spec.link_faults,
                      "damage the link on purpose: flip=BER,drop=P,garbage=P,stall=P,stall_ms=MS,seed=N,"
                      "dir=both|to-board|from-board");
  run_cmd->add_option("--link-model", run.spec.link_model,
                      "link an emulator's deadline is judged with: usb | uart:BAUD | semihosting | none "
                      "(default: the run's own link)");
  run_cmd->add_option("--expect", run.expect, "a check on the run's figures, e.g. 'deadline_misses==0' (repeatable)");
  run_cmd->add_option("--limits", run.limits_file, "limits file: its `expect` lines judge the run");
  run_cmd->add_flag("--json", run.json, "print one JSON object on stdout");
  run_cmd->add_option("--server", run.server, "submit to a daemon (http://HOST:PORT or unix:PATH) and follow it live");
  run_cmd->add_option("--token-file", run.token_file, "the daemon's bearer token (or $STEREOHIL_TOKEN_FILE)");
  run_cmd->add_option("--db", db, "runs database");

  stereohil::serve::ServeOptions serve;
  auto* serve_cmd = app.add_subcommand("serve", "the bench daemon: owns the boards, queues runs, streams them live");
  serve_cmd->add_option("--listen", serve.listen, "HOST:PORT (loopback unless --token-file)")->capture_default_str();
  serve_cmd->add_option("--socket", serve.socket_path, "listen on a Unix socket instead");
  serve_cmd->add_option("--boards", serve.boards_file, "JSON file naming the boards (default: one stub)");
  serve_cmd->add_option("--token-file", serve.token_file, "bearer token required on every request");
  serve_cmd->add_option("--web-root", serve.web_root, "the dashboard's files (default: this build's)");
  serve_cmd->add_option("--db", db, "runs database");

  RunsArgs runs;
  auto* runs_cmd = app.add_subcommand("runs", "list runs (newest last); `runs delete RUN`, `runs prune --older-than AGE`");
  runs_cmd->add_option("--label", runs.label, "only runs whose label contains this text");
  runs_cmd->add_option("--source", runs.source, "only runs whose source spec contains this text");
  runs_cmd->add_option("--status", runs.status, "only runs with this status: running | completed | aborted | failed");
  runs_cmd->add_option("--since", runs.since, "only runs started since: an age (2h, 7d) or a UTC time (2025-03-01T12:00Z)");
  runs_cmd->add_option("--limit", runs.limit, "only the newest N")->check(CLI::Range(std::size_t{1}, std::size_t{1000000}));
  runs_cmd->add_flag("--json", runs.json, "JSON output");
  runs_cmd->add_option("--db", db, "runs database");
  std::string delete_ref, prune_age;
  bool delete_json = false, prune_json = false, prune_dry = false;
  auto* delete_cmd = runs_cmd->add_subcommand("delete", "delete one finished run and all its rows");
  delete_cmd->add_option("RUN", delete_ref, "run id, 'last', or uuid prefix")->required();
  delete_cmd->add_flag("--json", delete_json, "JSON output");
  delete_cmd->add_option("--db", db, "runs database");
  auto* prune_cmd = runs_cmd->add_subcommand("prune", "delete every finished run started longer ago than AGE");
  prune_cmd->add_option("--older-than", prune_age, "an age: 90s, 30m, 12h, 7d, 2w")->required();
  prune_cmd->add_flag("--dry-run", prune_dry, "list what would be deleted, delete nothing");
  prune_cmd->add_flag("--json", prune_json, "JSON output");
  prune_cmd->add_option("--db", db, "runs database");

  bool boards_json = false;
  auto* boards_cmd = app.add_subcommand("boards", "attached boards (USB by VID/PID/serial, serial by /dev/serial/by-id) and "
                                                  "the identity each reports in a handshake");
  boards_cmd->add_flag("--json", boards_json, "JSON output");

  std::string show_ref;
  bool show_json = false;
  auto* show_cmd = app.add_subcommand(
      "show", "one run (or sweep:ID): provenance, link model, timing, memory per region, detections and accuracy, "
              "mission, checks");
  show_cmd->add_option("RUN", show_ref, "run id, 'last', uuid prefix, or sweep:ID")->required();
  show_cmd->add_flag("--json", show_json, "JSON output");
  show_cmd->add_option("--db", db, "runs database");

  PlotArgs plot;
  auto* plot_cmd = app.add_subcommand("plot", "a figure of a run, drawn by gnuplot: trajectory, telemetry or timing");
  plot_cmd->add_option("RUN", plot.run, "run id, 'last', or uuid prefix")->required();
  plot_cmd->add_option("-o,--out", plot.out, "figure to write: FILE.png or FILE.svg")->required();
  plot_cmd->add_option("--kind", plot.kind,
                       "trajectory | telemetry | timing (default: trajectory for closed-loop runs, else telemetry)");
  plot_cmd->add_option("--data", plot.data, "keep the figure's CSV tables and gnuplot script in this folder");
  plot_cmd->add_flag("--json", plot.json, "JSON output");
  plot_cmd->add_option("--db", db, "runs database");

  OverlayArgs overlay_args;
  auto* overlay_cmd = app.add_subcommand(
      "overlay", "frames of a run with the gates, the door, the droplet's obstacle pixels and the disparity map");
  overlay_cmd->add_option("RUN", overlay_args.run, "run id, 'last', or uuid prefix")->required();
  overlay_cmd->add_option("-o,--out", overlay_args.out, "folder to write frame_NNNNNN.png into")->required();
  overlay_cmd->add_option("--frames", overlay_args.frames, "A..B, A.. or N: frame numbers, inclusive (default: all)");
  overlay_cmd->add_flag("--json", overlay_args.json, "JSON output");
  overlay_cmd->add_option("--db", db, "runs database");

  ExportArgs export_args;
  auto* export_cmd = app.add_subcommand("export", "a run's data as CSV files, one JSON file or an MCAP file (Foxglove)");
  export_cmd->add_option("RUN", export_args.run, "run id, 'last', or uuid prefix")->required();
  export_cmd->add_option("--format", export_args.format, "csv | json | mcap")->required();
  export_cmd->add_option("-o,--out", export_args.out,
                         "where to write (csv: a folder; default run-ID-csv/, run-ID.json, run-ID.mcap)");
  bool no_images = false;
  export_cmd->add_flag("--no-images", no_images, "mcap: leave the camera images out (no need for the source)");
  export_cmd->add_flag("--json", export_args.json, "JSON output");
  export_cmd->add_option("--db", db, "runs database");

  RecordArgs record;
  auto* record_cmd = app.add_subcommand("record", "write any source as a recording, with its ground truth");
  record_cmd->add_option("SOURCE", record.source,
                         "recording:DIR | folder:DIR | legacy:FILE | synthetic:SCENE[,seed=N][,camera=ideal|board] | closed-loop:SCENARIO[,seed=N][,camera=ideal|board]")->required();
  record_cmd->add_option("-o,--out", record.out, "directory to create (must not exist or be empty)")->required();
  record_cmd->add_option("--frames", record.frames, "at most this many frames")
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000000}));
  record_cmd->add_option("--stride", record.stride, "keep every N-th frame (not for closed-loop sources)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{10000}));
  record_cmd->add_flag("--json", record.json, "JSON output");

  CompareArgs cmp;
  auto* compare_cmd = app.add_subcommand("compare", "is RUN worse than BASE? exit 1 on a regression (runs or sweeps)");
  compare_cmd->add_option("BASE", cmp.base, "run id, 'last', uuid prefix, sweep:ID or baseline:NAME")->required();
  compare_cmd->add_option("RUN", cmp.run, "run id, 'last', uuid prefix, sweep:ID or baseline:NAME")->required();
  compare_cmd->add_option("--limits", cmp.limits_file, "limits file (README: Gating a firmware change)");
  compare_cmd->add_option("--limit", cmp.limits, "NAME=VALUE, e.g. latency.p99=+5% (repeatable, after --limits)");
  compare_cmd->add_flag("--json", cmp.json, "JSON output");
  compare_cmd->add_option("--junit", cmp.junit, "write JUnit XML, one testcase per check");
  compare_cmd->add_option("--db", db, "runs database");

  std::string baseline_name, baseline_ref;
  bool baseline_json = false;
  auto* baseline_cmd = app.add_subcommand("baseline", "named baselines: BASE may be baseline:NAME");
  baseline_cmd->require_subcommand(1);
  auto* baseline_set = baseline_cmd->add_subcommand("set", "name a run or a sweep");
  baseline_set->add_option("NAME", baseline_name, "baseline name")->required();
  baseline_set->add_option("RUN", baseline_ref, "run id, 'last', uuid prefix or sweep:ID")->required();
  baseline_set->add_option("--db", db, "runs database");
  auto* baseline_list = baseline_cmd->add_subcommand("list", "list the baselines");
  baseline_list->add_flag("--json", baseline_json, "JSON output");
  baseline_list->add_option("--db", db, "runs database");

  std::string merge_from;
  bool merge_json = false;
  auto* db_cmd = app.add_subcommand("db", "the runs database itself");
  db_cmd->require_subcommand(1);
  auto* merge_cmd = db_cmd->add_subcommand("merge", "import the runs of another runs database by uuid (idempotent)");
  merge_cmd->add_option("OTHER", merge_from, "the other runs database")->required();
  merge_cmd->add_flag("--json", merge_json, "JSON output");
  merge_cmd->add_option("--db", db, "runs database (the one merged into)");

  SweepArgs sw;
  auto* sweep_cmd = app.add_subcommand("sweep", "one rendered source over many seeds: runs side by side, statistics");
  sweep_cmd->add_option("--source", sw.spec.source, "synthetic:SCENE | closed-loop:SCENARIO (without seed=)")->required();
  sweep_cmd->add_option("--seeds", sw.seeds, "A..B, e.g. 1..50")->required();
  sweep_cmd->add_option("--jobs", sw.jobs, "runs at once (stub, qemu and inproc boards)")->capture_default_str();
  sweep_cmd->add_option("--board", sw.spec.board, "stub | qemu[:ELF] | inproc | serial:PATH[@BAUD] | tcp:HOST:PORT")
      ->capture_default_str();
  sweep_cmd->add_option("--frames", sw.spec.frames, "frames per run (default: one pass, the whole mission)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000000}));
  sweep_cmd->add_option("--rate", sw.spec.rate, "26 | HZ | max | lockstep")->capture_default_str();
  sweep_cmd->add_option("--config", sw.spec.config_file, "algorithm parameters, JSON");
  sweep_cmd->add_option("--label", sw.spec.label, "free text stored with the sweep");
  sweep_cmd->add_option("--cpi", sw.spec.cpi, "cycles per instruction for emulator instruction counts")
      ->check(CLI::Range(0.5, 10.0))
      ->capture_default_str();
  sweep_cmd->add_option("--link-model", sw.spec.link_model, "usb | uart:BAUD | semihosting | none");
  sweep_cmd->add_flag("--json", sw.json, "JSON output");
  sweep_cmd->add_option("--db", db, "runs database");

  auto* vision = app.add_subcommand("vision", "run the firmware core in-process on PNG files");
  vision->require_subcommand(1);
  VisionArgs va;
  vision->add_option("--config", va.config, "algorithm parameters, JSON (defaults: the paper's)");
  auto* stereo_cmd = vision->add_subcommand("stereo", "sparse SAD stereo on a rectified pair");
  stereo_cmd->add_option("LEFT", va.left, "left image (128x96 8-bit gray PNG)")->required();
  stereo_cmd->add_option("RIGHT", va.right, "right image")->required();
  stereo_cmd->add_option("--out", va.out, "write the disparity map as uint16 PNG (value/256 = px, 0 = none)");
  stereo_cmd->add_option("--preview", va.preview, "write the disparity map colour-mapped, with a scale bar (PNG)");
  stereo_cmd->add_option("--config", va.config, "algorithm parameters, JSON (defaults: the paper's)");
  stereo_cmd->add_option("--truth", va.truth,
                         "disparity truth (16-bit PNG, value/256 = px, 0 = unknown): report density, bad-1px, "
                         "bad-2px and MAE");
  stereo_cmd->add_flag("--json", va.json, "JSON output");
  auto* gates_cmd = vision->add_subcommand("gates", "snake-gate detection and the door filters");
  gates_cmd->add_option("IMAGE", va.image, "image (128x96 8-bit gray PNG)")->required();
  gates_cmd->add_option("--overlay", va.overlay, "write the image with the gates drawn");
  gates_cmd->add_option("--config", va.config, "algorithm parameters, JSON (defaults: the paper's)");
  gates_cmd->add_flag("--json", va.json, "JSON output");
  DoorsetArgs da;
  auto* doorset_cmd = vision->add_subcommand(
      "doorset", "the door detector on the generated hard door set: recall, false doors, centre error per condition");
  doorset_cmd->add_option("--seed", da.seed, "set seed")->capture_default_str();
  doorset_cmd->add_option("--per-condition", da.per_condition, "images per condition (combined: 3x)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  doorset_cmd->add_option("--config", da.config, "algorithm parameters, JSON (defaults: the paper's)");
  doorset_cmd->add_option("--out", da.out, "write the images, labels and detections (labels.json) to DIR");
  doorset_cmd->add_flag("--json", da.json, "JSON output");

  auto* world_cmd = app.add_subcommand("world", "scene files (scenes/README.md)");
  world_cmd->require_subcommand(1);
  std::string world_what;
  auto* world_dump = world_cmd->add_subcommand("dump", "print the scene file of a scene: NAME[,seed=N] (e.g. building,seed=3)");
  world_dump->add_option("SCENE", world_what, "a shipped scene, building, or FILE.json; optional ,seed=N")->required();
  ImportCommand import_cmd(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // One line, like every other bad input. A first word that is no subcommand is named as such
    // (CLI11 would call it an unexpected argument).
    if (argc > 1 && argv[1][0] != '-') {
      const std::string word = argv[1];
      bool known = false;
      std::string names;
      for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
        known = known || sub->get_name() == word;
        names += (names.empty() ? "" : ", ") + sub->get_name();
      }
      if (!known) {
        std::fprintf(stderr, "%s: unknown subcommand '%s' (known: %s; see --help)\n", PROGRAM_NAME, word.c_str(),
                     names.c_str());
        return 2;
      }
    }
    std::fprintf(stderr, "%s: %s (see --help)\n", PROGRAM_NAME, e.what());
    return 2;
  }
  try {
    if (*run_cmd) {
      run.db = db;
      return run_command(run);
    }
    if (*serve_cmd) {
      serve.db = db;
      return stereohil::serve::serve(serve);
    }
    if (*delete_cmd) return runs_delete_command(db, delete_ref, delete_json);
    if (*prune_cmd) return runs_prune_command(db, prune_age, prune_dry, prune_json);
    if (*runs_cmd) return runs_command(db, runs);
    if (*plot_cmd) return plot_command(db, plot);
    if (*overlay_cmd) return overlay_command(db, overlay_args);
    if (*export_cmd) {
      export_args.images = !no_images;
      return export_command(db, export_args);
    }
    if (*boards_cmd) return boards_command(boards_json);
    if (*record_cmd) return record_command(record);
    if (*show_cmd) return show_command(db, show_ref, show_json);
    if (*compare_cmd) return compare_command(db, cmp);
    if (*baseline_set) return baseline_set_command(db, baseline_name, baseline_ref);
    if (*baseline_list) return baseline_list_command(db, baseline_json);
    if (*merge_cmd) return db_merge_command(db, merge_from, merge_json);
    if (*sweep_cmd) return sweep_command(db, sw);
    if (import_cmd.chosen()) return import_cmd.run();
    if (*stereo_cmd) return vision_stereo_command(va);
    if (*gates_cmd) return vision_gates_command(va);
    if (*doorset_cmd) return vision_doorset_command(da);
    if (*world_dump) return world_dump_command(world_what);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "stereohil: %s\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "stereohil: %s\n", e.what());
    return 2;
  } catch (const stereohil::serve::ServeError& e) {
    std::fprintf(stderr, "stereohil serve: %s\n", e.what());
    return 2;
  } catch (const stereohil::store::StoreError& e) {
    std::fprintf(stderr, "stereohil: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stereohil: internal error: %s\n", e.what());
    return 1;
  }
  return 2;
}
