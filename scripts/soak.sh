#!/usr/bin/env bash
# Soak run: the default scenario at 1 kHz for SOAK_SECONDS (default 3600) with the
# monitor's line view on, sampling the resident memory (VmRSS) and the open file
# descriptors of the controller, the hardware side and the monitor every
# SOAK_INTERVAL seconds (default 10) into <run folder>/resources.csv, then printing
# the growth of each after the warm-up (SOAK_WARMUP seconds, default 60; the second
# sample for runs shorter than that).
#
#   scripts/soak.sh                      # 1 hour, release build
#   SOAK_SECONDS=60 scripts/soak.sh      # a short proof run
#
# Environment: RTBOT_BIN (default target/release/rtbot, built when missing),
# SOAK_OUT (run folder, default runs/<timestamp>-soak), SOAK_NO_RT=1 (pass --no-rt),
# SOAK_ARGS (more options for `rtbot run`, e.g. "--rate 10000", which fills the
# monitor's bounded lists in a minute instead of ten).
# Exit code: the run's (0 pass, 3 deadline verdict failed, ...), or 4 when the RSS or
# the fd count of a process grew after the warm-up.
set -euo pipefail
cd "$(dirname "$0")/.."

SECONDS_TOTAL=${SOAK_SECONDS:-3600}
INTERVAL=${SOAK_INTERVAL:-10}
WARMUP=${SOAK_WARMUP:-60}
OUT=${SOAK_OUT:-runs/$(date +%Y%m%d-%H%M%S)-soak}
BIN=${RTBOT_BIN:-target/release/rtbot}
if [[ ! -x $BIN ]]; then
  cargo build --release
fi
[[ -e $OUT ]] && { echo "soak: $OUT exists; never overwriting a run" >&2; exit 1; }
RT=()
[[ ${SOAK_NO_RT:-0} == 1 ]] && RT=(--no-rt)
read -r -a EXTRA <<< "${SOAK_ARGS:-}"

CSV=$(mktemp /tmp/rtbot-soak-XXXXXX.csv)
echo "t_s,process,pid,rss_kb,fds" > "$CSV"

"$BIN" run --duration "$SECONDS_TOTAL" --view line --no-figures --out "$OUT" "${RT[@]}" "${EXTRA[@]}" > >(tee "$CSV.log") 2>&1 &
LAUNCHER=$!
trap 'kill -INT $LAUNCHER 2>/dev/null || true' INT TERM

role_of() { # the subcommand of an rtbot child: controller, hardware-sim, monitor
  tr '\0' '\n' < "/proc/$1/cmdline" 2>/dev/null | sed -n 2p
}
T0=$(date +%s)
NEXT=0
while kill -0 $LAUNCHER 2>/dev/null; do
  NOW=$(( $(date +%s) - T0 ))
  # No sample at or after the end: the processes are shutting down by then.
  if (( NOW >= NEXT && NOW < SECONDS_TOTAL )); then
    for pid in $(pgrep -P $LAUNCHER || true); do
      role=$(role_of "$pid")
      case $role in controller | hardware-sim | position-driver | monitor) ;; *) continue ;; esac
      rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || echo "")
      fds=$(ls "/proc/$pid/fd" 2>/dev/null | wc -l)
      [[ -n $rss ]] && echo "$NOW,$role,$pid,$rss,$fds" >> "$CSV"
    done
    NEXT=$(( NEXT + INTERVAL ))
  fi
  sleep 1
done
set +e
wait $LAUNCHER
RC=$?
set -e
mkdir -p "$OUT"
mv "$CSV" "$OUT/resources.csv"
mv "$CSV.log" "$OUT/soak.log"

echo "soak: $OUT/resources.csv"
# Growth after the warm-up, per process: first sample at or after WARMUP (or the
# second sample) against the last one.
GROWTH=$(awk -F, -v warm="$WARMUP" 'NR > 1 {
    k = $2; n[k]++; t[k, n[k]] = $1; r[k, n[k]] = $4; f[k, n[k]] = $5
  }
  END {
    grew = 0
    for (k in n) {
      b = 0
      for (i = 1; i <= n[k]; i++) if (t[k, i] >= warm) { b = i; break }
      if (b == 0) b = (n[k] >= 2) ? 2 : 1
      l = n[k]
      printf "soak: %-13s rss %6d kB at %4d s, %6d kB after the warm-up (%d s), %6d kB at %4d s (%+d kB); fds %d -> %d\n", \
        k, r[k, 1], t[k, 1], r[k, b], t[k, b], r[k, l], t[k, l], r[k, l] - r[k, b], f[k, b], f[k, l]
      if (r[k, l] > r[k, b] || f[k, l] > f[k, b]) grew = 1
    }
    exit grew
  }' "$OUT/resources.csv") && G=0 || G=$?
echo "$GROWTH" | tee "$OUT/growth.txt"
if [[ -f $OUT/report.json ]]; then
  jq -c '{ticks, deadline_misses, overruns, verdict, monitor_missed: .safety.monitor_missed,
          wake_p99_ns: .latency.wake.p99_ns, wake_max_ns: .latency.wake.max_ns}' "$OUT/report.json"
fi
(( RC != 0 )) && exit $RC
(( G != 0 )) && { echo "soak: memory or fds grew after the warm-up" >&2; exit 4; }
exit 0
