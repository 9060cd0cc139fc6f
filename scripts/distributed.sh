#!/usr/bin/env bash
# Issue 16's numbers, in one sitting, on two simulated hosts (network, mount and, for the
# hardware's host, time namespaces, joined by a veth pair; made here, removed at exit;
# needs root): the UDP ping-pong floor of the link, a hardware-clock run on one host and
# the same run with the hardware side on the other host over `rtbot bridge` (one Zenoh
# worker, the default, then --zenoh-runtimes), and a remote monitor on two robots at once.
#
#   scripts/distributed.sh                      # 60 s runs, release build
#   DIST_SECONDS=20 scripts/distributed.sh
#   DIST_MONITORS=0 scripts/distributed.sh     # without part 4 (for paired builds)
#
# Environment: RTBOT_BIN (default target/release/rtbot, built when missing),
# DIST_OUT (default runs/<timestamp>-distributed). Needs jq, unshare, nsenter, ip.
set -euo pipefail
cd "$(dirname "$0")/.."
D=${DIST_SECONDS:-60}
OUT=${DIST_OUT:-runs/$(date +%Y%m%d-%H%M%S)-distributed}
BIN=${RTBOT_BIN:-target/release/rtbot}
A=10.250.0.1
B=10.250.0.2
for t in jq unshare nsenter ip; do command -v $t >/dev/null || { echo "distributed: $t is missing" >&2; exit 1; }; done
[[ $(id -u) == 0 ]] || { echo "distributed: needs root (namespaces)" >&2; exit 1; }
[[ -x $BIN ]] || cargo build --release
[[ -e $OUT ]] && { echo "distributed: $OUT exists; never overwriting a run" >&2; exit 1; }
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
PIDS=()
HOLDERS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  sleep 1
  for p in "${PIDS[@]}" "${HOLDERS[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
}
trap cleanup EXIT

holder() { # name offset_s
  local off=()
  [[ $2 != 0 ]] && off=(--time --monotonic "$2" --boottime "$2")
  unshare --net --mount --propagation private --kill-child=SIGKILL "${off[@]}" --fork -- \
    sh -c 'mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp && ip link set lo up && echo $$ && exec sleep 100000' \
    > "$OUT/$1.pid" &
  HOLDERS+=($!)
  until [[ -s $OUT/$1.pid ]]; do sleep 0.05; done
  HOLDERS+=("$(cat "$OUT/$1.pid")")
}
holder a 0
holder b 100000
PA=$(cat "$OUT/a.pid")
PB=$(cat "$OUT/b.pid")
ip link add rtbdista type veth peer name rtbdistb
ip link set rtbdista netns "$PA"
ip link set rtbdistb netns "$PB"
REPO=$PWD
on() { local pid=$1; shift; exec nsenter -t "$pid" -n -m -T --wd="$REPO" -- "$@"; }
fg() { (on "$@"); }
fg "$PA" sh -c "ip addr add $A/24 dev rtbdista && ip link set rtbdista up"
fg "$PB" sh -c "ip addr add $B/24 dev rtbdistb && ip link set rtbdistb up"
"$BIN" bridge certs --out "$OUT/certs" "host-a=$A" "host-b=$B" > /dev/null
TLS=(--tls-dir "$OUT/certs")
bg() { # log cmd... (in the background, remembered for cleanup)
  local log=$1; shift
  "$@" > "$log" 2>&1 &
  PIDS+=($!)
}
wait_line() { # file text
  for _ in $(seq 200); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  echo "distributed: '$2' never appeared in $1" >&2; exit 1
}

echo "distributed: 1/4 UDP ping-pong floor across the veth (20000 pings at 1 kHz, 512 B)"
bg "$OUT/floor-serve.log" on "$PB" "$BIN" bridge floor --serve "$B:7500"
wait_line "$OUT/floor-serve.log" echoing
fg "$PA" "$BIN" bridge floor --to "$B:7500" --count 20000 > "$OUT/floor.json"

