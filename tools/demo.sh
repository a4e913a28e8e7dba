#!/usr/bin/env bash
# demo.sh - the README's first command: simulate a log, fuse it, score it; then a real
# BROAD trial when ../shared/data/broad exists.
set -euo pipefail
cd "$(dirname "$0")/.."
OM=build/openmotion
mkdir -p build/demo
if $OM sim --help >/dev/null 2>&1; then
  echo "== simulated: consumer MEMS IMU, fast random rotation, 60 s at 200 Hz"
  $OM sim --preset consumer --trajectory fast --seconds 60 --rate 200 --seed 1 --out build/demo/sim.csv
  $OM fuse --filter cgo --frame enu --in build/demo/sim.csv --out build/demo/sim_cgo.csv
  $OM eval --in build/demo/sim.csv --est build/demo/sim_cgo.csv
fi
trial=../shared/data/broad/21_undisturbed_fast_combined.csv
if [ -f "$trial" ]; then
  echo "== real data: BROAD trial 21 (fast rotation and translation), CGO 9D"
  $OM fuse --filter cgo --frame enu --in "$trial" --out build/demo/broad21_cgo.csv
  $OM eval --in "$trial" --est build/demo/broad21_cgo.csv
  echo "== the same trial, MEKF 9D (counters and the magnetometer latency it found on stderr)"
  $OM fuse --filter mekf --frame enu --in "$trial" --out build/demo/broad21_mekf.csv --verbose
  $OM eval --in "$trial" --est build/demo/broad21_mekf.csv
  echo "== ... and without the magnetometer-latency stage (--mag-lag off)"
  $OM fuse --filter mekf --frame enu --mag-lag off --in "$trial" --out build/demo/broad21_mekf_nolag.csv
  $OM eval --in "$trial" --est build/demo/broad21_mekf_nolag.csv | grep total_rmse
else
  echo "(no ../shared/data/broad here: real-data part skipped)"
fi
