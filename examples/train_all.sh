#!/usr/bin/env bash
# Trains every model of the paper's comparison (both systems, all six variants)
# with fixed seeds, two at a time (one thread each), into examples/trained/.
# usage: examples/train_all.sh [ITERATIONS]   (default 800; minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
iters=${1:-800}
mkdir -p examples/trained
for sys in duffing pmsm; do
  for v in node input-node asnde-fixed asnde-adaptive ablation-mx ablation-nodmdu; do
    echo "$sys $v"
  done
done | xargs -P 2 -L 1 bash -c '/usr/bin/python3 examples/python/train_asnde.py "$0" "$1" --iters '"$iters"' --seed 1'
