#!/usr/bin/env bash
# broad.sh FILTER [fuse options...] : run a filter on every shared BROAD trial and print
# total / heading / inclination RMSE per trial and their means (BROAD metrics, moving rows).
# Example: tools/broad.sh mekf            tools/broad.sh cgo --no-mag
set -euo pipefail
cd "$(dirname "$0")/.."
f=${1:?usage: tools/broad.sh FILTER [fuse options]}; shift
dir=${OM_SHARED:-../shared}/data/broad
OM=${OM_BIN:-build/openmotion}
[ -d "$dir" ] || { echo "no BROAD data in $dir"; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
printf '%-44s %8s %8s %8s\n' trial total heading incl
for csv in "$dir"/*.csv; do
  n=$(basename "$csv" .csv)
  ( $OM fuse --filter "$f" --frame enu "$@" --in "$csv" --out "$tmp/$n.out" &&
    $OM eval --in "$csv" --est "$tmp/$n.out" --frame enu > "$tmp/$n.score" ) &
  while [ "$(jobs -rp | wc -l)" -ge 2 ]; do sleep 0.2; done
done
wait
for csv in "$dir"/*.csv; do
  n=$(basename "$csv" .csv)
  awk -v n="$n" '/^total_rmse_deg/{t=$2} /^heading_rmse_deg/{h=$2} /^inclination_rmse_deg/{i=$2}
       END{printf "%-44s %8.2f %8.2f %8.2f\n", n, t, h, i}' "$tmp/$n.score"
done | tee "$tmp/all"
awk '{t+=$2; h+=$3; i+=$4; k++} END{printf "%-44s %8.2f %8.2f %8.2f\n", "mean", t/k, h/k, i/k}' "$tmp/all"
