#!/usr/bin/env bash
# check_symbols.sh OBJ... : fail if a library object calls the heap or double-precision math.
# On Cortex-M4F (single-precision FPU) any double arithmetic becomes an __aeabi_d* call and
# any double libm function keeps its plain name (sin, sqrt, ...), so the undefined symbols tell.
set -u
bad=0
forbidden='^(malloc|calloc|realloc|free|__aeabi_d[a-z0-9]*|__aeabi_[fil]2d|__aeabi_d2[a-z]*|__extendsfdf2|__truncdfsf2|__adddf3|__subdf3|__muldf3|__divdf3|sin|cos|tan|asin|acos|atan|atan2|sqrt|exp|log|pow|floor|ceil|fabs|fmod|hypot)$'
for o in "$@"; do
  syms=$(arm-none-eabi-nm -u "$o" | awk '{print $2}' | grep -E "$forbidden")
  if [ -n "$syms" ]; then
    echo "FAIL $o uses: $(echo $syms)"; bad=$((bad+1))
  fi
done
n=$#
echo "check-symbols: $((n-bad)) passed, $bad failed"
[ "$bad" -eq 0 ]
