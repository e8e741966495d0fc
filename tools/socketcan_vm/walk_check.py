"""Check 1 (and the traffic of check 4) inside the VM: six walknet-leg-node processes and a
body node on vcan0, logged by candump -L and decoded live by walknet-sim sniff.

    walk_check.py [--speed V] [--ticks N]

The body node here sends BODY_COMMAND (walk, speed) at its DBC cycle time (20 ms) from
time.monotonic(), as a body computer would; the legs run their own 10 ms clocks. Writes
RESULTS/candump.log, sniff.txt, sniff.err and walk.json (what was run, the nodes' counter
lines, the kernel's receive backlog counters over the legs' run, each node's tick clock from
candump.log's kernel stamps: period, phase after L1, jitter, drift (walknet_sim.tickclock),
and the simulator's [timing] table of those clocks), and clocks.txt (the same clocks as text,
which run_vm.sh prints). The assertions are made on the host (tests/socketcan/check_vm_results.py).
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
# The sniffer runs until it is told to stop (SIGINT, when it has printed every frame the kernel
# gave it), unbuffered so that its lines can be counted: a stop after "2 s without a frame"
# would end it early whenever the loaded VM held every process for 2 s.
SNIFF = subprocess.Popen([str(Path(os.environ["WALKNET_ROOT"]) / ".venv" / "bin" / "walknet-sim"), "sniff",
                          "--interface", "socketcan", "--channel", _IFACE],
                         stdout=open(_RES / "sniff.txt", "w"), stderr=open(_RES / "sniff.err", "w"),
                         env={**os.environ, "PYTHONUNBUFFERED": "1"})

from walknet_sim.bus import BodyNode  # noqa: E402
from walknet_sim import tickclock  # noqa: E402
from walknet_sim.firmware import LEGS  # noqa: E402

import guest_common as g  # noqa: E402


def wait_lines(path: Path, n: int, timeout_s: float) -> int:
    """Until the file has n lines or timeout_s passed; the lines it has."""
    t0 = time.monotonic()
    while True:
        with open(path, "rb") as f:
            have = f.read().count(b"\n")
        if have >= n or time.monotonic() - t0 > timeout_s:
            return have
        time.sleep(0.1)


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
    body.bus.shutdown()
    # Every sender has stopped: the kernel's count of frames handed to each listener socket is
    # final. candump and the sniffer, which may still be reading their backlog in a starved VM,
    # are stopped only when each has written that many lines (a SIGINT drops what a socket
    # still holds), or after a generous bound.
    t0 = time.monotonic()
    delivered = -1
    while delivered != (now := max(g.delivered(), default=0)) and time.monotonic() - t0 < 240.0:
        delivered = now  # again if the backlog delivered more meanwhile
        lines = {name: wait_lines(g.RESULTS / name, delivered, 240.0) for name in ("candump.log", "sniff.txt")}
    wait_s = time.monotonic() - t0
    sniff.send_signal(signal.SIGINT)
    sniff_rc = sniff.wait(120)
    candump.send_signal(signal.SIGINT)
    candump.wait(10)
    net1 = g.softnet()
    # each node's tick clock as the kernel's stamps in candump.log show it (walknet_sim.tickclock)
    clocks = tickclock.clocks_from_log(g.RESULTS / "candump.log", reference="L1")
    try:
        timing = tickclock.timing_table(clocks, seed=1)
        toml = tickclock.timing_toml(timing)
    except ValueError as e:  # a node without frames: the host's test says which
        timing, toml = {"error": str(e)}, f"no [timing] table: {e}\n"
    text = "\n".join(tickclock.format_clocks(clocks, "L1")) + "\n" + toml
    (g.RESULTS / "clocks.txt").write_text(text)
    print(text, end="")
    g.write("walk.json", {"speed_mps": args.speed, "ticks": args.ticks, "body_commands_sent": sent,
                          "nodes": nodes, "candump_rc": candump.returncode, "sniff_rc": sniff_rc,
                          "listeners_up_s": round(listeners_s, 3), "legs_run_s": round(t_end - t_legs, 3),
                          "delivered_per_listener": delivered, "listener_lines": lines,
                          "listeners_done_after_s": round(wait_s, 3),
                          "check_s": round(time.monotonic() - t_start, 3),
                          "softnet": {k: net1[k] - net0[k] for k in net0},
                          "tick_clocks": tickclock.as_dict(clocks, "L1"), "timing": timing})
    print(f"walk check: {sent} body commands, legs ran {t_end - t_legs:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
