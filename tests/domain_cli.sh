#!/bin/bash
# --domain (issue 22): a checkpoint audited on another box without editing it.
# verify on a smaller box: the certificate says domain_source "--domain" and
# states the box; recheck proves it on that box (and says so); resume needs the
# same box; audit and sample record it; malformed boxes exit 2 and write nothing.
# usage: domain_cli.sh ASNDE_AUDIT EXAMPLES_DIR
set -u
exe=$1
ex=$2
ckpt=$ex/duffing-demo.json
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; else echo "ok: $1"; fi; }
dom='{"x": [[-0.5, 0.5], [-0.25, 0.75]], "udot": [[-1, 1]]}'

"$exe" verify "$ckpt" --domain "$dom" --boxes --max-boxes 1024 --time-limit 0 --state-file "$work/st.json" \
  --out "$work/c.json" 2> "$work/v.err"
check "verify --domain: exit 0, the log names the box" "[ $? -eq 0 ] && grep -q 'the box given with --domain' '$work/v.err'"
check "the certificate states the box and its source" "/usr/bin/python3 -c \"
import json
d = json.load(open('$work/c.json'))
assert d['domain_source'] == '--domain'
assert d['region']['domain'] == [[-0.5, 0.5], [-0.25, 0.75], [-1, 1], [-1, 1]], d['region']['domain']
\""
"$exe" recheck "$ckpt" "$work/c.json" > "$work/r.out"
check "recheck confirms it on the stated box and says so" "[ $? -eq 0 ] && grep -q 'given with --domain' '$work/r.out'"
"$exe" verify "$ckpt" --boxes --max-boxes 2048 --time-limit 0 --resume "$work/st.json" --out "$work/r1.json" 2> "$work/res.err"
check "resume without the --domain box exits 2" "[ $? -eq 2 ] && [ ! -e '$work/r1.json' ]"
"$exe" verify "$ckpt" --domain "$dom" --boxes --max-boxes 2048 --time-limit 0 --resume "$work/st.json" \
  --out "$work/r2.json" 2> /dev/null
check "resume with the same box: exit 0" "[ $? -eq 0 ]"
"$exe" recheck "$ckpt" "$work/r2.json" > /dev/null
check "the resumed certificate rechecks" "[ $? -eq 0 ]"
echo '{"domain": {"x": [[0, 1], [0, 1]]}, "format": "asnde-checkpoint/1"}' > "$work/d.json"
"$exe" sample "$ckpt" --domain "$work/d.json" --sobol 256 --out "$work/s.json" 2> /dev/null
check "sample --domain FILE (a checkpoint's domain): recorded" "/usr/bin/python3 -c \"
import json
d = json.load(open('$work/s.json'))
assert d['domain_source'] == '--domain' and d['domain']['x'] == [[0, 1], [0, 1]], d['domain']
\""
for i in 0 1; do
  "$exe" verify "$ckpt" --domain "$dom" --shard $i/2 --boxes --max-boxes 256 --time-limit 0 --out "$work/sh$i.json" 2> /dev/null
done
"$exe" merge "$work/sh0.json" "$work/sh1.json" --out "$work/m.json" 2> /dev/null
check "shards on the --domain box merge into a certificate of that box" "[ $? -eq 0 ] && grep -q '\"domain_source\": \"--domain\"' '$work/m.json'"
"$exe" verify "$ckpt" --shard 1/2 --boxes --max-boxes 256 --time-limit 0 --out "$work/sh1.json" 2> /dev/null
"$exe" merge "$work/sh0.json" "$work/sh1.json" --out "$work/m2.json" 2> /dev/null
check "a shard on the checkpoint's domain does not merge with one on the --domain box" "[ $? -eq 2 ] && [ ! -e '$work/m2.json' ]"
for bad in '{"x": [[1, -1], [0, 1]]}' '{"x": [[0, 1]]}' '{}' '{"x": ' "$work/missing.json"; do
  "$exe" verify "$ckpt" --domain "$bad" --out "$work/bad.json" 2> "$work/bad.err"
  check "--domain '$bad': exit 2 naming --domain or the file, nothing written" \
    "[ $? -eq 2 ] && grep -q -- 'error: ' '$work/bad.err' && [ ! -e '$work/bad.json' ]"
done
exit $fail
