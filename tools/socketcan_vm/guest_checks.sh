#!/bin/sh
# guest_checks.sh - the checks of the SocketCAN VM (docs/socketcan.md), run by init chrooted
# into the host's root filesystem (read-only 9p), with vcan0 up. Everything goes to $RESULTS
# (the writable shared folder); the host asserts it (tests/socketcan/check_vm_results.py).
# Environment (set by init from the kernel command line): WALKNET_ROOT, WALKNET_BUILD,
# WALKNET_VM_WORK, RESULTS.
#   1 + 4  walk_check.py: six walknet-leg-node + a body node, candump -L and walknet-sim sniff
#   2      filter_check.py: CAN_RAW_FILTER from the acceptance list, with a no-filter control
#   +      tests/protocol/test_can_socketcan.py (skips on the host, runs here)
#   3      walknet-sim run on vcan1 (--bus-interface socketcan) and on the lockstep bus, same code,
#          beside check 2 (its own bus: the simulator must be the only sender on its channel)
#   5      flash_check.py: walknet-flash --interface socketcan updates six host bootloaders on vcan2
set -u
cd "$WALKNET_ROOT" || exit 1
# this checkout's walknet_sim first (the .venv's editable install may point at another one)
export PYTHONDONTWRITEBYTECODE=1 MPLCONFIGDIR="$TMPDIR/mpl" \
    PYTHONPATH="$WALKNET_ROOT/host_sim:$WALKNET_ROOT/tools/socketcan_vm"
export WALKNET_BUILD RESULTS
PY="$WALKNET_ROOT/.venv/bin/python"
cp -r "$WALKNET_VM_WORK/mpl" "$TMPDIR/mpl" 2>/dev/null || mkdir -p "$TMPDIR/mpl"  # font cache made on the host
SIM="$WALKNET_ROOT/.venv/bin/walknet-sim"
SIM_S=${WALKNET_SIM_S:-2}
rc=0
up() { cut -d' ' -f1 /proc/uptime; }
step() { # name command...: run one check, record its time and exit status
    name=$1; shift
    t0=$(up)
    "$@" > "$RESULTS/$name.out" 2>&1
    r=$?
    echo "$name exit $r, $t0 .. $(up) s uptime"
    echo "{\"exit\": $r, \"start_s\": $t0, \"end_s\": $(up)}" > "$RESULTS/$name.time.json"
    [ $r -eq 0 ] || { rc=1; tail -20 "$RESULTS/$name.out"; }
}
sim_pair() { # the same scenario on the kernel bus and on the lockstep bus, in parallel
    # (--timing lockstep on both: the kernel bus cannot carry an asynchronous run's bus time,
    # and check 3 compares the two logs byte for byte)
    "$SIM" run --duration "$SIM_S" --no-pictures --no-progress --timing lockstep --out "$RESULTS/sim_lockstep" \
        > "$RESULTS/sim_lockstep.txt" 2>&1 &
    lp=$!
    "$SIM" run --duration "$SIM_S" --no-pictures --no-progress --timing lockstep --bus-interface socketcan \
        --bus-channel vcan1 --out "$RESULTS/sim_socketcan" > "$RESULTS/sim_socketcan.txt" 2>&1
    sr=$?
    wait $lp
    lr=$?
    echo "lockstep exit $lr, socketcan exit $sr"
    [ $lr -eq 0 ] && [ $sr -eq 0 ]
}
# the interface as the kernel has it (busybox-static is always there; 280 = ARPHRD_CAN)
{ busybox ip link show vcan0; echo "type $(cat /sys/class/net/vcan0/type)"; } > "$RESULTS/vcan0.txt" 2>&1
step walk "$PY" tools/socketcan_vm/walk_check.py  # alone: its timing is checked
step sim sim_pair > "$RESULTS/sim.step" &
sp=$!
step filter "$PY" tools/socketcan_vm/filter_check.py
# the project's own SocketCAN tests, which skip on the host (no AF_CAN), run here
step pytest_socketcan "$PY" -m pytest -q -p no:cacheprovider --junitxml="$RESULTS/test_can_socketcan.xml" \
    tests/protocol/test_can_socketcan.py
wait $sp
cat "$RESULTS/sim.step"
grep -q "^sim exit 0" "$RESULTS/sim.step" || rc=1
step flash "$PY" tools/socketcan_vm/flash_check.py  # alone: ISO-TP timing under emulation
exit $rc
