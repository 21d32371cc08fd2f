#!/bin/bash
# Shards and merge end to end: a region verified as N shards (verify --shard I/N),
# each shard's certificate rechecked on its own, the shards joined by merge (any
# order) into a certificate that rechecks; merge refuses shards that do not fit
# (exit 2) and a tampered leaf (exit 1), writing nothing; a shard resumes from its
# state file.
# usage: shards_cli.sh ASNDE_AUDIT EXAMPLES_DIR
set -u
exe=$1
ex=$2
# The trained Duffing model (its shards once failed recheck: a regression test);
# the sanitizers' build uses the demo, whose networks are eight times cheaper.
ckpt=${ASNDE_SHARD_TEST_CKPT:-$ex/trained/duffing-asnde-adaptive.json}
demo=$ex/duffing-demo.json
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; else echo "ok: $1"; fi; }
py() { /usr/bin/python3 -c "$@"; }
nb=${ASNDE_SHARD_TEST_BOXES:-400}
tb=${ASNDE_SHARD_TEST_TUBE_BOXES:-1024}

for i in 0 1 2; do
  "$exe" verify "$ckpt" --shard $i/3 --boxes --max-boxes "$nb" --time-limit 0 --out "$work/s$i.json" 2> "$work/s$i.err"
  check "verify --shard $i/3 exits 0" "[ $? -eq 0 ]"
done
"$exe" recheck "$ckpt" "$work/s1.json" > /dev/null
check "a shard's certificate rechecks on its own" "[ $? -eq 0 ]"
check "the shards' cells are disjoint units that cover the box" "py \"
import json
cells = []
for i in range(3):
    d = json.load(open('$work/s%d.json' % i))
    assert d['region']['shard']['index'] == i and d['region']['shard']['count'] == 3
    cells += [tuple(map(tuple, (c['lo'], c['hi']))) for c in d['region']['shard']['cells']]
assert len(cells) == len(set(cells)) == json.load(open('$work/s0.json'))['region']['shard']['units']
\""

"$exe" merge "$work/s2.json" "$work/s0.json" "$work/s1.json" --out "$work/merged.json" 2> "$work/merge.err"
check "merge exits 0" "[ $? -eq 0 ]"
"$exe" recheck "$ckpt" "$work/merged.json" > /dev/null
check "the merged certificate rechecks" "[ $? -eq 0 ]"
check "the merged certificate is the whole box's, its fractions the shards' by volume" "py \"
import json
m = json.load(open('$work/merged.json'))
s = [json.load(open('$work/s%d.json' % i)) for i in range(3)]
assert 'shard' not in m['region'] and m['region']['kind'] == 'box' and m['region']['volume_fraction_of_domain'] == 1
w = [d['region']['volume_fraction_of_domain'] for d in s]
cf = sum(wi * d['certified_fraction'] for wi, d in zip(w, s))
assert abs(m['certified_fraction'] - cf) < 1e-12, (m['certified_fraction'], cf)
assert abs(m['certified_fraction'] + m['violated_fraction'] + m['undecided_fraction'] - 1) < 1e-12
assert m['leaves'] == sum(len(d['boxes']) for d in s) == len(m['boxes'])
assert m['r_upper_bound'] == max(d['r_upper_bound'] for d in s)
assert [f['shard'] for f in m['merged_from']] == [0, 1, 2]
\""

