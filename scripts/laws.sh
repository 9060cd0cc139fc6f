#!/usr/bin/env bash
# Every control law on the 6- and 7-joint arms' shipped scenarios, in the three-process
# loop (release, the simulator unless HARDWARE says otherwise), with the seed's arm
# (default.toml) first in the same sitting for the deadline misses: one Markdown table
# row per run, from each run's report.json (needs jq).
#
#   scripts/laws.sh [OUT_DIR]          # DURATION=30 HARDWARE=sim by default
#
# Each run's folder stays in OUT_DIR (runs/<date>-laws/ by default); the table is
# printed and written to OUT_DIR/laws.md. Long: 19 runs of DURATION seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${DURATION:-30}"
hardware="${HARDWARE:-sim}"
out="${1:-runs/$(date +%Y%m%d-%H%M%S)-laws}"
mkdir -p "$out"
cargo build --release -q
rtbot=target/release/rtbot
scenarios=(ur5-pose-line ur5-square-press ur5-joint-moves panda-pose-line panda-square-press panda-joint-moves)
laws=(clik_rnea_pd computed_torque cartesian_impedance)

# The per-law copies sit beside the shipped scenarios (their robot paths are relative);
# each is removed after its run, and all of them on exit.
trap 'rm -f config/scenarios/.laws-*.toml' EXIT

# run NAME SCENARIO_FILE: one run into $out/NAME; prints its table row.
run() {
  local name=$1 file=$2 r
  "$rtbot" run --scenario "$file" --hardware "$hardware" --duration "$duration" --view none \
    --out "$out/$name" >"$out/$name.log" 2>&1 || true
  r="$out/$name/report.json"
  if [ ! -f "$r" ]; then
    echo "| $name | no report (see $name.log) |"
    return
  fi
  local step
  step=$(jq -r '[.latency.step.p50_ns, .latency.prepare.p50_ns] | map((. // 0) / 1000 * 100 | round / 100 | tostring) | join(" / ")' \
    "$out/$name/controller.json" 2>/dev/null || echo "?")
  jq -r --arg name "$name" --arg step "$step" '
    def r(x; n): (x * pow(10; n) | round) / pow(10; n);
    "| \($name) | \(.verdict) | \(r(.tracking.ee_error_max_m * 1e3; 3)) / \(r(.tracking.ee_error_rms_m * 1e3; 3)) | "
    + "\(r(.tracking.orientation_error_max_rad * 57.29577951308232; 4)) | "
    + "\(if (.tracking.joint_move_samples // 0) > 0 then r(.tracking.joint_move_error_max_rad * 57.29577951308232; 4) else "-" end) | "
    + "\(if .contact_force.samples > 0 then "\(r(.contact_force.mean_n; 3)) +/- \(r(.contact_force.std_n; 3))" else "-" end) | "
    + "\(.deadline_misses) of \(.ticks) | \(r(.latency.compute.p50_ns / 1000; 2)) / \($step) | \(.waiting_ticks // 0) | "
    + "\(.verdict_reasons | join("; ")) |"' "$r"
}

{
  echo "Every law, three processes, $hardware, $duration s each, release, $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores"
  echo
  echo "| run | verdict | tip max / rms (mm) | orientation max (deg) | joint-space moves: joints max (deg) | force (N) | deadline misses | compute p50: tick / step / prepare (us) | waiting ticks | reasons |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  run seed-arm-default config/scenarios/default.toml
  for s in "${scenarios[@]}"; do
    for l in "${laws[@]}"; do
      f="config/scenarios/.laws-$s-$l.toml"
      sed "s/^law = .*/law = \"$l\"/" "config/scenarios/$s.toml" >"$f"
      run "$s-$l" "$f"
      rm -f "$f"
    done
  done
} | tee "$out/laws.md"
