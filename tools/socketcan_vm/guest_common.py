"""What the guest-side checks share (run inside the SocketCAN VM, docs/socketcan.md)."""
from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import can

from walknet_sim import paths

RESULTS = Path(os.environ.get("RESULTS", "/dev/shm/results"))
IFACE = os.environ.get("WALKNET_CAN_IFACE", "vcan0")
LEG_NODE = paths.BUILD / "socketcan" / "walknet-leg-node"
VENV_BIN = paths.ROOT / ".venv" / "bin"


def receivers(iface: str = IFACE, table: str = "rcvlist_all") -> int:
    """Receivers registered on iface in a kernel receive list (/proc/net/can/rcvlist_all:
    sockets that take every frame; rcvlist_sff: single-id filters), one line each,
    "   vcan0     000    00000000  <function>  <userdata>  <matches>  raw": how a check knows
    that its listeners are up."""
    def hex_(x: str) -> bool:
        return all(c in "0123456789abcdefABCDEF" for c in x)

    n = 0
    for line in Path(f"/proc/net/can/{table}").read_text().splitlines():
        f = line.split()
        if len(f) >= 3 and f[0] == iface and hex_(f[1]) and len(f[2]) == 8 and hex_(f[2]):
            n += 1
    return n


def delivered(iface: str = IFACE) -> list[int]:
    """Frames the kernel has handed each socket that takes every frame on iface: the
    `matches` column of /proc/net/can/rcvlist_all ("   vcan0  000  00000000  <function>
    <userdata>  <matches>  raw"), one number per socket."""
    out = []
    for line in Path("/proc/net/can/rcvlist_all").read_text().splitlines():
        f = line.split()
        if len(f) >= 7 and f[0] == iface and f[5].isdigit():
            out.append(int(f[5]))
    return out


def softnet() -> dict:
    """The kernel's receive backlog counters summed over the CPUs (/proc/net/softnet_stat, one
    line of hex words per CPU: processed, dropped (backlog full), time_squeeze (the softirq ran
    out of budget with frames left))."""
    rows = [[int(x, 16) for x in line.split()] for line in Path("/proc/net/softnet_stat").read_text().splitlines()]
    return {"processed": sum(r[0] for r in rows), "dropped": sum(r[1] for r in rows),
            "time_squeeze": sum(r[2] for r in rows)}


def wait_receivers(count: int, timeout_s: float = 240.0, iface: str = IFACE) -> float:
    # 240 s: with four busy processes on the host's two cores the sniffer's imports under
    # emulation took more than 120 s (measured); the VM's own limit is 1800 s.
    t0 = time.monotonic()
    while receivers(iface) < count:
        if time.monotonic() - t0 > timeout_s:
            raise SystemExit(f"only {receivers(iface)} of {count} listeners on {iface} after {timeout_s} s")
        time.sleep(0.05)
    return time.monotonic() - t0


def leg_node(leg: str, ticks: int, *extra: str, iface: str = IFACE) -> subprocess.Popen:
    # Plain SCHED_OTHER: under SCHED_FIFO six busy nodes starve ksoftirqd, which delivers
    # vcan's frames, and the kernel's backlog drops them (measured: ALIVE jumps in every node).
    return subprocess.Popen([str(LEG_NODE), iface, leg, str(ticks), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(p: subprocess.Popen, timeout_s: float = 60.0) -> dict:
    out, err = p.communicate(timeout=timeout_s)
    return {"rc": p.returncode, "stdout": out.strip(), "stderr": err.strip()}


def open_bus() -> can.BusABC:
    return can.Bus(interface="socketcan", channel=IFACE)


def write(name: str, data: dict) -> None:
    (RESULTS / name).write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
