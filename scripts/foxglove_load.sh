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

. scripts/report_table.sh
{
  echo "| $D s at 1 kHz, --foxglove | no client | a client on every channel |"
  echo "|---|---:|---:|"
  report_rows "$OUT/no-client/report.json" "$OUT/client/report.json"
  echo
  echo "Client: $(head -1 "$OUT/client.log")"
} | tee "$OUT/summary.md"
