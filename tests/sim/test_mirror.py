"""A walk and its mirror image in the simulator (start.mirror: the same stand with left and right
swapped). The controller is exactly mirror-symmetric (tests/firmware/test_mirror.c checks it bit
for bit on the ideal plant); the Box2D world is not quite, since its solver takes the contacts in
the order the legs were built (the mirrored run's joints differ by about 1 mrad after the first
tick). So the gaits must be mirrored within a step and a few hundredths of a cycle."""
from __future__ import annotations

from pathlib import Path

import pytest

from walknet_sim import scenario
from walknet_sim.simulation import run_scenario


def _walk(tmp_path: Path, seed: int, speed: float, mirror: bool) -> dict:
    sc = scenario.from_dict({"duration_s": 6.0, "speed_mps": speed, "output": {"video": False},
                             "timing": {"mode": "lockstep"}, "sensors": {"joint_noise_rad": 0.0},
                             "start": {"mode": "random", "seed": seed, "mirror": mirror}})
    return run_scenario(sc, tmp_path / f"{seed}-{speed}-{mirror}", pictures=False)


@pytest.mark.parametrize("seed,speed", [(1, 0.12), (2, 0.20)])
def test_a_walk_and_its_mirror_image(tmp_path: Path, seed: int, speed: float):
    a, b = _walk(tmp_path, seed, speed, False), _walk(tmp_path, seed, speed, True)
    for i in (1, 2, 3):
        assert abs(a["steps_per_leg"][f"L{i}"] - b["steps_per_leg"][f"R{i}"]) <= 1
        assert abs(a["steps_per_leg"][f"R{i}"] - b["steps_per_leg"][f"L{i}"]) <= 1
        # R relative to L in one run is L relative to R, 1 - phase, in the other
        pa = a["phase_contralateral"][f"R{i}/L{i}"]["phase"]
        pb = b["phase_contralateral"][f"R{i}/L{i}"]["phase"]
        assert abs(((pa + pb) % 1.0 + 0.5) % 1.0 - 0.5) < 0.05
    for side_a, side_b in (("L", "R"), ("R", "L")):
        for pair in ("1/{s}2", "2/{s}3"):
            key_a, key_b = side_a + pair.format(s=side_a), side_b + pair.format(s=side_b)
            assert abs(a["phase_ipsilateral"][key_a]["phase"] - b["phase_ipsilateral"][key_b]["phase"]) < 0.05


def test_the_mirrored_start_swaps_the_stands():
    from walknet_sim.start import mirrored, start_feet

    xs = start_feet("random", 7, -0.04, 0.04)
    assert mirrored(xs) == xs[3:] + xs[:3]
    with pytest.raises(scenario.ScenarioError, match=r"start\.mirror.*true or false"):
        scenario.from_dict({"start": {"mirror": 1}})
