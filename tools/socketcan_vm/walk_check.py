"""Check 1 (and the traffic of check 4) inside the VM: six walknet-leg-node processes and a
body node on vcan0, logged by candump -L and decoded live by walknet-sim sniff.

    walk_check.py [--speed V] [--ticks N]

The body node here sends BODY_COMMAND (walk, speed) at its DBC cycle time (20 ms) from
time.monotonic(), as a body computer would; the legs run their own 10 ms clocks. Writes
RESULTS/candump.log, sniff.txt, sniff.err and walk.json (what was run, the nodes' counter
lines, the kernel's receive backlog counters over the legs' run). The assertions are made on
the host (tests/socketcan/check_vm_results.py).
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import time
from pathlib import Path

# The listeners start before this script's own (slow, under emulation) imports, so that the
# sniffer's start-up overlaps them. Line-buffered candump, so that its log can be counted.
_T_START = time.monotonic()
_RES = Path(os.environ.get("RESULTS", "/dev/shm/results"))
_IFACE = os.environ.get("WALKNET_CAN_IFACE", "vcan0")
CANDUMP = subprocess.Popen(["stdbuf", "-oL", "candump", "-L", _IFACE], stdout=open(_RES / "candump.log", "w"))
SNIFF = subprocess.Popen([str(Path(os.environ["WALKNET_ROOT"]) / ".venv" / "bin" / "walknet-sim"), "sniff",
                          "--interface", "socketcan", "--channel", _IFACE, "--idle", "2"],
                         stdout=open(_RES / "sniff.txt", "w"), stderr=open(_RES / "sniff.err", "w"))

from walknet_sim.bus import BodyNode  # noqa: E402
from walknet_sim.firmware import LEGS  # noqa: E402

import guest_common as g  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", type=float, default=0.12)
    ap.add_argument("--ticks", type=int, default=300)
    args = ap.parse_args()
    t_start = _T_START
    candump, sniff = CANDUMP, SNIFF
    body = BodyNode(g.open_bus())  # an rx_all socket too: it is one of the listeners counted below
    listeners_s = g.wait_receivers(3)  # body + candump + sniff
    # the live decoder now at the lowest priority: it must not take the legs' CPU (the kernel
    # buffers what it has not read yet)
    os.setpriority(os.PRIO_PROCESS, sniff.pid, 19)
    net0 = g.softnet()
    t_legs = time.monotonic()
    legs = {leg: g.leg_node(leg, args.ticks) for leg in LEGS}
    period = body.cmd_msg.cycle_time / 1000.0
    sent = 0
    nxt = time.monotonic()
    while any(p.poll() is None for p in legs.values()):
        body.send_command(0, True, args.speed)
        sent += 1
        nxt += period
        time.sleep(max(0.0, nxt - time.monotonic()))
    t_end = time.monotonic()
    nodes = {leg: g.finish(p) for leg, p in legs.items()}
    # The sniffer stops 2 s after the last frame and says how many it saw; candump, which may
    # still be reading its backlog in a starved VM, is stopped only when it has logged as many
    # (a SIGINT drops what its socket still holds).
    sniff_rc = sniff.wait(120)
    n = int((g.RESULTS / "sniff.err").read_text().split()[0])
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:
        with open(g.RESULTS / "candump.log") as f:
            if sum(1 for _ in f) >= n:
                break
        time.sleep(0.1)
    candump.send_signal(signal.SIGINT)
    candump.wait(10)
    body.bus.shutdown()
    net1 = g.softnet()
    g.write("walk.json", {"speed_mps": args.speed, "ticks": args.ticks, "body_commands_sent": sent,
                          "nodes": nodes, "candump_rc": candump.returncode, "sniff_rc": sniff_rc,
                          "listeners_up_s": round(listeners_s, 3), "legs_run_s": round(t_end - t_legs, 3),
                          "check_s": round(time.monotonic() - t_start, 3),
                          "softnet": {k: net1[k] - net0[k] for k in net0}})
    print(f"walk check: {sent} body commands, legs ran {t_end - t_legs:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
