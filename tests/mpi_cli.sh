#!/bin/bash
# mpirun -n K asnde-audit verify end to end (issue 20): under a box budget the
# certificate is the single process's for K = 1, 2, 3 and 1 or 2 threads per
# rank; it rechecks; a state file written at 2 ranks resumes at 1 and at 3 to the
# uninterrupted run's certificate; a job killed mid-run resumes from its last
# state to the same certificate; ranks given different checkpoints refuse with
# exit 2, as does search; sample (and audit's sample) under mpirun gives the
# single process's statistics.
# usage: mpi_cli.sh ASNDE_AUDIT EXAMPLES_DIR
set -u
exe=$1
ex=$2
ckpt=${ASNDE_MPI_TEST_CKPT:-$ex/trained/duffing-asnde-adaptive.json}
demo=$ex/duffing-demo.json
nb=${ASNDE_MPI_TEST_BOXES:-1024}
kb=${ASNDE_MPI_TEST_KILL_BOXES:-30000}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; else echo "ok: $1"; fi; }
# As root (CI), OpenMPI wants to be told; more ranks than cores are fine here.
mpi=(mpirun --oversubscribe -q)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)
# Two certificates say the same (the wall time and the ranks and threads aside).
same() {
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import json, sys
def strip(d):
    d = dict(d)
    for k in ('wall_s', 'wall_time_s'):
        d.pop(k, None)
    s = dict(d.get('settings', {}))
    for k in ('threads', 'ranks', 'resumed', 'max_boxes', 'time_limit_s'):
        s.pop(k, None)
    d['settings'] = s
    return d
a, b = (strip(json.load(open(f))) for f in sys.argv[1:3])
diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
if diff:
    print('differ in', diff)
    sys.exit(1)
EOF
}

# Two sample documents say the same (wall times and threads aside).
same_sample() {
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import json, sys
def strip(d):
    d.pop('wall_time_s', None)
    for r in d['regions'].values():
        r.pop('wall_time_s', None)
        r.pop('threads', None)
    d['settings'].pop('threads', None)
    return d
a, b = (strip(json.load(open(f))) for f in sys.argv[1:3])
diff = [k for k in a if a[k] != b.get(k)]
if diff:
    print('differ in', diff)
    sys.exit(1)
EOF
}

run() { "$exe" verify "$ckpt" --boxes --max-boxes "$nb" --time-limit 0 "$@"; }
run --threads 1 --out "$work/k1.json" 2> "$work/k1.err"
check "one process: exit 0" "[ $? -eq 0 ]"
for k in 1 2 3; do
  "${mpi[@]}" -n $k "$exe" verify "$ckpt" --boxes --max-boxes "$nb" --time-limit 0 --threads 1 \
    --out "$work/m$k.json" 2> "$work/m$k.err"
  check "mpirun -n $k: exit 0" "[ $? -eq 0 ]"
  check "mpirun -n $k: the single process's certificate" "same '$work/k1.json' '$work/m$k.json'"
done
"${mpi[@]}" -n 2 "$exe" verify "$ckpt" --boxes --max-boxes "$nb" --time-limit 0 --threads 2 \
  --out "$work/m2t2.json" 2> /dev/null
check "mpirun -n 2 with 2 threads per rank: the same certificate" "same '$work/k1.json' '$work/m2t2.json'"
check "the certificate records 2 ranks" "grep -q '\"ranks\": 2' '$work/m2.json'"
check "the log says so" "grep -q 'on 2 MPI ranks' '$work/m2.err'"
"$exe" recheck "$ckpt" "$work/m3.json" > /dev/null
check "the 3-rank certificate rechecks" "[ $? -eq 0 ]"

# A state written at 2 ranks, resumed at 1 and at 3 ranks.
half=$((nb / 2))
"${mpi[@]}" -n 2 "$exe" verify "$ckpt" --boxes --max-boxes "$half" --time-limit 0 --threads 1 \
  --state-file "$work/s2.json" --out "$work/half.json" 2> /dev/null
