# Sourced by scripts/stress.sh and scripts/foxglove_load.sh: rows of a Markdown table
# that sets two runs' report.json side by side (needs jq).

# report_row LABEL JQ-EXPRESSION REPORT-A REPORT-B
report_row() {
  printf "| %s | %s | %s |\n" "$1" \
    "$(jq -r "$2" "$3" 2>/dev/null || echo -)" \
    "$(jq -r "$2" "$4" 2>/dev/null || echo -)"
}

# report_rows REPORT-A REPORT-B: ticks, misses, verdict, the loop's latency percentiles
# (us), the monitor's missed samples.
report_rows() {
  local m p
  report_row ticks .ticks "$1" "$2"
  report_row "deadline misses" .deadline_misses "$1" "$2"
  report_row "miss fraction (%)" '(.deadline_misses / .ticks * 100 * 1000 | round / 1000)' "$1" "$2"
  report_row overruns .overruns "$1" "$2"
  report_row verdict .verdict "$1" "$2"
  for m in wake round_trip command_delivery; do
    for p in p50_ns p99_ns p999_ns max_ns; do
      report_row "$m ${p%_ns} (us)" "(.latency.$m.$p / 1000 | . * 10 | round / 10)" "$1" "$2"
    done
  done
  report_row "monitor missed samples" .safety.monitor_missed "$1" "$2"
}
