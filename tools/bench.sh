#!/usr/bin/env bash
# bench.sh - `make bench`: the paper's Table 2 measured here, every filter in one run.
set -euo pipefail
cd "$(dirname "$0")/.."
OM=build/openmotion
log=../shared/data/broad/01_undisturbed_slow_rotation_A.csv
if [ ! -f "$log" ]; then
  mkdir -p build/bench
  log=build/bench/sim.csv
  $OM sim --preset consumer --trajectory fast --seconds 120 --rate 285.714 --seed 7 --out "$log"
fi
# On a shared machine the other processes are most of the noise: where permitted (root or
# CAP_SYS_NICE), run the timing at real-time priority pinned to the last core.
RT=()
if chrt -f 50 true 2>/dev/null && command -v taskset >/dev/null; then
  RT=(chrt -f 50 taskset -c "$(( $(nproc) - 1 ))")
  echo "(timing at real-time priority on core $(( $(nproc) - 1 )))"
fi
echo "== filter updates (9D), $log"
"${RT[@]}" $OM bench --filter all --in "$log" --passes 9
for extra in "$@"; do $extra; done