echo "distributed: 2/4 hardware clock, one host, ${D} s"
fg "$PA" "$BIN" run --clock hardware --duration "$D" --view none --no-figures --out "$OUT/local" > "$OUT/local.log" 2>&1 || true

echo "distributed: 3/4 hardware side on the other host (clock 100000 s ahead), ${D} s"
bg "$OUT/bridge-b.log" on "$PB" "$BIN" bridge --role hardware --hardware sim --prefix remote --listen "quic/$B:7447" \
  "${TLS[@]}" --name host-b --commanders host-a --run-dir "$OUT/remote-hw"
wait_line "$OUT/bridge-b.log" "bridge: prefix"
fg "$PA" "$BIN" run --duration "$D" --view none --no-figures --out "$OUT/remote" --prefix remote \
  --remote-hardware "quic/$B:7447" "${TLS[@]}" --name host-a > "$OUT/remote.log" 2>&1 || true
kill -INT "${PIDS[-1]}"; wait "${PIDS[-1]}" 2>/dev/null || true

echo "distributed: 3b/4 the same with both bridges on Zenoh's own runtimes (--zenoh-runtimes), ${D} s"
bg "$OUT/bridge-b1.log" on "$PB" "$BIN" bridge --role hardware --hardware sim --prefix remote1 --listen "quic/$B:7448" \
  "${TLS[@]}" --name host-b --commanders host-a --run-dir "$OUT/remote1-hw" --zenoh-runtimes
wait_line "$OUT/bridge-b1.log" "bridge: prefix"
fg "$PA" "$BIN" run --duration "$D" --view none --no-figures --out "$OUT/remote1" --prefix remote1 \
  --remote-hardware "quic/$B:7448" "${TLS[@]}" --name host-a --zenoh-runtimes > "$OUT/remote1.log" 2>&1 || true
kill -INT "${PIDS[-1]}"; wait "${PIDS[-1]}" 2>/dev/null || true

MON=${DIST_MONITORS:-1}
if [[ $MON == 1 ]]; then
  echo "distributed: 4/4 a remote monitor on two robots at once, ${D} s"
  for r in 1 2; do
    bg "$OUT/loop$r-bridge.log" on "$PA" "$BIN" bridge --prefix "robot$r" --listen "quic/$A:745$r" "${TLS[@]}" --name host-a
    wait_line "$OUT/loop$r-bridge.log" "bridge: prefix"
    bg "$OUT/mon$r.log" on "$PB" "$BIN" monitor --prefix "robot$r" --remote "quic/$A:745$r" "${TLS[@]}" --name host-b \
      --view none --run-dir "$OUT/mon$r" --duration $((D + 60))
    wait_line "$OUT/mon$r.log" "over Zenoh"
  done
  sleep 1
  for r in 1 2; do
    bg "$OUT/robot$r.log" on "$PA" "$BIN" run --prefix "robot$r" --duration "$D" --view none --no-figures --out "$OUT/robot$r" --cpus $((r - 1)),$((r - 1))
  done
  for r in 1 2; do wait "${PIDS[-$r]}" || true; done
  for _ in $(seq 100); do [[ -f $OUT/mon1/report.json && -f $OUT/mon2/report.json ]] && break; sleep 0.2; done
fi

