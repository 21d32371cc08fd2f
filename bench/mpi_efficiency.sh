#!/bin/bash
# The measured parallel efficiency of mpirun -n K asnde-audit verify from 1 to K
# ranks of one thread each, under a box budget (the certificates must agree):
# boxes per second at 1 and K ranks and their ratio over K. Run it on a quiet
# machine with at least K cores.
# usage: bench/mpi_efficiency.sh ASNDE_AUDIT CKPT [BOXES [K]]
set -euo pipefail
exe=$1
ckpt=$2
boxes=${3:-2048}
K=${4:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mpi=(mpirun --oversubscribe -q)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)
wall() { /usr/bin/python3 -c "import json, sys; d = json.load(open(sys.argv[1])); print(d['wall_time_s'], d['boxes_bounded'])" "$1"; }
for k in 1 "$K"; do
  "${mpi[@]}" -n "$k" "$exe" verify "$ckpt" --max-boxes "$boxes" --time-limit 0 --threads 1 --progress none \
    --out "$work/c$k.json" 2> /dev/null
done
read -r t1 b1 < <(wall "$work/c1.json")
read -r tk bk < <(wall "$work/c$K.json")
/usr/bin/python3 - "$t1" "$b1" "$tk" "$bk" "$K" "$ckpt" <<'PY'
import sys
t1, b1, tk, bk, K, ckpt = float(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), sys.argv[6]
assert b1 == bk, "the runs bounded different numbers of boxes"
print(f"{ckpt}: {b1} boxes; 1 rank {t1:.2f} s ({b1 / t1:.1f} boxes/s), {K} ranks {tk:.2f} s ({bk / tk:.1f} boxes/s); "
      f"efficiency {100 * t1 / (K * tk):.1f}%")
PY
