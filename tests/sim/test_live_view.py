"""The live view of docs/simulator.md: a run on python-can's udp_multicast (a bus across
processes, no root) watched from another process with `walknet-sim sniff`. On that interface
every socket gets its own frames back; the harness drops them (kernelbus.OwnEchoFilter), so no
leg counts its own frames as id conflicts (DIAGNOSTICS DROP_OWN_ID) and the run's can.log is
byte for byte the in-process bus's. Each test has its own UDP port (CAN_CONFIG): the sockets
are bound to the port on any address, so a multicast group alone does not part two runs."""
from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys

import can

from walknet_sim import bus as bus_mod
from walknet_sim import kernelbus

GROUP = "239.74.163.3"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        return s.getsockname()[1]


def _sim(*args, env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "walknet_sim.cli", *args], env=env or os.environ,
                          capture_output=True, text=True, timeout=timeout)


def test_udp_multicast_buses_drop_their_own_echoes():
    port = _free_udp_port()
    a = bus_mod.open_bus("udp_multicast", GROUP, port=port)
    b = bus_mod.open_bus("udp_multicast", GROUP, port=port)
    try:
        assert isinstance(a, kernelbus.OwnEchoFilter)
        a.send(can.Message(arbitration_id=0x101, data=b"\x01\x02", is_extended_id=False))
        got = b.recv(2.0)
        assert got is not None and got.arbitration_id == 0x101 and bytes(got.data) == b"\x01\x02"
        assert a.recv(0.3) is None and a.echoes == 1
        b.send(can.Message(arbitration_id=0x102, data=b"\x03", is_extended_id=False))
        got = a.recv(2.0)  # the other's frame still comes through
        assert got is not None and got.arbitration_id == 0x102
    finally:
        a.shutdown()
        b.shutdown()


def test_run_on_udp_multicast_watched_by_sniff(tmp_path):
    env = dict(os.environ, CAN_CONFIG=json.dumps({"port": _free_udp_port()}))
    sniff = subprocess.Popen([sys.executable, "-m", "walknet_sim.cli", "sniff", "--interface", "udp_multicast",
                              "--channel", GROUP, "--count", "40", "--timeout", "60"], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        import time
        time.sleep(3)  # the sniffer's socket joins the group before the run sends
        # lockstep: a bus between processes delivers in wall-clock time (no async run there),
        # and the log is compared byte for byte with the in-process bus's
        udp = _sim("run", "--duration", "2", "--no-pictures", "--no-progress", "--timing", "lockstep",
                   "--bus-interface", "udp_multicast",
                   "--bus-channel", GROUP, "--out", str(tmp_path / "udp"), env=env)
        assert udp.returncode == 0, udp.stdout + udp.stderr
        out, err = sniff.communicate(timeout=60)
    finally:
        if sniff.poll() is None:
            sniff.kill()
    assert sniff.returncode == 0, err
    decoded = [ln for ln in out.splitlines() if re.match(r"\(\s*[\d.]+\) [0-9A-F]{3} \[\d\] [A-Z_0-9]+", ln)]
    assert len(decoded) >= 30, out  # the other process saw the legs' frames, decoded with the DBC

    ref = _sim("run", "--duration", "2", "--no-pictures", "--no-progress", "--timing", "lockstep",
               "--out", str(tmp_path / "ref"))
    assert ref.returncode == 0, ref.stderr
    log = (tmp_path / "udp" / "can.log").read_bytes()
    assert log == (tmp_path / "ref" / "can.log").read_bytes()
    summary = json.loads((tmp_path / "udp" / "summary.json").read_text())
    assert summary["bus_late_frames"] == 0
    diag = _sim("sniff", "--log", str(tmp_path / "udp" / "can.log"))
    own = re.findall(r"DIAGNOSTICS_\w+ .*?DROP_OWN_ID=(\d+)", diag.stdout)
    assert len(own) >= 6 and set(own) == {"0"}, diag.stdout[-2000:]
