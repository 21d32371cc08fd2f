#!/bin/bash
# The CMake package as another project uses it: install the build into a
# scratch prefix, configure and build tests/consumer against it with
# find_package(asnde_audit), run it, and compare r at the domain's centre with
# the installed asnde-audit's eval.
# usage: consumer_package.sh BUILD_DIR SOURCE_DIR CHECKPOINT
set -euo pipefail
build=$1
src=$2
ckpt=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# On failure, what the steps printed.
trap 'echo "FAILED at line $LINENO; the steps printed:"; cat "$work/log" 2> /dev/null' ERR
cmake --install "$build" --prefix "$work/prefix" > "$work/log" 2>&1
test -f "$work/prefix/include/asnde/asnde.hpp"
test -f "$work/prefix/lib/cmake/asnde_audit/asnde_auditConfig.cmake"
cmake -S "$src/tests/consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release \
    >> "$work/log" 2>&1
cmake --build "$work/build" -j 2 >> "$work/log" 2>&1
"$work/build/consumer" "$ckpt"
r=$("$work/build/consumer_models" "$ckpt")
# The installed program at the same point (the centre, from the checkpoint's domain).
/usr/bin/python3 - "$ckpt" "$work/pt.csv" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))['domain']
cols, vals = [], []
for part, name in (('x', 'x'), ('u', 'u'), ('udot', 'udot')):
    for i, (lo, hi) in enumerate(d.get(part, [])):
        cols.append(f'{name}{i + 1}'); vals.append(repr(lo / 2 + hi / 2))
open(sys.argv[2], 'w').write(','.join(cols) + '\n' + ','.join(vals) + '\n')
PY
"$work/prefix/bin/asnde-audit" eval "$ckpt" --points "$work/pt.csv" --out "$work/eval.csv" 2>> "$work/log"
col=$(head -1 "$work/eval.csv" | tr ',' '\n' | grep -n '^r$' | cut -d: -f1)
e=$(sed -n 2p "$work/eval.csv" | cut -d, -f"$col")
echo "models-only consumer r = $r, asnde-audit eval r = $e"
/usr/bin/python3 -c "import sys; a, b = float('$r'), float('$e'); sys.exit(0 if abs(a - b) <= 1e-12 * max(1, abs(b)) else 1)"
