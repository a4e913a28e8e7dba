#!/usr/bin/env bash
# run_tests.sh LABEL TEST... : run each test program (or .sh script), echo its output,
# sum the "name: N passed, N failed[, N skipped]" closing lines and print the total.
# Exit non-zero if any test failed, crashed or printed no closing line.
set -u
label=$1; shift
tp=0; tf=0; ts=0; bad=0
for t in "$@"; do
  out=$( { if [ "${t##*.}" = sh ]; then bash "$t"; else "$t"; fi; } 2>&1 ); rc=$?
  printf '%s\n' "$out"
  line=$(printf '%s\n' "$out" | grep -E '^[^ ]+: [0-9]+ passed, [0-9]+ failed' | tail -n 1)
  if [ -z "$line" ]; then
    echo "ERROR $t exited $rc without a closing line"; bad=$((bad+1)); continue
  fi
  p=$(sed -E 's/.*: ([0-9]+) passed.*/\1/' <<<"$line")
  f=$(sed -E 's/.* ([0-9]+) failed.*/\1/' <<<"$line")
  s=$(sed -nE 's/.* ([0-9]+) skipped.*/\1/p' <<<"$line"); s=${s:-0}
  tp=$((tp+p)); tf=$((tf+f)); ts=$((ts+s))
  if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then echo "ERROR $t exited $rc"; bad=$((bad+1)); fi
done
tf=$((tf+bad))
echo "$label: $tp passed, $tf failed, $ts skipped"
[ "$tf" -eq 0 ]
