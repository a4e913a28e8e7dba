#!/usr/bin/env bash
# calibrate.sh - `openmotion calibrate` end to end on simulated procedure logs with known
# errors: acc, gyro and mag into one CAL.json (each run keeps the others' entries), then
# `fuse --cal` must score better than the uncalibrated fuse; bad input must fail clearly.
set -u
BIN=${OM_BIN:-build/openmotion}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok() { pass=$((pass+1)); }
bad() { echo "  FAIL $*"; fail=$((fail+1)); }
check() { if eval "$1"; then ok; else bad "$2"; fi; }

for s in acc gyro mag; do
  "$BIN" calibrate simulate $s --out "$T/$s.csv" --seed 7 --truth "$T/true.json" 2>"$T/sim.err" \
    || bad "simulate $s: $(cat "$T/sim.err")"
done
for s in acc gyro mag; do
  "$BIN" calibrate $s --in "$T/$s.csv" --out "$T/cal.json" 2>"$T/$s.err"
  rc=$?
  check '[ $rc -eq 0 ]' "calibrate $s exited non-zero: $(tail -n 2 "$T/$s.err")"
done
# all three entries, with b and K, in one file
for s in acc gyro mag; do
  check 'grep -q "\"$s\": {" "$T/cal.json"' "cal.json lacks the $s entry"
done
check '[ $(grep -c "\"K\": \[" "$T/cal.json") -eq 3 ]' "cal.json should hold three K matrices"
check 'grep -q "residual_rms" "$T/cal.json"' "mag entry lacks its fit residual"
check 'grep -q "undetermined" "$T/cal.json"' "acc entry lacks the undetermined-parameter list"
# recalibrating one sensor keeps the others
"$BIN" calibrate mag --in "$T/mag.csv" --out "$T/cal.json" --unit --quiet
rc=$?
check '[ $rc -eq 0 ] && grep -q "\"acc\": {" "$T/cal.json" && grep -q "\"gyro\": {" "$T/cal.json"' \
  "updating mag dropped another sensor"
check 'grep -q "\"field\": 1," "$T/cal.json"' "--unit should store field 1"

# fuse --cal: heading on the mag log with the full calibration beats the raw sensors
"$BIN" calibrate mag --in "$T/mag.csv" --out "$T/cal.json" --quiet
"$BIN" fuse --filter cgo --in "$T/mag.csv" --out "$T/raw.q" 2>/dev/null
"$BIN" fuse --filter cgo --in "$T/mag.csv" --cal "$T/cal.json" --out "$T/cal.q"
rc=$?
check '[ $rc -eq 0 ]' "fuse --cal failed"
hr=$("$BIN" eval --in "$T/mag.csv" --est "$T/raw.q" --skip-s 10 | awk -F'[ =:,]+' '/heading_rmse_deg/{print $2}')
hc=$("$BIN" eval --in "$T/mag.csv" --est "$T/cal.q" --skip-s 10 | awk -F'[ =:,]+' '/heading_rmse_deg/{print $2}')
ht=""
"$BIN" fuse --filter cgo --in "$T/mag.csv" --cal "$T/true.json" --out "$T/true.q" 2>/dev/null && \
  ht=$("$BIN" eval --in "$T/mag.csv" --est "$T/true.q" --skip-s 10 | awk -F'[ =:,]+' '/heading_rmse_deg/{print $2}')
echo "  heading RMSE (cgo, simulated 90 s, hard iron 80 uT): raw ${hr:-?} deg, --cal ${hc:-?} deg, true calibration ${ht:-?} deg"
check 'awk -v a="$hc" -v b="$hr" "BEGIN{exit !(a != \"\" && b != \"\" && a * 3 < b)}"' \
  "fuse --cal heading ($hc) should be well below the uncalibrated one ($hr)"
# achievable: the true calibration's heading plus the rotations of the acc and mag axes, which
# |a| and |m| cannot observe (the simulated misalignment is 2 deg std per angle)
ra=$(awk '/"acc"/{f=1} f&&/rotation_deg/{gsub(/[^0-9.e-]/,"",$2); print $2; exit}' "$T/true.json")
rm_=$(awk '/"mag"/{f=1} f&&/rotation_deg/{gsub(/[^0-9.e-]/,"",$2); print $2; exit}' "$T/true.json")
echo "  unobservable axis rotations (truth): acc ${ra:-?} deg, mag ${rm_:-?} deg"
check 'awk -v a="$hc" -v t="$ht" -v r1="$ra" -v r2="$rm_" "BEGIN{exit !(a != \"\" && t != \"\" && r1 != \"\" && a <= t + r1 + r2 + 0.5)}"' \
  "fuse --cal heading ($hc) should be within the unobservable rotations ($ra + $rm_ deg) of the true calibration's ($ht)"

