#!/usr/bin/env bash
# check_symbols.sh OBJ...          : fail if a library object calls the heap or double-precision math.
# check_symbols.sh --fixed OBJ...  : fail if a fixed-point object calls anything but the library
#                                    itself (om_*) and the compiler's integer helpers (libgcc).
# Default mode: on Cortex-M4F (single-precision FPU) any double arithmetic becomes an
# __aeabi_d* call, on RV32IMAC (soft float) an __adddf3-style libgcc call, and any double libm
# function keeps its plain name (sin, sqrt, ...), so the undefined symbols tell.
# --fixed: an allow-list, so that soft-float routines (__aeabi_f*, __addsf3, __mulsf3, ...),
# libm (sqrtf, ...), libc (memcpy, memset, ...) and the heap all fail, on every target. The
# allowed libgcc helpers are 64-bit integer shifts/multiplies/divides and bit counts.
set -u
mode=plain
if [ "${1:-}" = --fixed ]; then mode=fixed; shift; fi
bad=0
forbidden='^(malloc|calloc|realloc|free|__[a-z]*df[a-z0-9]*|__aeabi_d[a-z0-9]*|__aeabi_[fil]2d|sin|cos|tan|asin|acos|atan|atan2|sqrt|exp|log|pow|floor|ceil|fabs|fmod|hypot)$'
allowed='^(om_[A-Za-z0-9_]+|__aeabi_(lmul|llsl|llsr|lasr|idiv|uidiv|idivmod|uidivmod|ldivmod|uldivmod|lcmp|ulcmp)|__(ashl|ashr|lshr|mul|div|udiv|mod|umod|clz|ctz|ffs|popcount|cmp|ucmp|bswap)[sd]i[23]|__(clz|ctz)si2)$'
for o in "$@"; do
  case "$o" in *rv32*) nm=riscv64-unknown-elf-nm ;; *) nm=arm-none-eabi-nm ;; esac
  if [ ! -f "$o" ]; then echo "FAIL $o: missing"; bad=$((bad+1)); continue; fi
  und=$($nm -u "$o" | awk '{print $2}')
  if [ "$mode" = fixed ]; then
    syms=$(printf '%s\n' "$und" | grep -v '^$' | grep -vE "$allowed")
  else
    syms=$(printf '%s\n' "$und" | grep -E "$forbidden")
  fi
  if [ -n "$syms" ]; then
    echo "FAIL $o uses: $(echo $syms)"; bad=$((bad+1))
  fi
done
n=$#
label=check-symbols; [ "$mode" = fixed ] && label=check-fixed-symbols
echo "$label: $((n-bad)) passed, $bad failed"
[ "$bad" -eq 0 ]
