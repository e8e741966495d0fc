"""`walknet-flash rig`: six legs on a bus across processes (python-can udp_multicast, no root),
found and updated by `walknet-flash info` / `write` from other processes, as the README's quick
tour shows. Each test has its own UDP port (CAN_CONFIG), so that runs on one machine do not meet:
udp_multicast sockets are bound to the port on any address, so the group alone does not part them."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

GROUP = "239.74.163.2"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        return s.getsockname()[1]


@pytest.fixture
def udp_env():
    return dict(os.environ, CAN_CONFIG=json.dumps({"port": _free_udp_port()}))


def _flash(*args, env, timeout=60):
    return subprocess.run([sys.executable, "-m", "walknet_sim.flash.cli", *args], env=env, capture_output=True,
                          text=True, timeout=timeout)


def _start_rig(tmp_path, env, *extra, preexec_fn=None):
    out = tmp_path / "rig.out"
    p = subprocess.Popen([sys.executable, "-m", "walknet_sim.flash.cli", "rig", "--channel", GROUP,
                          "--dir", str(tmp_path / "rig"), *extra], env=env, stdout=out.open("w"),
                         stderr=subprocess.STDOUT, text=True, preexec_fn=preexec_fn)
    deadline = time.monotonic() + 60
    while "From another shell" not in out.read_text():
        if p.poll() is not None or time.monotonic() > deadline:
            p.kill()
            pytest.fail(f"the rig did not start (exit {p.poll()}):\n{out.read_text()}")
        time.sleep(0.1)
    return p, out


def _stop(p, out):
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=20) == 0, out.read_text()
    assert "walknet-flash rig: stopped" in out.read_text()


def test_rig_answers_info_and_write_from_other_processes(tmp_path, udp_env):
    p, out = _start_rig(tmp_path, udp_env)
    try:
        bus = ["--interface", "udp_multicast", "--channel", GROUP]
        r = _flash("info", *bus, env=udp_env)
        assert r.returncode == 0, r.stdout + r.stderr
        rows = [ln.split() for ln in r.stdout.splitlines()[1:]]
        assert [row[0] for row in rows] == ["L1", "L2", "L3", "R1", "R2", "R3"], r.stdout
        assert all(row[4] == "1.0.0" and row[-1] == "application" for row in rows), r.stdout
        sample = tmp_path / "rig" / "sample-leg-1.1.0.bin"
        assert str(sample) in out.read_text()  # the rig says what to write
        r = _flash("write", str(sample), "--legs", "L2,R3", "--no-progress", *bus, env=udp_env)
        assert r.returncode == 0, r.stdout + r.stderr
        r = _flash("info", "--legs", "L2,R3", *bus, env=udp_env)
        assert [ln.split()[4] for ln in r.stdout.splitlines()[1:]] == ["1.1.0", "1.1.0"], r.stdout
    finally:
        if p.poll() is None:
            _stop(p, out)


def test_a_rig_started_in_the_background_stops_on_sigint(tmp_path, udp_env):
    """A shell without job control (nohup ... &, a CI runner) starts its background jobs with
    SIGINT ignored, and Python then leaves it ignored: the rig sets its own handler, so that
    `kill -INT` stops it as Ctrl-C does (before, it ran on and the stop above timed out)."""
    p, out = _start_rig(tmp_path, udp_env, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    _stop(p, out)


def test_info_on_an_empty_bus_says_absent(udp_env):
    r = _flash("info", "--legs", "L1", "--interface", "udp_multicast", "--channel", GROUP, env=udp_env)
    assert r.returncode == 1 and "absent" in r.stdout


def test_version():
    from walknet_sim import package_version

    r = _flash("--version", env=os.environ)
    assert r.returncode == 0 and r.stdout.strip() == f"walknet-flash {package_version()}"
