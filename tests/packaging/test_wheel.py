"""`pip install ./host_sim` in a fresh virtual environment gives working walknet-sim and
walknet-flash commands, away from the checkout: the wheel carries the firmware's host
libraries (compiled by host_sim/setup.py), the DBC, the headers and their cdefs, so the
installed package needs neither the checkout nor a C compiler.

The install is the real one (build isolation: setuptools, cantools and cffi come from the
configured registry, as do the dependencies), pinned to requirements.txt through
PIP_CONSTRAINT so that pip's cache serves what the .venv already fetched. One venv per module."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from walknet_sim import __version__

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.packaging


def _clean_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("WALKNET_BUILD", "PYTHONPATH", "VIRTUAL_ENV")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fresh") / "venv"
    base = getattr(sys, "_base_executable", None) or "/usr/bin/python3"
    subprocess.run([base, "-m", "venv", str(d)], check=True)
    t0 = time.monotonic()
    r = subprocess.run([str(d / "bin" / "pip"), "install", "--quiet", str(ROOT / "host_sim")],
                       env=_clean_env(PIP_CONSTRAINT=str(ROOT / "requirements.txt")),
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    print(f"pip install ./host_sim into a fresh venv: {time.monotonic() - t0:.0f} s")
    return d


def _run(venv: Path, cmd: str, *args, cwd, timeout=120, **env):
    return subprocess.run([str(venv / "bin" / cmd), *args], cwd=cwd, env=_clean_env(**env), capture_output=True,
                          text=True, timeout=timeout)


def test_installed_package_is_not_the_checkout(venv, tmp_path):
    r = _run(venv, "python", "-c", "from walknet_sim import paths; print(paths.IN_CHECKOUT, paths.ROOT)", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    in_checkout, root = r.stdout.split()
    assert in_checkout == "False" and "site-packages" in root and not root.startswith(str(ROOT))


def test_versions_from_the_metadata(venv, tmp_path):
    for cmd in ("walknet-sim", "walknet-flash"):
        r = _run(venv, cmd, "--version", cwd=tmp_path)
        assert r.returncode == 0 and r.stdout.strip() == f"{cmd} {__version__}", r.stdout + r.stderr


def test_walknet_sim_runs_without_checkout_or_compiler(venv, tmp_path):
    r = _run(venv, "walknet-sim", "run", "--duration", "1", "--no-pictures", "--no-progress", "--out", "o",
             cwd=tmp_path, CC="/nonexistent/cc")
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["falls"] == 0 and s["frames_on_bus"] > 0
    assert (tmp_path / "o" / "can.log").stat().st_size > 0
    r = _run(venv, "walknet-sim", "sniff", "--log", "o/can.log", "--count", "3", cwd=tmp_path)
    assert r.returncode == 0 and len(r.stdout.splitlines()) >= 3, r.stdout + r.stderr


def test_walknet_flash_rig_and_info_installed(venv, tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        port = s.getsockname()[1]
    env = dict(CAN_CONFIG=json.dumps({"port": port}), CC="/nonexistent/cc")
    out = tmp_path / "rig.out"
    p = subprocess.Popen([str(venv / "bin" / "walknet-flash"), "rig"], cwd=tmp_path, env=_clean_env(**env),
                         stdout=out.open("w"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while "From another shell" not in out.read_text():
            assert p.poll() is None and time.monotonic() < deadline, out.read_text()
            time.sleep(0.1)
        r = _run(venv, "walknet-flash", "info", "--interface", "udp_multicast", "--channel", "239.74.163.2",
                 cwd=tmp_path, **env)
        assert r.returncode == 0, r.stdout + r.stderr
        assert [ln.split()[0] for ln in r.stdout.splitlines()[1:]] == ["L1", "L2", "L3", "R1", "R2", "R3"]
    finally:
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=20) == 0, out.read_text()
