"""Every scenario a user is shown runs as shown: the ```toml blocks of docs/ and README.md and
every file of scenarios/, through `walknet-sim run --scenario` and through `walknet-sim sweep`
(a one-row sweep whose [base] is that scenario), each shortened to just past its last event."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import pytest

from walknet_sim import cli, scenario
from walknet_sim.sweep import Sweep, read_rows

ROOT = Path(__file__).resolve().parents[2]
SWEEP_KEYS = {"base", "grid", "random"}


def _blocks() -> list[tuple[str, str]]:
    out = []
    for f in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = f.read_text()
        for m in re.finditer(r"```toml\n(.*?)```", text, re.S):
            line = text[:m.start()].count("\n") + 1
            out.append((f"{f.relative_to(ROOT)}:{line}", m.group(1)))
    return out


BLOCKS = _blocks()
SCENARIO_BLOCKS = [(name, t) for name, t in BLOCKS if not SWEEP_KEYS & set(tomllib.loads(t))]
SWEEP_BLOCKS = [(name, t) for name, t in BLOCKS if SWEEP_KEYS & set(tomllib.loads(t))]
FILES = sorted((ROOT / "scenarios").glob("*.toml"))
EXAMPLES = [pytest.param(t, id=name) for name, t in SCENARIO_BLOCKS] + \
           [pytest.param(f.read_text(), id=f"scenarios/{f.name}") for f in FILES]


def test_the_examples_are_found():
    assert len(SCENARIO_BLOCKS) >= 5 and len(FILES) >= 15 and SWEEP_BLOCKS


def _short(sc: scenario.Scenario) -> float:
    """A duration just past the scenario's last event (perturbation, fault, picture window)."""
    w0, w1 = sc.output.frames_window_s
    ends = [1.0, sc.output.settle_s + 1.0, w1 if w1 > w0 else 0.0]
    ends += [p.t_s + p.duration_s for p in sc.perturbation]
    ends += [f.t_s + (f.duration_s or 0.0) for f in sc.fault]
    return min(sc.duration_s, round(max(ends) + 0.5, 2))


def _toml(v) -> str:
    """A value as an inline TOML value (tables inline, keys quoted)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


@pytest.mark.parametrize("text", EXAMPLES)
def test_an_example_runs_and_sweeps(tmp_path, text, capsys):
    f = tmp_path / "example.toml"
    f.write_text(text)
    sc = scenario.load(f)
    assert scenario.from_dict(sc.to_dict()) == sc  # scenario.json gives the same scenario back
    duration = _short(sc)

    out = tmp_path / "run"
    rc = cli.main(["run", "--scenario", str(f), "--duration", str(duration), "--no-video",
                   "--no-progress", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["error"] is None and summary["warnings"] == [], summary["warnings"]
    assert (out / "gait.png").exists()
    # scenario.json of the run is a scenario file of the same run
    as_run = sc.to_dict()
    as_run["duration_s"], as_run["output"]["video"] = duration, False
    assert scenario.load(out / "scenario.json") == scenario.from_dict(as_run)

    base = tomllib.loads(text)
    base["duration_s"] = duration
    sw = tmp_path / "sweep.toml"
    sw.write_text(f"base = {_toml(base)}\n")
    rc = cli.main(["sweep", str(sw), "--out", str(tmp_path / "sweep"), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 0, err
    rows = read_rows(tmp_path / "sweep")
    assert len(rows) == 1 and rows[0]["error"] is None, rows
    # the same scenario: the same run
    assert rows[0]["frames_on_bus"] == summary["frames_on_bus"]
    assert rows[0]["body_distance_m"] == pytest.approx(summary["body_distance_m"], abs=1e-9)


@pytest.mark.parametrize("text", [pytest.param(t, id=n) for n, t in SWEEP_BLOCKS])
def test_a_sweep_example_is_a_valid_sweep(text):
    assert Sweep(tomllib.loads(text)).runs
