#!/usr/bin/env bash
# The whole test suite: set up, build under ASan+UBSan, run every test, then fuzz the decoder.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each step's elapsed time, so a slow CI run says where its minutes went.
started=$SECONDS
step_done() { echo "test.sh: $1 done at +$((SECONDS - started)) s" >&2; }
bash scripts/setup.sh
step_done setup
bash scripts/build.sh asan
step_done "ASan build"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}:verify_asan_link_order=0"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
log="$(mktemp)"
trap 'rm -f "$log" "$log".*' EXIT
set +e
ctest --test-dir build/asan --output-on-failure -j 2 2>&1 | tee "$log"
ctest_rc=${PIPESTATUS[0]}
set -e
step_done ctest
if [ "$ctest_rc" -ne 0 ]; then
  exit "$ctest_rc"
fi

# The stream decoder's fuzz target, for a bounded time, built with clang + libFuzzer.
fuzz_seconds="${STEREOHIL_FUZZ_SECONDS:-30}"
CC=clang CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSTEREOHIL_FUZZ=ON -DSTEREOHIL_HOST=OFF -DSTEREOHIL_BENCH=OFF >/dev/null
cmake --build build/fuzz --target fuzz_stream_decoder -j 2 >/dev/null
# The seed corpus (the golden vectors) is written next to the binary by its post-build step;
# the fuzzer adds what it finds to a scratch copy, never to the tree.
corpus="$(mktemp -d)"
cp build/fuzz/tests/protocol/corpus/* "$corpus"/ 2>/dev/null || true
set +e
# -max_len=256: a few small frames (a small FRAME_PAIR among the seeds) or one full COBS block,
# at more than 50k executions per second; the full-size frame pair seed is cut to it.
build/fuzz/tests/protocol/fuzz_stream_decoder -max_total_time="$fuzz_seconds" -max_len=256 -print_final_stats=1 \
  "$corpus" 2>&1 | tail -n 15
fuzz_rc=${PIPESTATUS[0]}
set -e
rm -rf "$corpus"
step_done "stream decoder fuzzing"
if [ "$fuzz_rc" -ne 0 ]; then
  echo "test.sh: the stream decoder fuzzer found a failure" >&2
  exit "$fuzz_rc"
fi

# Every other parser of outside input (tests/fuzz), each for a bounded time on its seeds: recording
# manifests, --config files, legacy captures, PFM and calib.txt files, PNG files, the board endpoint
# fed host bytes.
each_seconds="${STEREOHIL_FUZZ_SECONDS_EACH:-10}"
cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSTEREOHIL_FUZZ=ON -DSTEREOHIL_HOST=OFF -DSTEREOHIL_BENCH=OFF >/dev/null
fuzz_targets=(fuzz_manifest fuzz_params_json fuzz_legacy_capture fuzz_dataset_formats fuzz_png fuzz_board_endpoint)
cmake --build build/fuzz --target "${fuzz_targets[@]}" -j 2 >/dev/null
# One target on its seeds; its log in "$log.$target". Two run at a time, one per core, so each
# still gets a whole core for its seconds.
fuzz_one() {
  local target="$1" corpus name g
  corpus="$(mktemp -d)"
  name="${target#fuzz_}"
  cp tests/fuzz/corpus/"$name"/* "$corpus"/ 2>/dev/null || true
  case "$target" in
    fuzz_png) for d in recordings/*/; do
                # Three PNGs of each recording (no `| head`: under pipefail its SIGPIPE would end the script).
                mapfile -t pngs < <(find "$d" -name '*.png' | sort)
                for f in "${pngs[@]:0:3}"; do cp "$f" "$corpus/$(basename "$d")-$(basename "$f")"; done
              done ;;
    fuzz_board_endpoint)
      g=build/fuzz/tests/protocol/corpus
      cp "$g"/* "$corpus"/ 2>/dev/null || true
      # A whole host session: HELLO, CONFIGURE, a frame pair, the link counters.
      cat "$g"/hello.bin "$g"/configure.bin "$g"/frame_pair.bin "$g"/link_stats_request.bin > "$corpus"/session.bin 2>/dev/null || true ;;
  esac
  local rc=0
  "build/fuzz/tests/fuzz/$target" -max_total_time="$each_seconds" -print_final_stats=1 "$corpus" >"$log.$target" 2>&1 || rc=$?
  rm -rf "$corpus"
  return "$rc"
}
for ((i = 0; i < ${#fuzz_targets[@]}; i += 2)); do
  pair=("${fuzz_targets[@]:i:2}")
  pids=()
  for target in "${pair[@]}"; do
    fuzz_one "$target" &
    pids+=($!)
  done
  for j in "${!pair[@]}"; do
    target="${pair[$j]}"
    fuzz_rc=0
    wait "${pids[$j]}" || fuzz_rc=$?
    if [ "$fuzz_rc" -ne 0 ]; then
      wait  # the other of the pair, so nothing outlives the script
      tail -n 60 "$log.$target"
      echo "test.sh: $target found a failure (the input is in crash-* in $(pwd))" >&2
      exit "$fuzz_rc"
    fi
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$log.$target" | sed "s/^/$target: /"
  done
done

step_done "parser fuzzing"
# ctest's verdict again, last, so it is the closing line of the run.
grep -E "tests passed|tests failed" "$log" | tail -n 1
