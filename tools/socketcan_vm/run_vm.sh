#!/usr/bin/env bash
# run_vm.sh WORK ROOT BUILD - boot the SocketCAN test VM and collect its results
# (docs/socketcan.md; `make test-socketcan` calls this, then asserts the results on the host).
#   WORK   scratch and cache directory ($(BUILD)/socketcan): kernel/, initramfs.cpio, vm/
#   ROOT   the checkout (seen at the same path inside the VM), BUILD its build directory
# The stock Debian 12 kernel (fetch_kernel.sh) boots with a busybox initramfs (mkinitramfs.py,
# init); the host's / is shared read-only over 9p, WORK/vm writable. KVM is used only if a
# probe boot under it reaches init (cached in WORK/accel), else QEMU's TCG emulation.
# Fails loudly (exit 1, "socketcan-vm: FAIL") when QEMU, busybox or the kernel cannot be had,
# the VM does not finish in time, or a guest check fails.
set -euo pipefail
work=$1; root=$2; build=$3
mkdir -p "$work"
work=$(cd "$work" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
die() { echo "socketcan-vm: FAIL: $*" >&2; exit 1; }
QEMU=${QEMU:-qemu-system-x86_64}
BUSYBOX=${BUSYBOX:-/bin/busybox}
# 1800 s: a bound for a hung VM, not an expected time (docs/socketcan.md, "Measured": 136 s
# on an idle host; at a load average of 10 to 14 on two cores the checks had not finished
# after 900 s, and one run took 1618 s): a loaded host must make the VM slow, not failed
VM_TIMEOUT=${VM_TIMEOUT:-1800}
command -v "$QEMU" >/dev/null || die "no $QEMU (Debian: apt-get install qemu-system-x86; tools/setup-debian.sh does)"
# grep without -q reads the whole list: with -q it can exit at "insmod" while busybox still
# writes, and under pipefail busybox's SIGPIPE failed this check about 1 time in 10.
[ -x "$BUSYBOX" ] && "$BUSYBOX" --list 2>/dev/null | grep -x insmod >/dev/null \
  || die "no static busybox at $BUSYBOX (Debian: apt-get install busybox-static)"
file -L "$BUSYBOX" 2>/dev/null | grep -q "dynamically linked" && die "$BUSYBOX is dynamically linked (install busybox-static)"
vmlinuz=$("$here/fetch_kernel.sh" "$work/kernel") || die "cannot get the Debian kernel package"
python3 "$here/mkinitramfs.py" "$work/kernel/root" "$work/initramfs.cpio" "$here/init" "$BUSYBOX" \
  vcan can_raw 9p 9pnet_virtio virtio_pci >/dev/null || die "initramfs"

qemu() { # accel mode results-dir console-log timeout-s
  local accel=$1 mode=$2 res=$3 log=$4 tmo=$5 cpu=max
  [ "$accel" = kvm ] && cpu=host
  timeout --foreground -k 5 "$tmo" "$QEMU" -accel "$accel" -cpu "$cpu" -smp 2 -m 1024 \
    -nographic -no-reboot -net none -serial file:"$log" -monitor none \
    -kernel "$vmlinuz" -initrd "$work/initramfs.cpio" \
    -append "console=ttyS0 quiet panic=-1 walknet.mode=$mode walknet.root=$root walknet.build=$build walknet.work=$work${GUEST_SCRIPT:+ walknet.script=$GUEST_SCRIPT}" \
    -virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap \
    -virtfs local,path="$res",mount_tag=results,security_model=none,multidevs=remap </dev/null >/dev/null 2>&1
}

# matplotlib's font cache, built here once: in the guest (an empty tmpfs) it would be rebuilt
# on every boot, scanning the fonts over 9p under emulation (the guest copies this one)
if [ ! -d "$work/mpl" ]; then
  MPLCONFIGDIR="$work/mpl.tmp" "$root/.venv/bin/python" -c "import matplotlib.font_manager" \
    || die "matplotlib font cache"
  mv "$work/mpl.tmp" "$work/mpl"
fi

if [ ! -s "$work/accel" ]; then
  accel=tcg
  if [ -r /dev/kvm ] && [ -w /dev/kvm ]; then
    mkdir -p "$work/probe"
    if qemu kvm probe "$work/probe" "$work/probe.log" 20 && grep -q "WALKNET-VM: PROBE-OK" "$work/probe.log"; then
      accel=kvm
    else
      echo "socketcan-vm: a KVM guest does not reach init here (probe log $work/probe.log): using TCG" >&2
    fi
  fi
  echo "$accel" > "$work/accel"
fi
accel=$(cat "$work/accel")
res="$work/vm"
rm -rf "$res"; mkdir -p "$res"
echo "socketcan-vm: booting $(basename "$vmlinuz") under $accel (timeout ${VM_TIMEOUT} s)"
t0=$(date +%s.%N)
qemu "$accel" checks "$res" "$work/console.log" "$VM_TIMEOUT" || true
t1=$(date +%s.%N)
wall=$(python3 -c "print(round($t1 - $t0, 2))")
printf '{"accel": "%s", "kernel": "%s", "vm_wall_s": %s}\n' "$accel" "$(basename "$vmlinuz")" "$wall" > "$res/host.json"
grep "WALKNET-VM" "$work/console.log" || true
status=$(cat "$res/status" 2>/dev/null || echo "no status: the VM did not finish (timeout ${VM_TIMEOUT} s?)")
if [ "$status" != ok ]; then
  echo "--- guest.log"; cat "$res/guest.log" 2>/dev/null || true
  echo "--- console.log (tail)"; tail -30 "$work/console.log" || true
  die "VM checks: $status"
fi
cp "$res/candump.log" "$work/candump.log"
cat "$res/clocks.txt" 2>/dev/null || true  # each node's tick clock in the VM (check 1's candump.log)
echo "socketcan-vm: VM done in $wall s wall ($accel); results in $res, log of check 1 in $work/candump.log"
