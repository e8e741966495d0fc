"""Legs configured differently walk as coordinated as identical ones: no rule assumes that a
neighbour has this leg's configuration. Each leg here has its own most posterior PEP
(coordination.pep_min_x from -0.054 to -0.066 m, against -0.060 for all); what the give-up and
the hurry need to know of it comes in the neighbour's own frame (HELD_BACK; the unit test
test_held_back_is_the_senders_own of tests/firmware/test_coordination.c checks the rule itself).
A random start, then L2 held for 1 s at 8 s, slow and fast."""
from __future__ import annotations

from pathlib import Path

import pytest

from walknet_sim import scenario
from walknet_sim.simulation import run_scenario

LIMITS = {"L1": -0.054, "L2": -0.066, "L3": -0.056, "R1": -0.064, "R2": -0.055, "R3": -0.065}


def _walk(tmp_path: Path, name: str, speed: float, controller: dict) -> dict:
    sc = scenario.from_dict({"duration_s": 14.0, "speed_mps": speed, "output": {"video": False},
                             "timing": {"mode": "lockstep"}, "start": {"mode": "random", "seed": 1},
                             "controller": controller,
                             "perturbation": [{"leg": "L2", "t_s": 8.0, "duration_s": 1.0}]})
    return run_scenario(sc, tmp_path / f"{name}-{speed}", pictures=False)


@pytest.mark.parametrize("speed", [0.06, 0.22])
def test_legs_with_their_own_limits_walk_as_identical_ones(tmp_path: Path, speed: float):
    same = _walk(tmp_path, "same", speed, {})
    varied = _walk(tmp_path, "varied", speed, {leg: {"coordination": {"pep_min_x": v}}
                                                for leg, v in LIMITS.items()})
    assert varied["falls"] == 0
    assert varied["max_recovery_steps"] is not None and varied["max_recovery_steps"] <= 2
    for cls in ("wave", "tetrapod", "tripod"):
        assert abs(varied["gait_fractions"][cls] - same["gait_fractions"][cls]) < 0.10, cls
    assert abs(varied["tripod_coordination_strength"] - same["tripod_coordination_strength"]) < 0.05
