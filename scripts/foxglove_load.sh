#!/usr/bin/env bash
# What a live Foxglove client costs the loop: the default scenario twice with the live
# view on (`--foxglove`), without a client and with one that subscribes to every channel
# and reads everything (examples/foxglove_client.rs, as the Foxglove app does), side by
# side: ticks, deadline misses, the controller's wake-up latency, round trip, command
# delivery, the monitor's missed samples, and what the client received.
#
#   scripts/foxglove_load.sh                      # 60 s each, release build
#   FOX_SECONDS=20 scripts/foxglove_load.sh
#
# Environment: RTBOT_BIN (default target/release/rtbot, built when missing), FOX_OUT
# (default runs/<timestamp>-foxglove; holds no-client/ and client/), FOX_PORT (8765).
# Needs jq.
set -euo pipefail
cd "$(dirname "$0")/.."
D=${FOX_SECONDS:-60}
OUT=${FOX_OUT:-runs/$(date +%Y%m%d-%H%M%S)-foxglove}
BIN=${RTBOT_BIN:-target/release/rtbot}
PORT=${FOX_PORT:-8765}
command -v jq >/dev/null || { echo "foxglove_load: jq is not installed" >&2; exit 1; }
[[ -x $BIN ]] || cargo build --release
cargo build --release --example foxglove_client
CLIENT=target/release/examples/foxglove_client
[[ -e $OUT ]] && { echo "foxglove_load: $OUT exists; never overwriting a run" >&2; exit 1; }
mkdir -p "$OUT"

run() { # name
  set +e
  "$BIN" run --duration "$D" --view none --no-figures --foxglove "127.0.0.1:$PORT" --out "$OUT/$1" > "$OUT/$1.log" 2>&1
  echo "foxglove_load: $1 run exit $?"
  set -e
}

run no-client
"$CLIENT" "127.0.0.1:$PORT" "$D" > "$OUT/client.log" 2>&1 &
CL=$!
run client
wait $CL || true

row() { # label jq-expression
  printf "| %s | %s | %s |\n" "$1" \
    "$(jq -r "$2" "$OUT/no-client/report.json" 2>/dev/null || echo -)" \
    "$(jq -r "$2" "$OUT/client/report.json" 2>/dev/null || echo -)"
}
us() { echo "(.latency.$1.$2 / 1000 | . * 10 | round / 10)"; }
{
  echo "| $D s at 1 kHz, --foxglove | no client | a client on every channel |"
  echo "|---|---:|---:|"
  row ticks .ticks
  row "deadline misses" .deadline_misses
  row "miss fraction (%)" '(.deadline_misses / .ticks * 100 * 1000 | round / 1000)'
  row verdict .verdict
  for m in wake round_trip command_delivery; do
    for p in p50_ns p99_ns p999_ns max_ns; do
      row "$m ${p%_ns} (us)" "$(us $m $p)"
    done
  done
  row "monitor missed samples" .safety.monitor_missed
  echo
  echo "Client: $(head -1 "$OUT/client.log")"
} | tee "$OUT/summary.md"