us() { jq -r "$1 / 1000 | . * 10 | round / 10" "$2"; }
{
  echo "| what | p50 us | p99 us | p99.9 us | max us | other |"
  echo "|---|---:|---:|---:|---:|---|"
  f=$OUT/floor.json
  echo "| UDP ping-pong floor across the veth (512 B, 1 kHz) | $(us .p50_ns $f) | $(us .p99_ns $f) | $(us .p999_ns $f) | $(us .max_ns $f) | $(jq .lost $f) lost of $(jq .count $f) |"
  l=$OUT/local/report.json
  echo "| one host: state publish -> command publish (controller round trip) | $(us .latency.round_trip.p50_ns $l) | $(us .latency.round_trip.p99_ns $l) | $(us .latency.round_trip.p999_ns $l) | $(us .latency.round_trip.max_ns $l) | $(jq .ticks $l) ticks, $(jq .deadline_misses $l) misses, $(jq .safety.safe_stop_events $l) safe stops, verdict $(jq -r .verdict $l) |"
  r=$OUT/remote/report.json
  echo "| two hosts (one Zenoh worker, the default): state publish -> command at the hardware's bridge | $(us .network.hardware_round_trip.p50_ns $r) | $(us .network.hardware_round_trip.p99_ns $r) | $(us .network.hardware_round_trip.p999_ns $r) | $(us .network.hardware_round_trip.max_ns $r) | $(jq .ticks $r) ticks, $(jq .deadline_misses $r) misses, $(jq .safety.safe_stop_events $r) safe stops, $(jq .safety.rejected_commands $r) rejected commands, verdict $(jq -r .verdict $r) |"
  echo "| two hosts: the controller's machine, state arrival -> command departure | $(us .network.controller_turnaround.p50_ns $r) | $(us .network.controller_turnaround.p99_ns $r) | $(us .network.controller_turnaround.p999_ns $r) | $(us .network.controller_turnaround.max_ns $r) | network share at p50 $(us .network.network_share_p50_ns $r) us |"
  r=$OUT/remote1/report.json
  echo "| the same, Zenoh's runtimes (--zenoh-runtimes): state publish -> command at the hardware's bridge | $(us .network.hardware_round_trip.p50_ns $r) | $(us .network.hardware_round_trip.p99_ns $r) | $(us .network.hardware_round_trip.p999_ns $r) | $(us .network.hardware_round_trip.max_ns $r) | $(jq .ticks $r) ticks, $(jq .deadline_misses $r) misses, $(jq .safety.safe_stop_events $r) safe stops, $(jq .safety.rejected_commands $r) rejected commands, verdict $(jq -r .verdict $r) |"
  echo "| the same, Zenoh's runtimes: state arrival -> command departure | $(us .network.controller_turnaround.p50_ns $r) | $(us .network.controller_turnaround.p99_ns $r) | $(us .network.controller_turnaround.p999_ns $r) | $(us .network.controller_turnaround.max_ns $r) | network share at p50 $(us .network.network_share_p50_ns $r) us |"
  for m in 1 2; do
    [[ $MON == 1 ]] || break
    j=$OUT/mon$m/report.json
    echo "| remote monitor, robot $m: network round trip (pings) | $(us .remote.network_round_trip.p50_ns $j) | $(us .remote.network_round_trip.p99_ns $j) | $(us .remote.network_round_trip.p999_ns $j) | $(us .remote.network_round_trip.max_ns $j) | $(jq .ticks $j) ticks, monitor missed $(jq .safety.monitor_missed $j), local run's ticks $(jq .ticks $OUT/robot$m/report.json) |"
  done
  echo
  fl=$(jq .p50_ns "$OUT/floor.json"); lo=$(jq .latency.round_trip.p50_ns "$OUT/local/report.json")
  for r in "remote:one Zenoh worker (the default)" "remote1:Zenoh's runtimes"; do
    hw=$(jq .network.hardware_round_trip.p50_ns "$OUT/${r%%:*}/report.json")
    jq -rn --argjson hw "$hw" --argjson lo "$lo" --argjson fl "$fl" --arg r "${r#*:}" \
      '"\($r): the bridge adds \(($hw - $lo) / 100 | round / 10) us at p50 to the one-host round trip; 2x the floor is \(2 * $fl / 100 | round / 10) us: \(if $hw - $lo <= 2 * $fl then "within" else "over" end)"'
  done
} | tee "$OUT/summary.md"
echo "distributed: results in $OUT"
