#!/bin/bash
# Golden tests of the report's text: the LaTeX table and the Markdown summary of
# three committed audits (tests/data/report/*-audit.json, made by asnde-audit audit
# --quick) must match the committed files byte for byte. After an intended change
# of the format, regenerate them with: report_golden.sh ASNDE_AUDIT DATA_DIR --update
# usage: report_golden.sh ASNDE_AUDIT DATA_DIR [--update]
set -u
exe=$1
dir=$2
update=${3:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$dir" || exit 2
audits="demo-audit.json margin-audit.json trained-duffing-audit.json"
labels="Demo (constructed),Margin model (paper-size),AS-NDE adaptive (trained)"
# shellcheck disable=SC2086
"$exe" report $audits --labels "$labels" --latex "$work/table.tex" --markdown "$work/summary.md" 2>/dev/null || exit 1
# shellcheck disable=SC2086
"$exe" report $audits --labels "$labels" --columns max_r,search_r,violation,shell_violation,certified,undecided,r_upper,kappa_proven,gamma_u_proven,rate,rate_proven \
    --caption "All columns" --label tab:all --latex "$work/table-all.tex" 2>/dev/null || exit 1
fail=0
for f in table.tex table-all.tex summary.md; do
  if [ "$update" = "--update" ]; then
    cp "$work/$f" "golden-$f"
    echo "updated golden-$f"
  elif ! diff -u "golden-$f" "$work/$f"; then
    echo "FAIL: $f differs from golden-$f"
    fail=1
  else
    echo "ok: $f"
  fi
done
exit $fail