check "a 2-rank run writes its state" "[ -s '$work/s2.json' ]"
cp "$work/s2.json" "$work/s2b.json"
"$exe" verify "$ckpt" --boxes --max-boxes "$nb" --time-limit 0 --threads 1 --resume "$work/s2.json" \
  --out "$work/r1.json" 2> /dev/null
check "resumed on one process: the uninterrupted certificate" "same '$work/k1.json' '$work/r1.json'"
"${mpi[@]}" -n 3 "$exe" verify "$ckpt" --boxes --max-boxes "$nb" --time-limit 0 --threads 1 \
  --resume "$work/s2b.json" --out "$work/r3.json" 2> /dev/null
check "resumed on 3 ranks: the uninterrupted certificate" "same '$work/k1.json' '$work/r3.json'"

# A job killed mid-run resumes from its last state. The demo at a budget that
# takes a few seconds, a state every 0.2 s.
"$exe" verify "$demo" --boxes --max-boxes "$kb" --time-limit 0 --threads 1 --out "$work/d1.json" 2> /dev/null
"${mpi[@]}" -n 2 "$exe" verify "$demo" --boxes --max-boxes "$kb" --time-limit 0 --threads 1 \
  --state-file "$work/kill.json" --checkpoint-every 0.2 --out "$work/never.json" 2> /dev/null &
job=$!
for _ in $(seq 1 100); do [ -s "$work/kill.json" ] && break; sleep 0.1; done
sleep 0.5
kill -TERM $job 2> /dev/null
wait $job 2> /dev/null
check "the killed job left a state file and no certificate" "[ -s '$work/kill.json' ] && [ ! -e '$work/never.json' ]"
"${mpi[@]}" -n 2 "$exe" verify "$demo" --boxes --max-boxes "$kb" --time-limit 0 --threads 1 \
  --resume "$work/kill.json" --out "$work/d2.json" 2> "$work/resume.err"
check "the killed job resumed: exit 0" "[ $? -eq 0 ]"
check "the killed job resumed: the uninterrupted certificate" "same '$work/d1.json' '$work/d2.json'"

# Ranks on different checkpoints, and a command that does not spread.
"${mpi[@]}" -n 1 "$exe" verify "$ex/trained/duffing-asnde-fixed.json" --max-boxes 256 --time-limit 0 --threads 1 --out "$work/x.json" : \
  -n 1 "$exe" verify "$demo" --max-boxes 256 --time-limit 0 --threads 1 --out "$work/x.json" 2> "$work/x.err"
status=$?
check "ranks on different checkpoints: exit 2, naming the SHA-256, nothing written" \
  "[ $status -eq 2 ] && grep -q 'SHA-256' '$work/x.err' && [ ! -e '$work/x.json' ]"
# sample spreads its blocks over the ranks: the same statistics.
"$exe" sample "$ckpt" --sobol 70000 --shell 0.05 --threads 1 --out "$work/p1.json" 2> /dev/null
"${mpi[@]}" -n 3 "$exe" sample "$ckpt" --sobol 70000 --shell 0.05 --threads 1 --out "$work/p3.json" 2> /dev/null
check "sample under mpirun -n 3: exit 0" "[ $? -eq 0 ]"
check "sample under mpirun -n 3: the single process's statistics" "same_sample '$work/p1.json' '$work/p3.json'"
# audit: its sample and its verifier runs spread, the rest on rank 0.
"$exe" audit "$demo" --quick --threads 1 --no-slice --out "$work/a1" > /dev/null 2>&1
"${mpi[@]}" -n 2 "$exe" audit "$demo" --quick --threads 1 --no-slice --out "$work/a2" > /dev/null 2> "$work/a2.err"
check "audit under mpirun -n 2: exit 0, its sample the single process's, its verifier on 2 ranks" \
  "[ $? -eq 0 ] && same_sample '$work/a1/sample.json' '$work/a2/sample.json' && grep -q '\"ranks\": 2' '$work/a2/cert.json'"
"${mpi[@]}" -n 2 "$exe" search "$demo" --out "$work/y.json" 2> "$work/y.err"
status=$?
check "search under mpirun -n 2: exit 2, nothing written" \
  "[ $status -eq 2 ] && grep -q 'spread over MPI ranks' '$work/y.err' && [ ! -e '$work/y.json' ]"

exit $fail
