#!/usr/bin/env bash
# Install the Debian packages that the build and the tests need; idempotent, quiet when
# everything is already there. Runs apt-get as root (directly, or through sudo).
set -euo pipefail
pkgs=(build-essential gcc-arm-none-eabi libnewlib-arm-none-eabi libcmocka-dev qemu-system-arm
      python3 python3-venv python3-dev libffi-dev pkg-config can-utils
      clang libclang-rt-14-dev cppcheck clang-tidy
      openocd
      qemu-system-x86 busybox-static)
# clang + libclang-rt: libFuzzer harnesses (make fuzz); cppcheck, clang-tidy: make lint;
# openocd: make flash; qemu-system-x86 + busybox-static: the SocketCAN VM test.
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "setup-debian: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
