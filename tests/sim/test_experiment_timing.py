"""Experiment 7 (tools/experiments/timing.py, docs/timing.md): the paper's results hold on six
clocks. Its key properties on a small sweep: the gait of each speed is the gait of lockstep at
the realistic and the stress setting, and a lossy bus on six clocks walks the gait without loss."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools" / "experiments"))

import common  # noqa: E402  (tools/experiments)
from walknet_sim import scenario  # noqa: E402
from walknet_sim.simulation import run_scenario  # noqa: E402

CLASSES = ("wave", "tetrapod", "tripod")
# One 12 s run per setting, measured after 4 s: a single start's gait shares move by about 0.1
# from seed to seed (docs/experiments.md section 2), so a single run is held to 0.15 here and the
# experiment's 0.05 applies to its means over many starts.
SINGLE_RUN_TOL = 0.15


def _walk(tmp: Path, setting: str, v: float, **extra) -> dict:
    data = dict({"duration_s": 12.0, "speed_mps": v, "output": {"video": False, "settle_s": 4.0},
                 "start": {"mode": "random", "seed": 2}, "timing": common.timing_table(setting)}, **extra)
    s = run_scenario(scenario.from_dict(data), tmp / f"{setting}-{v}-{len(extra)}", pictures=False)
    assert s["error"] is None
    return s


@pytest.mark.parametrize("v", [0.05, 0.25])
def test_the_gait_of_each_speed_is_the_gait_of_lockstep_on_six_clocks(tmp_path, v):
    runs = {t: _walk(tmp_path, t, v) for t in ("lockstep", "realistic", "stress")}
    ref = runs["lockstep"]["gait_fractions"]
    dominant = max(CLASSES, key=ref.get)
    assert dominant in (("wave", "tetrapod") if v < 0.1 else ("tripod",)), ref  # the paper's gaits
    for t, s in runs.items():
        assert s["falls"] == 0, t
        g = s["gait_fractions"]
        assert max(CLASSES, key=g.get) == dominant, (t, g, ref)
        assert all(abs(g[c] - ref[c]) <= SINGLE_RUN_TOL for c in CLASSES), (t, g, ref)
    # the clocks were what the settings say
    stress = runs["stress"]["timing"]["nodes"]
    assert max(abs(n["drift_ppm"]) for n in stress.values()) > 5_000
    assert max(abs(n["drift_ppm"]) for n in runs["realistic"]["timing"]["nodes"].values()) <= 50


def test_ten_percent_loss_on_six_clocks_walks_the_gait_without_loss(tmp_path):
    clean = _walk(tmp_path, "stress", 0.25)
    lossy = _walk(tmp_path, "stress", 0.25, fault=[{"kind": "loss", "p": 0.1}])
    assert lossy["falls"] == 0
    lost = sum(n["lost"] for n in lossy["faults"]["nodes"].values())
    assert lost > 0.05 * 6 * lossy["frames_on_bus"]
    a, b = clean["gait_fractions"], lossy["gait_fractions"]
    assert max(CLASSES, key=a.get) == max(CLASSES, key=b.get) == "tripod", (a, b)
    assert abs(clean["tripod_coordination_strength"] - lossy["tripod_coordination_strength"]) <= SINGLE_RUN_TOL
