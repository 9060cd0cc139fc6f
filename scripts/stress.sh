#!/usr/bin/env bash
# The default scenario with and without a CPU hog on every core (stress-ng at normal
# priority), side by side: ticks, deadline misses, overruns, the controller's wake-up
# latency, round trip and command delivery percentiles, and the monitor's missed samples.
#
#   scripts/stress.sh                      # 60 s each, release build
#   STRESS_SECONDS=20 scripts/stress.sh
#
# Environment: RTBOT_BIN (default target/release/rtbot, built when missing),
# STRESS_OUT (default runs/<timestamp>-stress; holds baseline/ and hog/),
# STRESS_NO_RT=1 (pass --no-rt: then the hog competes with the loop on equal terms).
# Needs stress-ng (Debian: apt-get install stress-ng) and jq.
set -euo pipefail
cd "$(dirname "$0")/.."
D=${STRESS_SECONDS:-60}
OUT=${STRESS_OUT:-runs/$(date +%Y%m%d-%H%M%S)-stress}
BIN=${RTBOT_BIN:-target/release/rtbot}
command -v stress-ng >/dev/null || { echo "stress: stress-ng is not installed (apt-get install stress-ng)" >&2; exit 1; }
command -v jq >/dev/null || { echo "stress: jq is not installed" >&2; exit 1; }
[[ -x $BIN ]] || cargo build --release
[[ -e $OUT ]] && { echo "stress: $OUT exists; never overwriting a run" >&2; exit 1; }
mkdir -p "$OUT"
RT=()
[[ ${STRESS_NO_RT:-0} == 1 ]] && RT=(--no-rt)
CORES=$(nproc)

run() { # name
  set +e
  "$BIN" run --duration "$D" --view none --no-figures --out "$OUT/$1" "${RT[@]}" > "$OUT/$1.log" 2>&1
  echo "stress: $1 run exit $?"
  set -e
}

run baseline
stress-ng --cpu "$CORES" --cpu-method all --timeout "$((D + 30))s" --metrics-brief > "$OUT/stress-ng.log" 2>&1 &
HOG=$!
sleep 2
run hog
kill $HOG 2>/dev/null || true
wait $HOG 2>/dev/null || true

. scripts/report_table.sh
A=$OUT/baseline/report.json B=$OUT/hog/report.json
{
  echo "| $D s at 1 kHz | without hog | with stress-ng --cpu $CORES |"
  echo "|---|---:|---:|"
  report_rows "$A" "$B"
  report_row "controller policy / priority" '"\(.machine.controller.policy) / \(.machine.controller.priority)"' "$A" "$B"
} | tee "$OUT/side-by-side.md"
