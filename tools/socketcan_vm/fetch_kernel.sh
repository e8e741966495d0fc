#!/usr/bin/env bash
# fetch_kernel.sh DIR - the standard Debian 12 kernel (the linux-image-6.1.0-*-amd64 that
# linux-image-amd64 depends on; not the cloud kernel, which has no CAN) downloaded with
# `apt-get download` and unpacked with `dpkg -x` into DIR/root, never installed on the host.
# Prints the path of the vmlinuz. Cached: a second call with the package there does nothing.
set -euo pipefail
dir=$1
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
die() { echo "socketcan-vm: FAIL: $*" >&2; exit 1; }
command -v apt-cache >/dev/null || die "no apt-cache: the SocketCAN VM test needs a Debian host"
pkg() { apt-cache depends linux-image-amd64 2>/dev/null | sed -n 's/^ *Depends: \(linux-image-6\.1\.0-[0-9]*-amd64\)$/\1/p' | head -1; }
name=$(pkg)
if [ -z "$name" ]; then
  echo "socketcan-vm: apt knows no linux-image-amd64; running apt-get update" >&2
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq || die "apt-get update failed"
  name=$(pkg)
fi
[ -n "$name" ] || die "apt-cache depends linux-image-amd64 names no linux-image-6.1.0-*-amd64"
ver=${name#linux-image-}
if [ ! -f "$dir/root/boot/vmlinuz-$ver" ]; then
  rm -rf "$dir/root" "$dir/root.tmp" "$dir"/*.deb
  # (as root apt warns that its sandbox user cannot write here: harmless, not shown)
  (cd "$dir" && apt-get download -q "$name" 2>&1 | { grep -v "^W: Download is performed unsandboxed" || true; } >&2) \
    || die "apt-get download $name failed"
  deb=$(ls "$dir"/"$name"_*.deb 2>/dev/null | head -1)
  [ -n "$deb" ] || die "apt-get download $name left no .deb in $dir"
  dpkg -x "$deb" "$dir/root.tmp" || die "dpkg -x $deb failed"
  mv "$dir/root.tmp" "$dir/root"
fi
[ -f "$dir/root/boot/vmlinuz-$ver" ] || die "no $dir/root/boot/vmlinuz-$ver after unpacking"
echo "$dir/root/boot/vmlinuz-$ver"
