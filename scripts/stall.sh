#!/usr/bin/env bash
# A stall of one process, made on purpose: SIGSTOP for STALL_MS, 8 s into an 11 s run
# (near the up leg's top speed of 0.13 m/s), then SIGCONT, as the VM does when it does
# not run a process. Prints the tip error and contact force of the report and of the
# rows around the stall (samples.csv), and the verdict.
#
#   scripts/stall.sh hardware              # stop the hardware side for 80 ms
#   scripts/stall.sh controller            # stop the controller
#   STALL_MS=150 STALL_SCENARIO=config/scenarios/default.toml scripts/stall.sh controller
#
# Environment: RTBOT_BIN (default target/release/rtbot, built when missing),
# STALL_OUT (default runs/<timestamp>-stall-<who>), STALL_SCENARIO (default: the default
# scenario with 200-period watchdog and state timeout, so that the stall is ridden
# through; with the shipped 20-period ones a stall over 20 ms is a safe stop).
# Needs python3.
set -euo pipefail
cd "$(dirname "$0")/.."
WHO=${1:?usage: scripts/stall.sh hardware|controller}
MS=${STALL_MS:-80}
OUT=${STALL_OUT:-runs/$(date +%Y%m%d-%H%M%S)-stall-$WHO}
BIN=${RTBOT_BIN:-target/release/rtbot}
[[ -x $BIN ]] || cargo build --release
SC=${STALL_SCENARIO:-}
if [[ -z $SC ]]; then
    SC=$(mktemp --suffix=.toml)
    sed -e "s|^robot = .*|robot = \"$PWD/config/robots/arm.toml\"|" \
        -e 's/^\(watchdog_periods\|state_timeout_periods\) = .*/\1 = 200/' config/scenarios/default.toml >"$SC"
fi
mkdir -p "$(dirname "$OUT")"
PREFIX=stall$$
"$BIN" run --scenario "$SC" --duration 11 --out "$OUT" --view line --no-figures --prefix $PREFIX >"$OUT.log" 2>&1 &
RUN=$!
sleep 8
case $WHO in
    hardware) PID=$(pgrep -f "rtbot hardware.* --prefix $PREFIX " | head -1) ;;
    controller) PID=$(pgrep -f "rtbot controller.* --prefix $PREFIX " | head -1) ;;
    *) echo "stall: hardware or controller, not $WHO" >&2; exit 2 ;;
esac
python3 -c "import os, signal, time; os.kill($PID, signal.SIGSTOP); time.sleep($MS / 1000); os.kill($PID, signal.SIGCONT)"
wait $RUN || true
python3 - "$OUT" "$WHO" "$MS" <<'PY'
import csv, json, math, sys
out, who, ms = sys.argv[1:]
rows = list(csv.DictReader(open(f"{out}/samples.csv")))
age = max(rows, key=lambda r: int(r["state_age_ns"] or 0))
errs = [float(r["tracking_error_m"]) for r in rows if r["tracking_error_m"] and r["phase"] == "2"]
forces = [abs(float(r["force_x"])) for r in rows if r["force_x"]]
rep = json.load(open(f"{out}/report.json"))
print(f"stall: {who} stopped for {ms} ms; oldest state {int(age['state_age_ns']) / 1e6:.1f} ms at t = {float(age['t_s']):.3f} s")
print(f"stall: tip error max {max(errs) * 1e3:.3f} mm, rms {math.sqrt(sum(e * e for e in errs) / len(errs)) * 1e3:.3f} mm (running rows, phase 2); |force_x| max {max(forces):.2f} N")
print(f"stall: report tracking max {rep['tracking']['ee_error_max_m'] * 1e3:.3f} mm; verdict {rep['verdict']} {rep.get('verdict_reasons', [])}")
PY
