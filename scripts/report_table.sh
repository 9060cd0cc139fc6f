# Sourced by scripts/stress.sh and scripts/foxglove_load.sh: rows of a Markdown table
# that sets runs' report.json side by side, one column each (needs jq).

# report_row LABEL JQ-EXPRESSION REPORT...
report_row() {
  local label=$1 expr=$2 f
  shift 2
  printf "| %s |" "$label"
  for f in "$@"; do
    printf " %s |" "$(jq -r "$expr" "$f" 2>/dev/null || echo -)"
  done
  printf "\n"
}

# report_rows REPORT...: ticks, misses, verdict, the loop's latency percentiles (us),
# the monitor's missed samples.
report_rows() {
  local m p
  report_row ticks .ticks "$@"
  report_row "deadline misses" .deadline_misses "$@"
  report_row "miss fraction (%)" '(.deadline_misses / .ticks * 100 * 1000 | round / 1000)' "$@"
  report_row overruns .overruns "$@"
  report_row verdict .verdict "$@"
  for m in wake round_trip command_delivery; do
    for p in p50_ns p99_ns p999_ns max_ns; do
      report_row "$m ${p%_ns} (us)" "(.latency.$m.$p / 1000 | . * 10 | round / 10)" "$@"
    done
  done
  report_row "monitor missed samples" .safety.monitor_missed "$@"
}
