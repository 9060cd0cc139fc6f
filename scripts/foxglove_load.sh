#!/usr/bin/env bash
# What a live Foxglove client costs the loop: the default scenario with the live view on
# (`--foxglove`), in rounds of two runs, one without a client and one with a client that
# subscribes to every channel and reads everything (examples/foxglove_client.rs, as the
# Foxglove app does), side by side: ticks, deadline misses, the controller's wake-up
# latency, round trip, command delivery, the monitor's missed samples, what the client
# received and what the monitor's relay dropped for it. Several rounds, interleaved, show
# the noise between runs of one kind beside the difference between the kinds.
#
#   scripts/foxglove_load.sh                          # 2 rounds of 60 s, release build
#   FOX_SECONDS=20 FOX_ROUNDS=3 scripts/foxglove_load.sh
#   FOX_CPUS=1,1 scripts/foxglove_load.sh             # the loop on core 1; the monitor
#                                                     # (pinned by the launcher to the
#                                                     # core left free) and the client on 0
#
# Environment: RTBOT_BIN (default target/release/rtbot, built when missing), FOX_OUT
# (default runs/<timestamp>-foxglove; holds r<k>-no-client/ and r<k>-client/), FOX_PORT
# (8765), FOX_ROUNDS (2), FOX_CPUS (the launcher's --cpus; default its own). Needs jq.
set -euo pipefail
cd "$(dirname "$0")/.."
D=${FOX_SECONDS:-60}
ROUNDS=${FOX_ROUNDS:-2}
OUT=${FOX_OUT:-runs/$(date +%Y%m%d-%H%M%S)-foxglove}
BIN=${RTBOT_BIN:-target/release/rtbot}
PORT=${FOX_PORT:-8765}
command -v jq >/dev/null || { echo "foxglove_load: jq is not installed" >&2; exit 1; }
[[ -x $BIN ]] || cargo build --release
cargo build --release --example foxglove_client
CLIENT=target/release/examples/foxglove_client
[[ -e $OUT ]] && { echo "foxglove_load: $OUT exists; never overwriting a run" >&2; exit 1; }
mkdir -p "$OUT"
CPU_ARGS=()
PIN_CLIENT=()
if [[ -n ${FOX_CPUS:-} ]]; then
  CPU_ARGS=(--cpus "$FOX_CPUS")
  # The client on the first core the loop leaves free (where the launcher pins the monitor).
  FREE=$(python3 -c "import os,sys; u={int(c) for c in sys.argv[1].split(',')}; print(next((k for k in range(os.cpu_count()) if k not in u), ''))" "$FOX_CPUS")
  [[ -n $FREE ]] && PIN_CLIENT=(taskset -c "$FREE")
fi

run() { # name
  set +e
  "$BIN" run --duration "$D" --view none --no-figures "${CPU_ARGS[@]}" --foxglove "127.0.0.1:$PORT" \
    --out "$OUT/$1" > "$OUT/$1.log" 2>&1
  echo "foxglove_load: $1 run exit $?"
  set -e
}

REPORTS=()
HEAD="| $D s at 1 kHz, --foxglove ${FOX_CPUS:+--cpus $FOX_CPUS} |"
for r in $(seq 1 "$ROUNDS"); do
  run "r$r-no-client"
  "${PIN_CLIENT[@]}" "$CLIENT" "127.0.0.1:$PORT" "$D" > "$OUT/r$r-client.client.log" 2>&1 &
  CL=$!
  run "r$r-client"
  wait $CL || true
  REPORTS+=("$OUT/r$r-no-client/report.json" "$OUT/r$r-client/report.json")
  HEAD+=" round $r: no client | round $r: client |"
done

. scripts/report_table.sh
{
  echo "$HEAD"
  echo "|---|$(printf -- '---:|%.0s' "${REPORTS[@]}")"
  report_rows "${REPORTS[@]}"
  echo
  for r in $(seq 1 "$ROUNDS"); do
    echo "Round $r client: $(head -1 "$OUT/r$r-client.client.log")"
    grep -h "monitor: live client" "$OUT/r$r-client/monitor.log" | sed "s/^/Round $r relay: /" || true
  done
} | tee "$OUT/summary.md"