"$exe" merge "$work/s0.json" "$work/s2.json" --out "$work/bad.json" 2> "$work/err"
check "merge without shard 1 exits 2 naming it, writes nothing" "[ $? -eq 2 ] && grep -q 'missing: 1' '$work/err' && [ ! -e '$work/bad.json' ]"
"$exe" merge "$work/s0.json" "$work/s0.json" "$work/s1.json" "$work/s2.json" --out "$work/bad.json" 2> "$work/err"
check "merge with a shard given twice exits 2" "[ $? -eq 2 ] && [ ! -e '$work/bad.json' ]"
"$exe" verify "$ckpt" --shard 0/2 --boxes --max-boxes 64 --time-limit 0 --out "$work/t0.json" 2> /dev/null
"$exe" merge "$work/t0.json" "$work/s1.json" "$work/s2.json" --out "$work/bad.json" 2> "$work/err"
check "merge with another shard count exits 2" "[ $? -eq 2 ] && grep -q 'shard count' '$work/err' && [ ! -e '$work/bad.json' ]"
"$exe" verify "$ckpt" --shard 1/3 --boxes --max-boxes 64 --time-limit 0 --no-cuts --out "$work/u1.json" 2> /dev/null
"$exe" merge "$work/s0.json" "$work/u1.json" "$work/s2.json" --out "$work/bad.json" 2> "$work/err"
check "merge with other settings exits 2 naming the setting" "[ $? -eq 2 ] && grep -q '\"cuts\"' '$work/err' && [ ! -e '$work/bad.json' ]"
py "
import json
d = json.load(open('$work/s1.json'))
c = d['region']['shard']['cells'][0]
c['hi'][0] = (c['lo'][0] + c['hi'][0]) / 2
json.dump(d, open('$work/cell.json', 'w'))
d = json.load(open('$work/s1.json'))
k = next(i for i, b in enumerate(d['boxes']) if b['verdict'] == 'undecided' and 'cut' not in b)
d['boxes'][k]['verdict'] = 'certified'
d['certified_fraction'] += 1e-3
json.dump(d, open('$work/leaf.json', 'w'))
"
"$exe" merge "$work/s0.json" "$work/cell.json" "$work/s2.json" --out "$work/bad.json" 2> "$work/err"
check "merge with a shard cell that is not a unit exits 2" "[ $? -eq 2 ] && grep -q 'not a unit' '$work/err' && [ ! -e '$work/bad.json' ]"
mkdir -p "$work/tmp"
TMPDIR="$work/tmp" "$exe" merge "$work/s0.json" "$work/leaf.json" "$work/s2.json" --out "$work/bad.json" 2> "$work/err"
check "merge with a leaf falsely certified exits 1, writes nothing, leaves no scratch file" \
      "[ $? -eq 1 ] && grep -q 'not confirmed' '$work/err' && [ ! -e '$work/bad.json' ] && [ -z \"\$(ls -A '$work/tmp')\" ]"
TMPDIR="$work/tmp" "$exe" merge "$work/s0.json" "$work/s2.json" --out "$work/bad.json" 2> /dev/null
check "a refused merge leaves no scratch file" "[ $? -eq 2 ] && [ -z \"\$(ls -A '$work/tmp')\" ]"

# A tube's shards, one stopped and resumed from its state file.
data=$ex/duffing-demo-data.csv
"$exe" verify "$demo" --region tube --data "$data" --shard 0/2 --boxes --max-boxes $((tb / 4)) --time-limit 0 \
    --state-file "$work/st0.json" --checkpoint-every 0 --out "$work/p0.json" 2> /dev/null
"$exe" verify "$demo" --resume "$work/st0.json" --boxes --max-boxes "$tb" --time-limit 0 --out "$work/q0.json" 2> /dev/null
check "a tube shard resumes from its state file" "[ $? -eq 0 ] && py \"
import json
d = json.load(open('$work/q0.json'))
assert d['region']['kind'] == 'tube' and d['region']['shard']['index'] == 0 and d['settings']['resumed']
\""
"$exe" verify "$demo" --region tube --data "$data" --shard 1/2 --boxes --max-boxes "$tb" --time-limit 0 \
    --out "$work/q1.json" 2> /dev/null
"$exe" merge "$work/q0.json" "$work/q1.json" --out "$work/tube.json" 2> /dev/null
check "the tube's shards merge and the result rechecks" \
      "[ $? -eq 0 ] && '$exe' recheck '$demo' '$work/tube.json' > /dev/null && py \"
import json
d = json.load(open('$work/tube.json'))
assert d['region']['kind'] == 'tube' and 'shard' not in d['region']
\""
exit $fail
