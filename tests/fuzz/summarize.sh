#!/usr/bin/env bash
# Markdown table of the fuzz runs in BUILD_DIR/fuzz-work (finished or still running): inputs
# (final stats, else the last progress line), libFuzzer's last cov / ft, exec/s, crash files.
#   summarize.sh BUILD_DIR
set -uo pipefail
W="$1/fuzz-work"
echo "| Target | Inputs | cov | ft | exec/s | Crashes |"
echo "|---|---|---|---|---|---|"
for d in "$W"/fuzz_*/; do
  t=$(basename "$d")
  log="$d/fuzz.log"
  [ -f "$log" ] || continue
  n=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | grep 'cov: ' | tail -1)
  [ -z "$n" ] && n=$(echo "$last" | grep -oE '^#[0-9]+' | tr -d '#')
  cov=$(echo "$last" | grep -o 'cov: [0-9]*' | grep -o '[0-9]*')
  ft=$(echo "$last" | grep -o 'ft: [0-9]*' | grep -o '[0-9]*')
  eps=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  [ -z "$eps" ] && eps=$(echo "$last" | grep -o 'exec/s: [0-9]*' | grep -o '[0-9]*')
  crashes=$(ls "$d" | grep -c -E '^(crash|leak|timeout|oom)-' || true)
  echo "| $t | $n | $cov | $ft | $eps | $crashes |"
done
