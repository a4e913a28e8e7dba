#!/usr/bin/env bash
# qemu_profile.sh FILTER - `make qemu-profile FILTER=mekf`: where a filter's instructions go on
# the emulated Cortex-M4F. Builds the benchmark of `make test-qemu` with that filter alone
# (BROAD trial 21 from t = 30 s, or $OM_BENCH_TRIAL), runs it under QEMU one instruction per
# translation block (-singlestep -d exec, the trace streamed through a pipe, never stored),
# and prints the executed instructions per update of every function from the filter's
# om_*_init on (its update and all it calls, libm included), largest first. The total is the
# benchmark's insn/update plus the sample loop's few. FILTER: cgo cgo-q mekf usque request pf
# maglag. Called by make with ARM_CC, QEMU_PROFILE_FLAGS (compile + link flags and sources
# but the samples and the filter's define), OUT (a directory).
set -euo pipefail
cd "$(dirname "$0")/.."
f=${1:?usage: qemu_profile.sh FILTER}
case "$f" in
  cgo) def=CGO lname=cgo ;; cgo-q) def=CGO_Q31 lname=cgo_q31 ;; mekf) def=MEKF lname=mekf ;;
  usque) def=USQUE lname=usque ;; request) def=REQUEST lname=request ;; pf) def=PF lname=pf ;;
  maglag) def=MAGLAG lname=maglag ;;
  *) echo "qemu-profile: unknown filter '$f' (cgo cgo-q mekf usque request pf maglag)"; exit 2 ;;
esac
n=${QEMU_PROFILE_N:-600}
[ "$f" = pf ] && per=$(( n / 6 )) || per=$n # bench.c runs the particle filter on N/6 samples
mkdir -p "$OUT"
OM_SHARED=${OM_SHARED:-../shared} python3 test/qemu/gen_samples.py "$OUT/samples.c" "$n"
# shellcheck disable=SC2086
$ARM_CC $QEMU_PROFILE_FLAGS -DOM_BENCH_$def=1 -DOM_BENCH_N=$n "$OUT/samples.c" -o "$OUT/$f.elf"
fifo="$OUT/trace.fifo"
rm -f "$fifo"
mkfifo "$fifo"
trap 'rm -f "$fifo"' EXIT
# each trace line ends with the function holding the instruction; count from the first line
# in om_<filter>_init (after the yardstick's run), skip the sample loop and the report
awk -v start="om_${lname}_init" -v per="$per" -v name="$f" '
  !on && $NF == start { on = 1 }
  on && $NF !~ /^(run|report)(\.|$)|printf|^_?_?s?fvwrite|^_write|memchr|^__s|dtoa|^__aeabi_d|^__.*df|^_?puts/ { c[$NF]++; t++ }
  END {
    printf "%s: %.0f instructions per update (%d updates), by function (>= 0.5 per update):\n", name, t / per, per
    for (k in c) if (c[k] >= per / 2) printf "%10.1f  %s\n", c[k] / per, k | "sort -rn"
  }' < "$fifo" > "$OUT/$f.profile" &
awk_pid=$!
timeout "${QEMU_TIMEOUT:-300}" qemu-system-arm -M mps2-an386 -nographic -semihosting -icount shift=0 -singlestep \
  -d exec,nochain -D "$fifo" -kernel "$OUT/$f.elf" </dev/null >"$OUT/$f.out" 2>&1
wait "$awk_pid"
grep -q "passed, 0 failed" "$OUT/$f.out" || { cat "$OUT/$f.out"; echo "qemu-profile: the benchmark failed"; exit 1; }
grep "insn/update" "$OUT/$f.out" | grep -v mahony || true
cat "$OUT/$f.profile"
