"""The Makefile's face: `make help` lists every target, the build is quiet unless V=1, and
each target asks apt only for the package groups it needs (tools/setup-debian.sh)."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _make(*args: str) -> str:
    return subprocess.run(["make", "-C", str(ROOT), "--no-print-directory", *args], check=True,
                          capture_output=True, text=True).stdout


def _phony_targets() -> set[str]:
    names: set[str] = set()
    for f in [ROOT / "Makefile", *sorted((ROOT / "mk").glob("*.mk"))]:
        for line in f.read_text().splitlines():
            m = re.match(r"\.PHONY:\s*(.*)", line)
            if m:
                names.update(m.group(1).split())
    return names


def test_help_is_the_default_goal_and_lists_every_target():
    out = _make()
    assert out == _make("help")
    words = set(re.findall(r"[A-Za-z0-9_-]+", out))
    missing = sorted(_phony_targets() - words)
    assert not missing, f"make help does not list: {missing}"


def _setup_groups(target: str, tmp_path: Path) -> set[str]:
    """The groups tools/setup-debian.sh would be run with if nothing were installed yet."""
    out = _make("-B", "-n", f"BUILD={tmp_path}", target)
    return set(re.findall(r"tools/setup-debian\.sh (\w+)", out))


def test_make_sim_sets_up_only_the_sim_group(tmp_path):
    assert _setup_groups("sim", tmp_path) == {"sim"}


def test_each_target_adds_its_own_group(tmp_path):
    assert _setup_groups("board", tmp_path) == {"sim", "arm"}
    assert "lint" in _setup_groups("lint", tmp_path)
    assert "all" in _setup_groups("test", tmp_path)


def test_build_lines_are_quiet_unless_v1(tmp_path):
    obj = f"{tmp_path}/host/core/fixed.o"
    quiet = _make(f"BUILD={tmp_path}", obj)
    assert "  CC      firmware/core/fixed.c\n" in quiet
    assert "-c firmware/core/fixed.c" not in quiet
    Path(obj).unlink()
    loud = _make(f"BUILD={tmp_path}", obj, "V=1")
    assert re.search(r"-c firmware/core/fixed\.c -o ", loud)
    assert "  CC      firmware/core/fixed.c" not in loud
