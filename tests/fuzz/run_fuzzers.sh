#!/usr/bin/env bash
# Runs every libFuzzer target of BUILD_DIR for RUNS inputs each (ASan + UBSan are compiled in),
# first replaying the committed regression inputs (tests/fuzz/regressions/<target>/), and prints a
# table: target, inputs run, seconds, final cov / ft, crashes.
#   run_fuzzers.sh BUILD_DIR RUNS [TARGET...]
# FUZZ_MAX_TIME=S (environment) also stops each target after S seconds (the smoke run's cap).
# The committed seed corpus (tests/fuzz/corpus/<target>/) is read, never written: new inputs go to
# BUILD_DIR/fuzz-work/<target>/corpus. A crash leaves its input in BUILD_DIR/fuzz-work/<target>/
# and makes the script exit 1.
set -uo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
BUILD="$1"
RUNS="$2"
shift 2
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  mapfile -t TARGETS < <(cd "$BUILD/tests/fuzz" && ls fuzz_* | grep -v -e '\.' -e '^fuzz_make' | sort)
fi
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:symbolize=1"
export LSAN_OPTIONS="suppressions=$HERE/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
SUMMARY="${FUZZ_SUMMARY:-$BUILD/fuzz-work/summary.tsv}"
mkdir -p "$BUILD/fuzz-work"
printf 'target\tinputs\tseconds\tcov\tft\tcrashes\tregressions\n' > "$SUMMARY"
status=0
for t in "${TARGETS[@]}"; do
  bin="$BUILD/tests/fuzz/$t"
  work="$BUILD/fuzz-work/$t"
  rm -rf "$work"
  mkdir -p "$work/corpus"
  echo "$(date -u +%H:%M:%S) $t: $RUNS inputs" >&2
  # Regression inputs: each must run clean (a crash fixed stays fixed).
  nreg=0
  if [ -d "$HERE/regressions/$t" ] && [ -n "$(ls -A "$HERE/regressions/$t")" ]; then
    nreg=$(ls "$HERE/regressions/$t" | wc -l)
    if ! "$bin" "$HERE/regressions/$t"/* > "$work/regressions.log" 2>&1; then
      echo "FAIL $t: a regression input crashes again (see $work/regressions.log)"
      status=1
    fi
  fi
  seeds=()
  [ -d "$HERE/corpus/$t" ] && seeds=("$HERE/corpus/$t")
  # Per-target flags (tests/fuzz/<target>.options, one flag per line), e.g. a smaller -max_len.
  extra=()
  [ -f "$HERE/$t.options" ] && mapfile -t extra < "$HERE/$t.options"
  start=$(date +%s.%N)
  "$bin" -runs="$RUNS" -max_total_time="${FUZZ_MAX_TIME:-0}" -max_len=8192 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    "${extra[@]}" -artifact_prefix="$work/" "$work/corpus" "${seeds[@]}" > "$work/fuzz.log" 2>&1
  rc=$?
  end=$(date +%s.%N)
  secs=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
  inputs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/fuzz.log" | grep -o '[0-9]*$' | tail -1)
  # Stopped early (a crash, a time cap): the last progress line's count.
  [ -z "$inputs" ] && inputs=$(grep -oE '^#[0-9]+' "$work/fuzz.log" | tail -1 | tr -d '#')
  last=$(grep -E '^#[0-9]+' "$work/fuzz.log" | grep -E 'cov: ' | tail -1)
  cov=$(echo "$last" | grep -o 'cov: [0-9]*' | grep -o '[0-9]*')
  ft=$(echo "$last" | grep -o 'ft: [0-9]*' | grep -o '[0-9]*')
  crashes=$(ls "$work" | grep -c -E '^(crash|leak|timeout|oom)-' || true)
  if [ $rc -ne 0 ]; then
    echo "FAIL $t (rc $rc): see $work/fuzz.log"
    status=1
  fi
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$t" "${inputs:-0}" "$secs" "${cov:-?}" "${ft:-?}" "$crashes" "$nreg" >> "$SUMMARY"
done
column -t -s $'\t' "$SUMMARY"
exit $status
