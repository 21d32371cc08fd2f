#!/usr/bin/env bash
# Runs every fuzz target on a copy of its seed corpus for SECONDS each (default 30).
# usage: tests/fuzz/run.sh BUILD_DIR [SECONDS]
set -euo pipefail
build=$(cd "$1" && pwd)
secs=${2:-30}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"  # failing inputs (crash-*, timeout-*, ...) are written here
targets="checkpoint csv audit cert state"
[[ -x "$build/tests/fuzz/fuzz_onnx" ]] && targets="$targets onnx"  # builds with ONNX
for t in $targets; do
  mkdir -p "$work/$t"
  cp "$here/corpus/$t/"* "$work/$t/"
  echo "fuzz_$t: ${secs} s"
  # -rss_limit_mb: a reader that holds more than 2 GB for a small input is a finding.
  status=0
  "$build/tests/fuzz/fuzz_$t" "$work/$t" -max_total_time="$secs" -rss_limit_mb=2048 -timeout=30 \
      -print_final_stats=1 > "$work/$t.log" 2>&1 || status=$?
  grep -aE "^(stat::number_of_executed_units|stat::new_units_added|stat::peak_rss_mb|==|SUMMARY|Done)" "$work/$t.log" || true
  if [[ $status -ne 0 ]] || ls crash-* leak-* timeout-* oom-* 2>/dev/null | grep -q .; then
    tail -40 "$work/$t.log" >&2
    echo "fuzz_$t found a failing input:" >&2
    ls crash-* leak-* timeout-* oom-* 2>/dev/null >&2
    exit 1
  fi
done
