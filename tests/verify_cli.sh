#!/bin/bash
# The verifier as a user runs it: a certificate with --boxes is confirmed by
# recheck (exit 0) and a tampered one is not (exit 1); a run killed in the middle
# and resumed from its state file reaches the result of an uninterrupted run;
# bad invocations exit 2.
# usage: verify_cli.sh ASNDE_AUDIT EXAMPLES_DIR
set -u
exe=$1
ex=$2
demo=$ex/duffing-demo.json
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; else echo "ok: $1"; fi; }
field() { /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }

"$exe" verify "$demo" --boxes --max-boxes 4000 --time-limit 0 --out "$work/cert.json" 2>/dev/null
check "verify --boxes writes a certificate" "[ -s '$work/cert.json' ]"
"$exe" recheck "$demo" "$work/cert.json" --out "$work/recheck.json" > "$work/recheck.txt"
check "recheck confirms an honest certificate (exit 0)" "[ $? -eq 0 ] && grep -q ': confirmed' '$work/recheck.txt'"
check "recheck finds certified boxes" "[ \$(/usr/bin/python3 -c \"import json; print(json.load(open('$work/recheck.json'))['certified']['confirmed'] > 0)\") = True ]"
"$exe" verify "$demo" --out "$work/folded.json" --fold-fresh-symbols --max-boxes 3000 --time-limit 0 --boxes > /dev/null 2>&1
"$exe" recheck "$demo" "$work/folded.json" > "$work/folded.txt"
check "recheck confirms a certificate made with --fold-fresh-symbols (exit 0)" "[ $? -eq 0 ] && grep -q ': confirmed' '$work/folded.txt'"
"$exe" verify "$demo" --out "$work/refined.json" --refine-constants 600 --max-boxes 3000 --time-limit 0 --boxes > /dev/null 2>&1
"$exe" recheck "$demo" "$work/refined.json" > "$work/refined.txt"
check "recheck confirms a certificate made with --refine-constants (exit 0)" "[ $? -eq 0 ] && grep -q ': confirmed' '$work/refined.txt'"
check "--refine-constants bounds its extra boxes" "/usr/bin/python3 -c \"import json; b = json.load(open('$work/refined.json')); assert b['boxes_bounded'] > 3000 and b['settings']['refine_constants'] == 600, b['boxes_bounded']\""

/usr/bin/python3 - "$work/cert.json" "$work/tampered.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
# The undecided box with the largest upper bound: it holds points with r > 0.
worst = max((b for b in d["boxes"] if b["verdict"] == "undecided" and b["r_upper"] is not None),
            key=lambda b: b["r_upper"])
worst["verdict"] = "certified"
json.dump(d, open(sys.argv[2], "w"))
PY
"$exe" recheck "$demo" "$work/tampered.json" > "$work/tampered.txt"
check "recheck rejects a box claimed certified that is not (exit 1)" "[ $? -eq 1 ] && grep -q 'NOT confirmed' '$work/tampered.txt'"

# Every headline claim edited (issue 21): recheck names it and exits 1. On a
# small certificate (each recheck bounds every box; the sanitizers' build is slow).
"$exe" verify "$demo" --boxes --max-boxes 512 --time-limit 0 --out "$work/small.json" 2>/dev/null
"$exe" recheck "$demo" "$work/small.json" > "$work/t.txt"
check "recheck confirms the small certificate (exit 0)" "[ $? -eq 0 ]"
for t in $(/usr/bin/python3 "$(dirname "$0")/tamper_certificate.py" "$work/small.json" "$work/tampered" "$exe" "$demo"); do
  "$exe" recheck "$demo" "$t" > "$work/t.txt" 2>&1
  rc=$?
  check "recheck rejects the tampered $(basename "$t" .json) (exit 1)" "[ $rc -eq 1 ] && grep -q 'NOT confirmed' '$work/t.txt'"
done
# A violated verdict comes with a proven counterexample (here the cert's violated boxes).
check "a certificate with violated boxes names a counterexample" \
  "/usr/bin/python3 -c \"import json; d = json.load(open('$work/cert.json')); assert d['counterexample'] is not None\""

# Killed and resumed. ASNDE_TEST_BOXES (the sanitizers' build: 15000) sets the
# budget; the run is killed 1.5 s in, long before it ends.
nb=${ASNDE_TEST_BOXES:-60000}
"$exe" verify "$demo" --max-boxes $nb --time-limit 0 --out "$work/whole.json" 2>/dev/null
"$exe" verify "$demo" --max-boxes $nb --time-limit 0 --state-file "$work/state.json" --checkpoint-every 0.2 \
    --out "$work/killed.json" 2>/dev/null &
pid=$!
sleep 1.5
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
check "the killed run left its state file" "[ -s '$work/state.json' ]"
check "the killed run wrote no certificate" "[ ! -e '$work/killed.json' ]"
cp "$work/state.json" "$work/killed-state.json"  # the resumed run writes its own final state over it
"$exe" verify "$demo" --resume "$work/state.json" --max-boxes $nb --time-limit 0 --out "$work/resumed.json" 2>/dev/null
for key in certified_fraction violated_fraction undecided_fraction r_upper_bound boxes_bounded leaves; do
  a=$(field "$work/whole.json" $key); b=$(field "$work/resumed.json" $key)
  check "resumed $key = uninterrupted ($a)" "[ '$a' = '$b' ]"
done
check "the resumed certificate says so" "grep -q '\"resumed\": true' '$work/resumed.json'"

# A state file is not trusted (issue 21): each tampering is refused with exit 2, nothing written.
for t in $(/usr/bin/python3 "$(dirname "$0")/tamper_state.py" "$work/killed-state.json" "$work/tampered-state"); do
  "$exe" verify "$demo" --resume "$t" --max-boxes $nb --time-limit 0 --out "$work/bad.json" > "$work/t.txt" 2>&1
  rc=$?
  check "resume refuses the tampered state $(basename "$t" .json) (exit 2, nothing written)" "[ $rc -eq 2 ] && [ ! -e '$work/bad.json' ]"
done
# A resume that asks for another setting that shapes the result is refused, naming it.
"$exe" verify "$demo" --resume "$work/killed-state.json" --no-cuts --out "$work/bad.json" > "$work/t.txt" 2>&1
check "resume with --no-cuts on a run with cuts exits 2 naming the setting" "[ $? -eq 2 ] && grep -q '/settings/cuts' '$work/t.txt' && [ ! -e '$work/bad.json' ]"
"$exe" verify "$demo" --resume "$work/killed-state.json" --region tube --data "$ex/duffing-demo-data.csv" --out "$work/bad.json" > "$work/t.txt" 2>&1
check "resume with --region tube exits 2" "[ $? -eq 2 ] && [ ! -e '$work/bad.json' ]"

# Bad input: exit 2, nothing written.
"$exe" verify "$demo" --region tube --out "$work/bad.json" 2>/dev/null
check "--region tube without --data exits 2" "[ $? -eq 2 ] && [ ! -e '$work/bad.json' ]"
"$exe" verify "$ex/trained/duffing-asnde-adaptive.json" --resume "$work/state.json" --out "$work/bad.json" 2>/dev/null
check "resuming with another checkpoint exits 2" "[ $? -eq 2 ] && [ ! -e '$work/bad.json' ]"
"$exe" recheck "$ex/trained/duffing-asnde-adaptive.json" "$work/cert.json" >/dev/null 2>&1
check "recheck with another checkpoint exits 2" "[ $? -eq 2 ]"
exit $fail
