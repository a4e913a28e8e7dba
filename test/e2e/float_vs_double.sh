#!/usr/bin/env bash
# float_vs_double.sh - every filter's float32 build against its double build on one shared
# BROAD trial: build/float/openmotion and build/double/openmotion fuse the same log with the
# same default parameters; the attitude difference (angle of q_f (x) q_d^-1) must stay small.
#
# The same comparison, with the same bounds and reasons, checks the float build against one
# that takes its float sin/cos/atan2/asin/exp/log from the library's own kernels instead of
# libm (OM_OWN_FLOAT_MATH=1, build/float-ownmath): `make ownmath-vs-libm` sets OM_CMP_BIN,
# OM_CMP_NAME, OM_CMP_LABEL and OM_CMP_TRIAL (the trial, default 08). Their errors (<= 3.6
# ulp) are rounding-level differences exactly like float32 against double.
#
# Runs from `make float-vs-double` (in make test, after both variants are built). Inside a
# variant's `make check` (OM_VARIANT set) it skips: one variant cannot see the other's binary
# reliably there. Skips cleanly without the shared data.
#
# Bound (per filter, rows after the first 10 s, when every filter has left its start-up phase):
#   mean <= 0.05 deg, max <= 2 deg.
# Why: both builds run the same code; float32 rounding (eps = 6e-8) on a unit quaternion and
# unit vectors is ~1e-7 rad per step, and a filter with time constant tau forgets it, so the
# steady difference is ~1e-7 * sqrt(tau * rate) ~ 1e-5 deg, far inside the bound. What does
# differ are threshold decisions (gates, rest detection) taken on a value within rounding of
# the threshold: one flipped decision changes one correction step, at most k_P dt |e|
# = 0.4 rad/s * 3.5 ms * 1 = 1.4e-3 rad (0.08 deg) for the CGO, or one Kalman update (up to
# the measurement's full correction, ~1-2 deg when a gated disturbed reading slips through),
# decaying with the filter's time constant. So the max allows one full flipped update (2 deg),
# the mean allows such transients on ~2 % of the trial (0.05 deg). A real float/double bug
# (a constant in double, an ill-conditioned step, a float overflow) breaks both.
#
# Stochastic filters (a "seed" parameter: the particle filter) cannot agree sample by sample:
# resampling compares weights, so the first rounding difference sends the two builds down
# different, equally valid Monte-Carlo paths, exactly like a different seed. For them the
# test compares accuracy instead: |RMSE_float - RMSE_double| (BROAD total error on the
# moving rows) must lie within the Monte-Carlo spread measured on the same trial with seeds
# 2..4 of the float build: <= max(3 sqrt(2) s, 0.05 deg), s = sample std of the 4 seeds'
# RMSEs (the difference of two draws has std sqrt(2) s; 3 sigma).
set -u
cd "$(dirname "$0")/../.."
name=${OM_CMP_NAME:-float_vs_double}
label=${OM_CMP_LABEL:-float32 vs double}
if [ -n "${OM_VARIANT:-}" ]; then
  echo "  SKIP runs in make float-vs-double (after both variants are built)"
  echo "$name: 0 passed, 0 failed, 1 skipped"; exit 0
fi
F=build/float/openmotion; D=${OM_CMP_BIN:-build/double/openmotion}
trial=${OM_SHARED:-../shared}/data/broad/${OM_CMP_TRIAL:-08_undisturbed_fast_rotation_with_breaks_A}.csv
if [ ! -f "$trial" ]; then
  echo "  SKIP no shared BROAD data ($trial)"; echo "$name: 0 passed, 0 failed, 1 skipped"; exit 0
fi
if [ ! -x "$F" ] || [ ! -x "$D" ]; then
  echo "  FAIL $F and $D must both be built (make test builds them)"; echo "$name: 0 passed, 1 failed"; exit 1
