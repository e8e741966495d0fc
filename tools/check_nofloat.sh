#!/usr/bin/env bash
# tools/check_nofloat.sh ELF... - fail if a linked Arm image holds floating-point or heap code.
#
# Looks at every symbol (defined or undefined) of each linked ELF with arm-none-eabi-nm:
#   soft-float helpers   __aeabi_f*, __aeabi_d* (AEABI run-time ABI), and libgcc's
#                        __*sf* / __*df* (e.g. __addsf3, __fixdfsi, __extendsfdf2)
#   heap                 malloc, free, calloc, realloc (and newlib's _*_r forms, memalign,
#                        __malloc_*), sbrk / _sbrk / _sbrk_r
#   stdio                printf-family and newlib's stdio core, which drag in both
# Checking the *linked* image matters: an object may reference a float helper from a
# function that --gc-sections drops (platform-notes.md), and the libraries themselves can
# pull helpers in. Exit 0 = clean, 1 = offending symbols (listed), 2 = usage/tool error.
set -uo pipefail
NM=${NM:-arm-none-eabi-nm}
[ $# -ge 1 ] || { echo "usage: $0 image.elf..." >&2; exit 2; }
pattern='^(__aeabi_[fd][a-z0-9_]*|__[a-z0-9_]*[sd]f[0-9a-z_]*|_?malloc(_r)?|_?free(_r)?|_?calloc(_r)?|_?realloc(_r)?|_?memalign(_r)?|__malloc_[a-z_]*|_?sbrk(_r)?|_?s?n?printf(_r)?|_?v[sfn]*printf(_r)?|__sfvwrite_r|_?fputs(_r)?)$'
status=0
for elf in "$@"; do
    if ! syms=$("$NM" "$elf" 2>/dev/null); then
        echo "check_nofloat: cannot read symbols of $elf" >&2
        exit 2
    fi
    if [ -z "$syms" ]; then
        echo "check_nofloat: $elf has no symbols (stripped?)" >&2
        exit 2
    fi
    bad=$(awk '{print $NF}' <<<"$syms" | grep -E "$pattern" | sort -u)
    if [ -n "$bad" ]; then
        echo "check_nofloat: FAIL $elf holds float/heap symbols: $(tr '\n' ' ' <<<"$bad")"
        status=1
    else
        echo "check_nofloat: ok   $elf ($(wc -l <<<"$syms") symbols, no float, no heap)"
    fi
done
exit $status
