#!/usr/bin/env bash
# Every malformed checkpoint: `asnde-audit eval` and `sample` exit with status 2,
# print a message naming the file and the JSON path, and write no output file.
set -u
bin=$1
data=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf 'x1,x2,u1\n0,0,0\n' > "$tmp/p.csv"
fail=0
count=0
while IFS=$'\t' read -r file path phrase; do
  [[ -z "$file" || "$file" == \#* ]] && continue
  count=$((count + 1))
  for cmd in eval sample search; do
    if [[ $cmd == eval ]]; then
      "$bin" eval "$data/malformed/$file" --points "$tmp/p.csv" --out "$tmp/out" 2> "$tmp/err"
    elif [[ $cmd == sample ]]; then
      "$bin" sample "$data/malformed/$file" --sobol 16 --out "$tmp/out" 2> "$tmp/err"
    else
      "$bin" search "$data/malformed/$file" --seed-points 16 --out "$tmp/out" 2> "$tmp/err"
    fi
    status=$?
    if [[ $status -ne 2 ]]; then echo "FAIL $cmd $file: exit status $status, expected 2"; fail=$((fail + 1)); fi
    if ! grep -qF "$file" "$tmp/err"; then echo "FAIL $cmd $file: message does not name the file"; cat "$tmp/err"; fail=$((fail + 1)); fi
    if ! grep -qF -- "$phrase" "$tmp/err"; then echo "FAIL $cmd $file: message lacks '$phrase'"; cat "$tmp/err"; fail=$((fail + 1)); fi
    if [[ -e "$tmp/out" ]]; then echo "FAIL $cmd $file: an output file was written"; fail=$((fail + 1)); rm -f "$tmp/out"; fi
  done
done < "$data/malformed/EXPECTED.tsv"
# Bad flags and bad CSV input are exit status 2 as well.
"$bin" sample "$data/valid_small.json" --sobol 16 --grid 3 --out "$tmp/out" 2>/dev/null; s=$?
[[ $s -eq 2 ]] || { echo "FAIL conflicting flags: exit status $s"; fail=$((fail + 1)); }
printf 'x1,x2\n0,0\n' > "$tmp/bad.csv"
"$bin" eval "$data/valid_small.json" --points "$tmp/bad.csv" --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && grep -q 'missing the column "u1"' "$tmp/err" || { echo "FAIL csv missing column: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
printf 'x1,x2,u1\n0,nan,0\n' > "$tmp/bad.csv"
"$bin" eval "$data/valid_small.json" --points "$tmp/bad.csv" --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && grep -q 'line 2, column 2 (x2)' "$tmp/err" || { echo "FAIL csv nan: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
"$bin" sample "$data/valid_small.json" --sobol 16 --out /nonexistent-dir/out.json 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] || { echo "FAIL unwritable output: $s"; fail=$((fail + 1)); }
"$bin" search "$data/valid_small.json" --start 1,2 --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && grep -q 'expected a point of 4 values' "$tmp/err" || { echo "FAIL search --start length: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
"$bin" search "$data/valid_small.json" --start 9,0,0,0 --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && grep -q 'outside the searched box' "$tmp/err" || { echo "FAIL search --start outside: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
"$bin" search "$data/valid_small.json" --method newton --out "$tmp/out" 2> /dev/null; s=$?
[[ $s -eq 2 ]] || { echo "FAIL search --method: $s"; fail=$((fail + 1)); }
[[ -e "$tmp/out" ]] && { echo "FAIL search wrote output on bad input"; fail=$((fail + 1)); }
# A negative count is refused (an unsigned option took -5 as 2^64 - 5).
for args in "verify --max-boxes -5 --out $tmp/out" "verify --time-limit -1 --out $tmp/out" \
            "audit --rate-boxes -1 --out $tmp/outdir" "audit --verify-boxes -1 --out $tmp/outdir" \
            "sample --sobol -16 --out $tmp/out" "search --starts -1 --out $tmp/out"; do
  set -- $args
  cmd=$1; shift
  "$bin" $cmd "$data/valid_small.json" "$@" 2> "$tmp/err"; s=$?
  [[ $s -eq 2 ]] && grep -q 'expected a finite number >= 0' "$tmp/err" || { echo "FAIL $args: exit status $s"; cat "$tmp/err"; fail=$((fail + 1)); }
  [[ -e "$tmp/out" || -e "$tmp/outdir" ]] && { echo "FAIL $args wrote output"; fail=$((fail + 1)); }
done
# Options that fell back or misread (issue 21): each is exit 2, nothing written.
for args in "eval --points $data/../../examples/duffing-demo-data.csv --threads 100000 --out $tmp/out" \
            "sample --threads 40000 --out $tmp/out" "verify --threads 100000 --out $tmp/out" \
            "sample --sobol 0 --out $tmp/out" "sample --shell -1 --out $tmp/out" "sample --shell nan --out $tmp/out" \
            "audit --verify-time -1 --out $tmp/outdir" "audit --search-time nan --out $tmp/outdir" \
            "search --tol inf --out $tmp/out" "verify --time-limit inf --out $tmp/out"; do
  set -- $args
  cmd=$1; shift
  "$bin" $cmd "$data/valid_small.json" "$@" > /dev/null 2> "$tmp/err"; s=$?
  [[ $s -eq 2 ]] || { echo "FAIL $args: exit status $s"; cat "$tmp/err"; fail=$((fail + 1)); }
  [[ -e "$tmp/out" || -e "$tmp/outdir" ]] && { echo "FAIL $args wrote output"; fail=$((fail + 1)); rm -rf "$tmp/out" "$tmp/outdir"; }
done
"$bin" gate "$tmp/none.json" --max-r nan > /dev/null 2>&1; s=$?
[[ $s -eq 2 ]] || { echo "FAIL gate --max-r nan: exit status $s"; fail=$((fail + 1)); }
# A number beyond a double: exit 2 naming the file and the path.
sed 's/"lambda": [0-9.e-]*/"lambda": 1e999/' "$data/valid_small.json" > "$tmp/big.json"
"$bin" sample "$tmp/big.json" --sobol 16 --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && grep -q 'big.json: .*lambda.*too large for a double' "$tmp/err" || { echo "FAIL 1e999: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
# An output path that names an input is refused; the input is left as it was.
cp "$data/valid_small.json" "$tmp/ckpt.json"
"$bin" verify "$tmp/ckpt.json" --max-boxes 10 --out "$tmp/ckpt.json" 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && cmp -s "$tmp/ckpt.json" "$data/valid_small.json" || { echo "FAIL output over input: $s"; fail=$((fail + 1)); }
# A symlink stays a symlink (the file it points to gets the output).
: > "$tmp/target.json"
ln -s "$tmp/target.json" "$tmp/link.json"
"$bin" verify "$data/valid_small.json" --max-boxes 10 --time-limit 0 --out "$tmp/link.json" 2> /dev/null; s=$?
[[ $s -eq 0 && -L "$tmp/link.json" && -s "$tmp/target.json" ]] || { echo "FAIL symlink output: $s"; fail=$((fail + 1)); }
# A state file with anything after its JSON document is refused.
"$bin" verify "$data/valid_small.json" --max-boxes 10 --time-limit 0 --state-file "$tmp/state.json" --out "$tmp/c.json" 2> /dev/null
printf 'garbage' >> "$tmp/state.json"
"$bin" verify "$data/valid_small.json" --resume "$tmp/state.json" --out "$tmp/c2.json" 2> "$tmp/err"; s=$?
[[ $s -eq 2 && ! -e "$tmp/c2.json" ]] || { echo "FAIL state with trailing garbage: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
# A state file whose setting has the wrong type: exit 2 naming its JSON path, the state untouched.
"$bin" verify "$data/valid_small.json" --max-boxes 10 --time-limit 0 --state-file "$tmp/st2.json" --out "$tmp/c.json" 2> /dev/null
/usr/bin/python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); d["settings"]["eigen_frame"]="yes"; json.dump(d,open(sys.argv[1],"w"))' "$tmp/st2.json"
cp "$tmp/st2.json" "$tmp/st2-copy.json"
"$bin" verify "$data/valid_small.json" --resume "$tmp/st2.json" --out "$tmp/c3.json" 2> "$tmp/err"; s=$?
[[ $s -eq 2 && ! -e "$tmp/c3.json" ]] && cmp -s "$tmp/st2.json" "$tmp/st2-copy.json" && grep -q 'st2.json: /settings/eigen_frame: a setting of the wrong type' "$tmp/err" || { echo "FAIL state setting of the wrong type: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
# A CSV with CR-only line ends, or with a header and no rows: exit 2, not 0 points.
printf 'x1,x2,u1\r0,0,0\r1,1,1\r' > "$tmp/cr.csv"
"$bin" eval "$data/valid_small.json" --points "$tmp/cr.csv" --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 && ! -e "$tmp/out" ]] && grep -q 'carriage return' "$tmp/err" || { echo "FAIL CR-only csv: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
printf 'x1,x2,u1\n' > "$tmp/header.csv"
"$bin" eval "$data/valid_small.json" --points "$tmp/header.csv" --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 && ! -e "$tmp/out" ]] && grep -q 'no data rows' "$tmp/err" || { echo "FAIL header-only csv: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
# A control byte in an input's name is escaped on the terminal, not echoed raw.
"$bin" eval "$data/valid_small.json" --points "$tmp/bad$(printf '\033')[31m.csv" --out "$tmp/out" 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && grep -q 'bad\\x1b\[31m.csv' "$tmp/err" && ! grep -q "$(printf '\033')" "$tmp/err" || { echo "FAIL escaping: $s"; cat -v "$tmp/err"; fail=$((fail + 1)); }
# Inputs the fuzzers found (tests/fuzz): an audit.json with 1e999 was exit 3;
# a certificate without settings.second_order read past a network column (a
# heap overflow under ASan) in the first-order forms; it must end in 0, 1 or 2.
sed 's/"lambda": 0.2/"lambda": 1e999/' "$data/../fuzz/corpus/audit/audit.json" > "$tmp/audit-overflow.json"
"$bin" gate "$tmp/audit-overflow.json" > /dev/null 2> "$tmp/err"; s=$?
[[ $s -eq 2 ]] && grep -q 'too large for a double' "$tmp/err" || { echo "FAIL audit.json 1e999: $s"; cat "$tmp/err"; fail=$((fail + 1)); }
"$bin" recheck "$data/valid_small.json" "$data/fuzz-cert-first-order-overread.json" > /dev/null 2>&1; s=$?
[[ $s -le 2 ]] || { echo "FAIL fuzzed certificate: exit status $s"; fail=$((fail + 1)); }
echo "$count malformed checkpoints checked"
if [[ $fail -ne 0 ]]; then echo "$fail failures"; exit 1; fi
