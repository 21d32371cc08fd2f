#!/bin/bash
# An example CI step: audit a checkpoint, write the report, and gate the build on it.
# Trains nothing. Exit status: the gate's (0 pass, 1 a threshold failed, 2 bad input).
#
# usage: audit-gate.sh ASNDE_AUDIT CHECKPOINT OUT_DIR [extra audit flags...]
# Thresholds come from the environment (defaults in brackets):
#   MAX_VIOLATION_RATE [1%]      sampled interior violation rate
#   MIN_CERTIFIED_FRACTION [0.99] proven fraction of the box with S <= 0
#   MAX_UNDECIDED_FRACTION [0.01]
# In GitHub Actions the Markdown summary goes to the job summary ($GITHUB_STEP_SUMMARY).
set -euo pipefail
exe=$1
ckpt=$2
out=$3
shift 3
"$exe" audit "$ckpt" --out "$out" "$@"
"$exe" report "$out/audit.json" --markdown "$out/summary.md" --latex "$out/table.tex" --figures "$out/figures"
if [ -n "${GITHUB_STEP_SUMMARY:-}" ]; then cat "$out/summary.md" >> "$GITHUB_STEP_SUMMARY"; fi
set +e
"$exe" gate "$out/audit.json" \
  --max-violation-rate "${MAX_VIOLATION_RATE:-1%}" \
  --min-certified-fraction "${MIN_CERTIFIED_FRACTION:-0.99}" \
  --max-undecided-fraction "${MAX_UNDECIDED_FRACTION:-0.01}" \
  --junit "$out/gate-junit.xml"
status=$?
exit $status
