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
  [[ $s -eq 2 ]] && grep -q 'expected a number >= 0' "$tmp/err" || { echo "FAIL $args: exit status $s"; cat "$tmp/err"; fail=$((fail + 1)); }
  [[ -e "$tmp/out" || -e "$tmp/outdir" ]] && { echo "FAIL $args wrote output"; fail=$((fail + 1)); }
done
echo "$count malformed checkpoints checked"
if [[ $fail -ne 0 ]]; then echo "$fail failures"; exit 1; fi
