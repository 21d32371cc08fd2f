#!/bin/bash
# Audits the twelve trained checkpoints (examples/trained/) and writes the
# certificate-audit table across them: examples/trained/audit/table.tex (booktabs),
# and summary.md, and per checkpoint audit.json and the terminal summary (.log).
# Budgets, not time limits, so the numbers do not depend on the machine:
# --quick --no-time-limits --verify-boxes 20000 (40 s to 5 min a checkpoint,
# about 30 minutes in all on 2 cores). For the figures:
#   build/asnde-audit report examples/trained/audit/*/audit.json --figures FIGDIR
# usage: examples/audit_all.sh [ASNDE_AUDIT]
set -euo pipefail
cd "$(dirname "$0")/.."
exe=${1:-build/asnde-audit}
out=examples/trained/audit
mkdir -p "$out"
audits=()
labels=()
for sys in duffing pmsm; do
  for v in node input-node asnde-fixed asnde-adaptive ablation-mx ablation-nodmdu; do
    ckpt=examples/trained/$sys-$v.json
    "$exe" audit "$ckpt" --quick --no-time-limits --verify-boxes 20000 --hull "examples/trained/$sys-data.csv" \
        --out "$out/$sys-$v" 2> "$out/$sys-$v.log"
    rm -f "$out/$sys-$v/cert.json" "$out/$sys-$v/worst.json" "$out/$sys-$v/sample.json"
    audits+=("$out/$sys-$v/audit.json")
    labels+=("$sys $v")
  done
done
IFS=,
"$exe" report "${audits[@]}" --labels "${labels[*]}" \
    --columns max_r,violation,hull_violation,shell_violation,certified,undecided,r_upper,kappa,gamma_u \
    --caption "Certificate audit of the trained checkpoints (asnde-audit audit --quick --no-time-limits --verify-boxes 20000)." \
    --label tab:trained-audit --latex "$out/table.tex" --markdown "$out/summary.md"
