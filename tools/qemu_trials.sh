#!/usr/bin/env bash
# qemu_trials.sh - `make qemu-trials`: the emulated benchmark of `make test-qemu` (instructions
# per update, Cortex-M4F -O2, QEMU -icount) on 3000 samples of EVERY shared BROAD trial, not only
# trial 21: the counts depend on the data (gates, rejections, rest, convergence), and a goal
# met on one trial can fail on another. One row per trial, then the largest count per filter.
# Called by make with ARM_CC, QEMU_BENCH_FLAGS (compile + link flags and sources but the
# generated samples), OUT (a directory).
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${OM_SHARED:-../shared}/data/broad
[ -d "$dir" ] || { echo "qemu-trials: no BROAD data in $dir"; exit 1; }
mkdir -p "$OUT"
rows=()
for csv in "$dir"/*.csv; do
  n=$(basename "$csv" .csv)
  OM_SHARED=${OM_SHARED:-../shared} OM_BENCH_TRIAL=$n python3 test/qemu/gen_samples.py "$OUT/$n.c" 3000
  # shellcheck disable=SC2086
  $ARM_CC $QEMU_BENCH_FLAGS "$OUT/$n.c" -o "$OUT/$n.elf"
  out=$(test/qemu/run.sh "mps2-an386:$OUT/$n.elf")
  echo "$out" | grep -q "passed, 0 failed" || { echo "$out"; echo "qemu-trials: $n failed"; exit 1; }
  rows+=("$n $(echo "$out" | awk '/insn\/update/ {printf "%s=%s ", $2, $3}')")
done
printf '%s\n' "${rows[@]}" | awk '
  { for (i = 2; i <= NF; i++) { split($i, kv, "="); f[i] = kv[1]; v = kv[2] + 0; val[NR, i] = v;
      if (v > mx[i]) mx[i] = v } names[NR] = $1; nf = NF }
  END {
    printf "%-44s", "insn/update (Cortex-M4F -O2, 3000 samples)"; for (i = 2; i <= nf; i++) printf " %9s", f[i]; print ""
    for (r = 1; r <= NR; r++) { printf "%-44s", names[r]; for (i = 2; i <= nf; i++) printf " %9d", val[r, i]; print "" }
    printf "%-44s", "max"; for (i = 2; i <= nf; i++) printf " %9d", mx[i]; print ""
  }' | tee "$OUT/qemu-trials.txt"
