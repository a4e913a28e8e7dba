#!/usr/bin/env bash
# test_port_stream_cli.sh - `openmotion stream` / `record` contract checks that need no device:
# SocketCAN on a kernel without CAN fails with a clear message, --usb without an adapter says so,
# usage errors, --in FILE and stdin, record -> fuse round trip, --cal.
set -u
BIN=${OM_BIN:-build/openmotion}
SH=${OM_SHARED:-/work/shared}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok()  { pass=$((pass+1)); }
bad() { fail=$((fail+1)); echo "  FAIL $*"; }
check() { local name=$1; shift; if "$@"; then ok; else bad "$name"; fi; }

# a small log: BROAD rows (or a generated one)
src=$SH/data/broad/01_undisturbed_slow_rotation_A.csv
if [ -f "$src" ]; then head -n 1501 "$src" | cut -d, -f1-10 > "$T/in.csv"
else
  "$BIN" sim --preset consumer --trajectory fast --seconds 5 --rate 285.714 --seed 3 --out "$T/sim.csv" 2>/dev/null \
    && cut -d, -f1-10 "$T/sim.csv" > "$T/in.csv"
fi

# 1. SocketCAN: this kernel has no CAN support -> clear error, non-zero exit (or no such interface)
"$BIN" stream --can can0 --filter cgo >"$T/o" 2>"$T/e"; rc=$?
check "socketcan exits non-zero" [ $rc -ne 0 ]
check "socketcan message names the cause" grep -Eq "no CAN support|no CAN interface" "$T/e"
echo "  --can can0: $(cat "$T/e")"

# 2. gs_usb without an adapter
"$BIN" stream --usb 1d50:606f --filter cgo >"$T/o" 2>"$T/e"; rc=$?
check "usb exits non-zero" [ $rc -ne 0 ]
check "usb says no device" grep -Eq "no device 1d50:606f found|libusb_init failed" "$T/e"
echo "  --usb 1d50:606f: $(cat "$T/e")"
"$BIN" stream --usb nonsense --filter cgo >/dev/null 2>"$T/e"
check "usb VID:PID syntax" grep -q "VID:PID" "$T/e"

# 3. usage errors are exit 2 with a message
"$BIN" stream --filter cgo >/dev/null 2>"$T/e"; check "no source -> 2" [ $? -eq 2 ]
check "no source message" grep -q "no source" "$T/e"
"$BIN" stream --serial /dev/null --filter cgo >/dev/null 2>"$T/e"; check "serial without baud -> 2" [ $? -eq 2 ]
"$BIN" stream --serial /dev/null --baud 12345 --protocol om >/dev/null 2>"$T/e"; check "odd baud -> 2" [ $? -eq 2 ]
"$BIN" stream --in "$T/in.csv" --filter cgo >/dev/null 2>"$T/e"; check "no protocol -> 2" [ $? -eq 2 ]
"$BIN" stream --in "$T/in.csv" --protocol nmea >/dev/null 2>"$T/e"; check "bad protocol -> 2" [ $? -eq 2 ]
"$BIN" stream --in "$T/in.csv" --can can0 --protocol csv >/dev/null 2>"$T/e"; check "two sources -> 2" [ $? -eq 2 ]
"$BIN" stream --serial /dev/null --baud 115200 --protocol om --filter cgo >/dev/null 2>"$T/e"; rc=$?
check "not a tty -> 1" [ $rc -eq 1 ]
check "not a tty message" grep -q "not a serial port" "$T/e"
"$BIN" record --in "$T/in.csv" --protocol csv >/dev/null 2>"$T/e"; check "record without --out -> 2" [ $? -eq 2 ]

# 4. --in FILE and stdin give fuse's result; --count; --format
"$BIN" fuse --filter cgo --in "$T/in.csv" --out "$T/fuse.csv"
"$BIN" stream --in "$T/in.csv" --protocol csv --filter cgo --out "$T/s1.csv" 2>"$T/e"
check "stream --in == fuse" cmp -s "$T/s1.csv" "$T/fuse.csv"
"$BIN" stream --in - --protocol csv --filter cgo < "$T/in.csv" > "$T/s2.csv" 2>/dev/null
check "stream --in - == fuse" cmp -s "$T/s2.csv" "$T/fuse.csv"
"$BIN" stream --in "$T/in.csv" --protocol csv --filter cgo --count 10 --out "$T/s3.csv" 2>"$T/e"
check "--count 10 -> header + 10 rows" [ "$(wc -l < "$T/s3.csv")" -eq 11 ]
check "--count summary" grep -q "10 samples (--count reached)" "$T/e"
"$BIN" stream --in "$T/in.csv" --protocol csv --filter cgo --duration 1 --out "$T/s4.csv" 2>/dev/null
check "--duration 1 s of samples" [ "$(tail -n 1 "$T/s4.csv" | cut -d, -f1 | cut -d. -f1)" = 1 -o "$(tail -n 1 "$T/s4.csv" | cut -d, -f1 | cut -d. -f1)" = 0 ]
"$BIN" stream --in "$T/in.csv" --protocol csv --filter cgo --format euler --count 3 2>/dev/null | head -n 1 > "$T/h"
check "--format euler header" grep -q "roll_deg" "$T/h"

# 5. record -> fuse round trip is exact (bit-exact values in the log)
"$BIN" record --in "$T/in.csv" --protocol csv --out "$T/rec.csv" 2>/dev/null
"$BIN" fuse --filter cgo --in "$T/rec.csv" --out "$T/fuse2.csv"
check "record -> fuse == fuse" cmp -s "$T/fuse2.csv" "$T/fuse.csv"

# 6. --cal: identity calibration changes nothing; a missing file is an error
cat > "$T/id.json" <<'J'
{"acc": {"b": [0, 0, 0], "K": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
 "gyro": {"b": [0, 0, 0], "K": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
 "mag": {"b": [0, 0, 0], "K": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}}
J
"$BIN" stream --in "$T/in.csv" --protocol csv --filter cgo --cal "$T/id.json" --out "$T/c1.csv" 2>"$T/e"; rc=$?
if grep -q "not available" "$T/e"; then
  echo "  SKIP --cal (no calibration reader in this build)"; skip=1
else
  skip=0
  check "--cal identity runs" [ $rc -eq 0 ]
  check "--cal identity == fuse" cmp -s "$T/c1.csv" "$T/fuse.csv"
  "$BIN" stream --in "$T/in.csv" --protocol csv --filter cgo --cal "$T/none.json" >/dev/null 2>"$T/e"
  check "--cal missing file -> error" [ $? -ne 0 ]
  check "--cal error names the file" grep -q "none.json" "$T/e"
fi

echo "test_port_stream_cli: $pass passed, $fail failed$([ "$skip" = 1 ] && echo ", 1 skipped")"
[ $fail -eq 0 ]