fi
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
filters=$($F filters | sed -nE 's/^([a-z0-9_-]+): .*/\1/p')
stochastic=$($F filters | awk '/^[a-z0-9_-]+: /{f=$1; sub(":","",f)} /^    seed = /{print f}')
rmse() { # BIN FILTER OUT [fuse args]: total RMSE (deg) of a fuse run on the trial
  local b=$1 f=$2 o=$3; shift 3
  $b fuse --filter "$f" --frame enu "$@" --in "$trial" --out "$o" 2>>"$tmp/err" &&
    $b eval --in "$trial" --est "$o" --frame enu | awk '/^total_rmse_deg/{print $2}'
}
pass=0; fail=0
for f in $filters; do
  if printf '%s\n' $stochastic | grep -qx "$f"; then
    rf=$(rmse $F "$f" "$tmp/f.csv"); rd=$(rmse $D "$f" "$tmp/d.csv")
    seeds="$rf"
    for sd in 2 3 4; do seeds="$seeds $(rmse $F "$f" "$tmp/s.csv" --param seed=$sd)"; done
    if [ -z "$rf" ] || [ -z "$rd" ] || [ "$(wc -w <<<"$seeds")" -ne 4 ]; then
      echo "  FAIL $f: fuse/eval failed: $(head -c 300 "$tmp/err")"; fail=$((fail+1)); continue
    fi
    if verdict=$(awk -v a="$rf" -v b="$rd" -v s="$seeds" 'BEGIN {
        n = split(s, x, " "); m = 0; for (i = 1; i <= n; i++) m += x[i]; m /= n
        v = 0; for (i = 1; i <= n; i++) v += (x[i] - m)^2; sd = sqrt(v / (n - 1))
        bound = 3 * sqrt(2) * sd; if (bound < 0.05) bound = 0.05
        d = a - b; if (d < 0) d = -d
        printf "RMSE %.3f deg against %.3f deg, |diff| %.3f deg <= %.3f (seed spread %.3f)", a, b, d, bound, sd
        exit !(d <= bound) }'); then
      echo "  $f (stochastic, $label): $verdict"; pass=$((pass+1))
    else
      echo "  FAIL $f (stochastic, $label): $verdict"; fail=$((fail+1))
    fi
    continue
  fi
  if ! $F fuse --filter "$f" --in "$trial" --out "$tmp/f.csv" 2>"$tmp/err" ||
     ! $D fuse --filter "$f" --in "$trial" --out "$tmp/d.csv" 2>>"$tmp/err"; then
    echo "  FAIL $f: fuse failed: $(head -c 300 "$tmp/err")"; fail=$((fail+1)); continue
  fi
  res=$(paste -d, "$tmp/f.csv" "$tmp/d.csv" | awk -F, 'NR == 1 { next }
    NR == 2 { t0 = $1 }
    ($1 - t0) >= 10 {
      aw=$2; ax=$3; ay=$4; az=$5; bw=$7; bx=$8; by=$9; bz=$10
      w = aw*bw + ax*bx + ay*by + az*bz
      x = -aw*bx + bw*ax - (ay*bz - az*by)
      y = -aw*by + bw*ay - (az*bx - ax*bz)
      z = -aw*bz + bw*az - (ax*by - ay*bx)
      if (w < 0) w = -w
      d = 2 * atan2(sqrt(x*x + y*y + z*z), w) * 57.29577951308232
      s += d; n++; if (d > m) m = d
    }
    END { if (n == 0) print "nan nan"; else printf "%.6f %.6f\n", s / n, m }')
  mean=${res% *}; max=${res#* }
  if awk -v a="$mean" -v b="$max" 'BEGIN { exit !(a == a && a <= 0.05 && b <= 2.0) }'; then
    echo "  $f: $label: mean $mean deg, max $max deg"; pass=$((pass+1))
  else
    echo "  FAIL $f: $label: mean $mean deg (bound 0.05), max $max deg (bound 2)"; fail=$((fail+1))
  fi
done
echo "$name: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
