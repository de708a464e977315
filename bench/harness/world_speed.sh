#!/usr/bin/env bash
# Whole-command speed of the simulated world (issue 17): the wall time of the 15-approach gate
# flight through the in-process stub, and how `sweep --jobs 2` scales over `--jobs 1`.
# Usage: bench/harness/world_speed.sh [BUILD_DIR] [ROUNDS] [SEEDS]
# (defaults build/release, 5 rounds, seeds 1..8; build first: cmake --build build/release --target stereohil;
# needs Node.js, which the test suite uses too).
# Each round runs the commands back to back, so the ratio of a round is measured under one
# machine state; the medians over rounds are what to quote.
set -euo pipefail
cd "$(dirname "$0")/../.."
build="${1:-build/release}"
rounds="${2:-5}"
seeds="${3:-1..8}"
S="$build/harness/cli/stereohil"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export STEREOHIL_DB="$work/runs.db"

now() { date +%s.%N; }
elapsed() { local t0; t0=$(now); "$@" > /dev/null 2>&1; awk -v a="$t0" -v b="$(now)" 'BEGIN { printf "%.3f", b - a }'; }
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

flight="$(mktemp -p "$work")"; j1="$(mktemp -p "$work")"; j2="$(mktemp -p "$work")"; ratio="$(mktemp -p "$work")"
# The gate flight's frames and passages, once, so that the timing is of the flight it claims.
"$S" run --board inproc --source closed-loop:gate --rate max --json |
  node -e 'let s = ""; process.stdin.on("data", d => s += d).on("end", () => { const j = JSON.parse(s), m = j.mission;
    console.log(`gate flight: ${j.frames_sent} frames, ${m.attempts} approaches, ${m.passages} passages`); })'
for r in $(seq "$rounds"); do
  elapsed "$S" run --board inproc --source closed-loop:gate --rate max >> "$flight"; echo >> "$flight"
  a=$(elapsed "$S" sweep --source closed-loop:gate --seeds "$seeds" --jobs 1 --board inproc)
  b=$(elapsed "$S" sweep --source closed-loop:gate --seeds "$seeds" --jobs 2 --board inproc)
  echo "$a" >> "$j1"; echo "$b" >> "$j2"
  awk -v a="$a" -v b="$b" 'BEGIN { printf "%.3f\n", a / b }' >> "$ratio"
  echo "round $r: flight $(tail -1 "$flight") s, sweep --jobs 1 $a s, --jobs 2 $b s" >&2
done
echo "gate flight wall       median $(median < "$flight") s  (min $(sort -g "$flight" | head -1), max $(sort -g "$flight" | tail -1); goal <= 3 s)"
echo "sweep $seeds --jobs 1  median $(median < "$j1") s"
echo "sweep $seeds --jobs 2  median $(median < "$j2") s"
echo "jobs 1 / jobs 2        median $(median < "$ratio")  (min $(sort -g "$ratio" | head -1), max $(sort -g "$ratio" | tail -1); goal >= 1.8, $(nproc) cores)"
