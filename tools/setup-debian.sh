#!/usr/bin/env bash
# Install the Debian packages of the given groups with apt; idempotent, quiet when everything
# is already there. Runs apt-get as root (directly, or through sudo).
#
#   tools/setup-debian.sh [GROUP...]     GROUP: sim test arm qemu lint fuzz flash vm all (default all)
#
# Each make target asks for the groups it needs (Makefile, .setup-debian-<group>.stamp):
# `make sim` only sim; `make test` and .ci/run all of them.
set -euo pipefail

declare -A group=(
  # a C compiler and Python with venv and cffi: the host library and the simulator (make sim)
  [sim]="build-essential python3 python3-venv python3-dev libffi-dev pkg-config"
  # cmocka (the C unit tests), can-utils (log2asc in the pytest of the log formats)
  [test]="libcmocka-dev can-utils"
  # the Cortex-M cross compiler: make firmware, make board
  [arm]="gcc-arm-none-eabi libnewlib-arm-none-eabi"
  # the emulated Cortex-M0/M3 machines: QEMU bit-exactness (make test-arm)
  [qemu]="qemu-system-arm"
  # make lint
  [lint]="clang cppcheck clang-tidy"
  # libFuzzer harnesses: make fuzz, make test-fuzz
  [fuzz]="clang libclang-rt-14-dev"
  # make flash (the first flash of a blank board with a probe)
  [flash]="openocd"
  # the SocketCAN VM of make test-socketcan
  [vm]="qemu-system-x86 busybox-static"
)
order=(sim test arm qemu lint fuzz flash vm)

want=()
[ $# -eq 0 ] && set -- all
for g in "$@"; do
  if [ "$g" = all ]; then
    for o in "${order[@]}"; do want+=(${group[$o]}); done
  elif [ -n "${group[$g]+x}" ]; then
    want+=(${group[$g]})
  else
    echo "setup-debian: unknown group '$g' (one of: ${order[*]} all)" >&2
    exit 2
  fi
done

missing=()
for p in $(printf '%s\n' "${want[@]}" | awk '!seen[$0]++'); do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "setup-debian ($*): installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
