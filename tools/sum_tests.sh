#!/usr/bin/env bash
# sum_tests.sh LOG... : add up the last "label: N passed, N failed, N skipped" line of each log.
tp=0; tf=0; ts=0
for f in "$@"; do
  [ -f "$f" ] || { echo "missing test log $f"; tf=$((tf+1)); continue; }
  line=$(grep -E '^[^ ]+: [0-9]+ passed, [0-9]+ failed' "$f" | tail -n 1)
  [ -n "$line" ] || { echo "no summary in $f"; tf=$((tf+1)); continue; }
  tp=$((tp+$(sed -E 's/.*: ([0-9]+) passed.*/\1/' <<<"$line")))
  tf=$((tf+$(sed -E 's/.* ([0-9]+) failed.*/\1/' <<<"$line")))
  s=$(sed -nE 's/.* ([0-9]+) skipped.*/\1/p' <<<"$line"); ts=$((ts+${s:-0}))
done
echo "total: $tp passed, $tf failed, $ts skipped"
[ "$tf" -eq 0 ]
