#!/usr/bin/env bash
# run.sh MACHINE:ELF... : run bare-metal test images under qemu-system-arm with semihosting,
# print their output, and sum their closing "name: N passed, N failed[, N skipped]" lines.
# An image fails when it exits non-zero, times out ($QEMU_TIMEOUT, default 150 s), or prints
# no closing line.
# -icount shift=0 (1 instruction = 1 ns of virtual time) makes runs deterministic.
set -u
tp=0; tf=0; ts=0
for spec in "$@"; do
  m=${spec%%:*}; elf=${spec#*:}
  out=$(timeout "${QEMU_TIMEOUT:-150}" qemu-system-arm -M "$m" -nographic -semihosting -icount shift=0 -kernel "$elf" </dev/null 2>&1); rc=$?
  printf '%s\n' "$out" | sed "s|^|[$m] |"
  line=$(printf '%s\n' "$out" | grep -E '^[^ ]+: [0-9]+ passed, [0-9]+ failed' | tail -n 1)
  if [ -z "$line" ]; then echo "ERROR [$m] $elf exited $rc without a closing line"; tf=$((tf+1)); continue; fi
  p=$(sed -E 's/.*: ([0-9]+) passed.*/\1/' <<<"$line"); f=$(sed -E 's/.* ([0-9]+) failed.*/\1/' <<<"$line")
  s=$(sed -nE 's/.* ([0-9]+) skipped.*/\1/p' <<<"$line"); s=${s:-0}
  tp=$((tp+p)); tf=$((tf+f)); ts=$((ts+s))
  if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then echo "ERROR [$m] $elf exited $rc"; tf=$((tf+1)); fi
done
echo "test-qemu: $tp passed, $tf failed, $ts skipped"
[ "$tf" -eq 0 ]