# fuse --mag-cal online: the on-board calibration (om_magonline) learns the same log's hard and
# soft iron from the motion itself (the magnetometer withheld until its first commit). Measured
# over t >= 60 s: heading cgo 52.5 -> 14.1 deg, mekf 118.7 -> 12.4 deg (the batch fit's --cal:
# 1.7 deg from t = 10 s; the online fit still moves over this 90 s log). Bound: a third of raw.
for flt in cgo mekf; do
  "$BIN" fuse --filter $flt --in "$T/mag.csv" --out "$T/raw_$flt.q" 2>/dev/null
  "$BIN" fuse --filter $flt --in "$T/mag.csv" --mag-cal online --verbose --out "$T/onl_$flt.q" 2>"$T/onl.err"
  rc=$?
  check '[ $rc -eq 0 ] && grep -q "mag cal hard + soft iron" "$T/onl.err"' "fuse --mag-cal online ($flt): $(tail -n 1 "$T/onl.err")"
  hr=$("$BIN" eval --in "$T/mag.csv" --est "$T/raw_$flt.q" --skip-s 60 2>/dev/null | awk -F'[ =:,]+' '/heading_rmse_deg/{print $2}')
  ho=$("$BIN" eval --in "$T/mag.csv" --est "$T/onl_$flt.q" --skip-s 60 2>/dev/null | awk -F'[ =:,]+' '/heading_rmse_deg/{print $2}')
  echo "  heading RMSE over t >= 60 s ($flt): raw ${hr:-?} deg, --mag-cal online ${ho:-?} deg"
  check 'awk -v a="$ho" -v b="$hr" "BEGIN{exit !(a != \"\" && b != \"\" && a * 3 < b)}"' \
    "fuse --mag-cal online heading ($ho, $flt) should be well below the uncalibrated one ($hr)"
done
"$BIN" fuse --filter cgo --in "$T/mag.csv" --mag-cal sometimes --out "$T/x.q" 2>"$T/e7"
rc=$?
check '[ $rc -eq 2 ] && grep -q "mag-cal must be online or off" "$T/e7" && [ ! -e "$T/x.q" ]' "fuse --mag-cal with a bad value: $(cat "$T/e7")"

# bad input: clear message, non-zero exit, nothing written
"$BIN" calibrate acc --in "$T/gyro.csv" --out "$T/x.json" 2>"$T/e1"
rc=$?
check '[ $rc -ne 0 ] && grep -q "too few poses" "$T/e1" && [ ! -e "$T/x.json" ]' "acc on a one-pose log: $(cat "$T/e1")"
"$BIN" calibrate gyro --in "$T/mag.csv" --out "$T/x.json" 2>"$T/e2"
rc=$?
check '[ $rc -ne 0 ] && grep -q "no rest" "$T/e2"' "gyro without rests: $(cat "$T/e2")"
head -n 2000 "$T/gyro.csv" > "$T/short.csv"
"$BIN" calibrate gyro --in "$T/short.csv" --out "$T/x.json" 2>"$T/e3"
rc=$?
check '[ $rc -ne 0 ] && grep -q "too few turns" "$T/e3"' "gyro with missing turns: $(cat "$T/e3")"
head -n 600 "$T/gyro.csv" > "$T/rest.csv" # the first rest alone: no turn at all
"$BIN" calibrate gyro --in "$T/rest.csv" --out "$T/x.json" 2>"$T/e3"
rc=$?
check '[ $rc -ne 0 ] && grep -q "too few turns" "$T/e3"' "gyro with no turn: $(cat "$T/e3")"
printf 't,gx,gy,gz,ax,ay,az,mx,my,mz\n0,0,0,0,0,0,9.8,nan,nan,nan\n0.01,0,0,0,0,0,9.8,nan,nan,nan\n' > "$T/nan.csv"
"$BIN" calibrate mag --in "$T/nan.csv" --out "$T/x.json" 2>"$T/e4"
rc=$?
check '[ $rc -ne 0 ] && grep -q "too few magnetometer readings" "$T/e4"' "mag with NaNs only: $(cat "$T/e4")"
echo '{"acc": {"b": [0, 0], "K": [[1,0,0],[0,1,0],[0,0,1]]}}' > "$T/bad.json"
"$BIN" fuse --filter cgo --in "$T/mag.csv" --cal "$T/bad.json" --out "$T/x.q" 2>"$T/e5"
rc=$?
check '[ $rc -ne 0 ] && grep -q "bad.json" "$T/e5" && grep -q "\"b\"" "$T/e5"' "fuse --cal with a malformed file: $(cat "$T/e5")"
echo '{"mag": {"b": [0,0,0], "K": [[1,0,0],[0,1,0],[0,0,1]]' > "$T/trunc.json"
"$BIN" calibrate acc --in "$T/acc.csv" --out "$T/trunc.json" --quiet 2>"$T/e6"
rc=$?
check '[ $rc -ne 0 ] && grep -q "not valid JSON" "$T/e6"' "updating a corrupt CAL.json must refuse: $(cat "$T/e6")"
"$BIN" calibrate --help | grep -q "turn-deg"
rc=$?
check '[ $rc -eq 0 ]' "calibrate --help lacks --turn-deg"

echo "calibrate.sh: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
