"""The key property of each experiment of docs/experiments.md (2-6), asserted on a small
sweep through the same sweep engine and the same helpers as the experiment scripts
(tools/experiments/). Experiment 1 has tests/sim/test_experiment_oscillators.py."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from walknet_sim.sweep import Sweep, run_sweep

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools" / "experiments"))
import ground  # noqa: E402
import perturbation  # noqa: E402
import starts  # noqa: E402

QUIET = {"video": False}


def _rows(spec: dict, out: Path) -> list[dict]:
    rows = run_sweep(Sweep(spec), out, workers=2, progress=False)
    assert all(r.get("error") is None for r in rows), [r.get("error") for r in rows]
    return rows


def test_gait_against_speed_stance_shortens_swing_stays_tripod_at_speed(tmp_path):
    rows = {r["speed_mps"]: r for r in _rows({"base": {"duration_s": 14.0, "output": dict(QUIET, settle_s=6.0)},
                                              "grid": {"speed_mps": [0.08, 0.25]}}, tmp_path)}
    slow, fast = rows[0.08], rows[0.25]
    assert fast["mean_stance_duration_s"] < 0.5 * slow["mean_stance_duration_s"]
    assert fast["mean_swing_duration_s"] == pytest.approx(slow["mean_swing_duration_s"], rel=0.2)
    assert fast["mean_duty_factor"] < slow["mean_duty_factor"]
    assert fast["gait_fractions.tripod"] > 0.6 > slow["gait_fractions.tripod"]
    assert slow["gait_fractions.tetrapod"] + slow["gait_fractions.wave"] > 0.6
    assert fast["falls"] == slow["falls"] == 0


def test_a_held_middle_leg_is_coordinated_again_within_two_steps(tmp_path):
    """Fig 7a: R2 held in its power stroke, at a slow and a fast speed."""
    holds = [[{"leg": "R2", "t_s": 8.0, "duration_s": 0.5}]]
    for v in (0.08, 0.22):
        (r,) = _rows({"base": {"duration_s": 18.0, "speed_mps": v, "output": QUIET},
                      "grid": {"perturbation": holds}}, tmp_path / f"v{v}")
        assert r["falls"] == 0
        assert r["max_recovery_steps"] is not None and r["max_recovery_steps"] <= 2, v


def test_a_leg_held_as_its_return_stroke_falls_due_swings_first_when_let_go(tmp_path):
    """R3 held 0.6 s late in its power stroke (at 0.8 of it) at 0.06 m/s from start seed 4, a
    hold of experiment 3: its return stroke falls due during the hold. It keeps trying, holds
    R2 back (rule 1) and swings when it is let go, before R2, coordinated at its first step.
    When a held leg gave its return stroke up after 300 ms, R2 went first and R3 took 3."""
    import numpy as np
    from walknet_sim import analysis, scenario
    from walknet_sim.recorder import LEGS
    from walknet_sim.simulation import run_scenario

    hold = {"leg": "R3", "t_s": 9.53, "duration_s": 0.6}
    data = {"duration_s": 24.0, "speed_mps": 0.06, "output": QUIET, "start": {"mode": "random", "seed": 4},
            "perturbation": [hold]}
    summary = run_scenario(scenario.from_dict(data), tmp_path, pictures=False)
    assert summary["falls"] == 0
    assert summary["recovery"][0]["recovery_steps"] == 1
    s = analysis.as_series(tmp_path)
    release = hold["t_s"] + hold["duration_s"]
    r3 = analysis.leg_events(s.swing[LEGS.index("R3")])
    r2 = analysis.leg_events(s.swing[LEGS.index("R2")])
    r3_down = s.t[r3.td][s.t[r3.td] >= release][0]     # the held leg's swing ends after the release
    assert r3_down - release < 0.5                     # one swing from where it was held
    r2_up = s.t[r2.lo][s.t[r2.lo] >= hold["t_s"]][0]   # R2 waits for it
    assert r2_up >= r3_down, (r2_up, r3_down)
    assert np.sum((s.t[r2.lo] > hold["t_s"]) & (s.t[r2.lo] < r3_down)) == 0


def test_the_control_finds_an_undisturbed_walk_coordinated_at_its_first_step(tmp_path):
    """Experiment 3's control: the recovery measure at the placements of holds in a walk
    that was not held finds every leg coordinated at once (else the table would count what
    the walk does anyway); on a held run it gives what the run's own summary gives."""
    from walknet_sim import scenario
    from walknet_sim.simulation import run_scenario

    base = {"duration_s": 16.0, "speed_mps": 0.22, "output": QUIET}
    run_scenario(scenario.from_dict(dict(base)), tmp_path / "free", pictures=False)
    placements = [(leg, t, hold) for leg in ("L1", "R2", "L3") for t in (8.0, 8.3) for hold in (0.3, 1.0)]
    assert perturbation.control_steps(tmp_path / "free", placements) == [1] * len(placements)
    held = [{"leg": "R2", "t_s": 8.0, "duration_s": 1.0}]
    summary = run_scenario(scenario.from_dict(dict(base, perturbation=held)), tmp_path / "held", pictures=False)
    (rec,) = summary["recovery"]
    assert perturbation.control_steps(tmp_path / "held", [("R2", 8.0, 1.0)]) == [rec["recovery_steps"]]


def test_each_set_of_holds_walks_from_its_own_random_start():
    """Experiment 3 places its holds in the free walk of every start seed of `start_seeds`:
    the seed goes into the base scenario's start table, the other start keys stay, the base
    itself is not changed, and no seed (None) leaves the base's own start."""
    from walknet_sim import scenario

    base = {"duration_s": 24.0, "start": {"mode": "random"}}
    seeded = perturbation.seeded_base(base, 2)
    assert scenario.from_dict(seeded).start == scenario.Start(mode="random", seed=2)
    assert base == {"duration_s": 24.0, "start": {"mode": "random"}}
    assert perturbation.seeded_base(base, None) == base
    assert scenario.from_dict(perturbation.seeded_base({"duration_s": 24.0}, 3)).start.seed == 3


def test_random_starts_become_regular_within_five_steps(tmp_path):
    """Fig 7b: seeded random starts at a fast speed (the hardest for contralateral pairs)."""
    rows = _rows({"base": {"duration_s": 12.0, "speed_mps": 0.25, "output": QUIET},
                  "grid": {"start.seed": list(range(101, 111))}}, tmp_path)
    ok = [r for r in rows if starts.success(r)]
    assert len(ok) >= 9, [(r["start.seed"], r["steps_to_regular"], r["falls"]) for r in rows]


def test_a_start_that_ties_the_contralateral_pairs_is_parted_by_rule1_one_tick_ahead(tmp_path):
    """The start that experiment 4 found (seed 99 at 0.05 m/s): both hind legs lift in the
    same tick, and without rule 1 one tick ahead (r1_yield = 0) every contralateral pair then
    stays in phase for the whole run; with it the walk is regular within 5 steps."""
    rows = _rows({"base": {"duration_s": 20.0, "speed_mps": 0.05, "output": QUIET,
                           "start": {"mode": "random", "seed": 99}},
                  "grid": {"controller.coordination.r1_yield": [0, 1]}}, tmp_path)
    by = {r["controller.coordination.r1_yield"]: r for r in rows}
    assert not starts.success(by[0]), by[0]["steps_to_regular"]
    assert starts.success(by[1]), by[1]["steps_to_regular"]
    assert by[1]["phase_contralateral.R3/L3.phase"] == pytest.approx(0.5, abs=0.1)


def test_ground_a_low_obstacle_is_crossed_and_one_above_the_hips_is_not(tmp_path):
    out = {}
    for h in (0.03, 0.15):
        terrain = {"kind": "obstacle", "height_m": h}
        (r,) = _rows({"base": {"duration_s": 12.0, "speed_mps": 0.12, "output": QUIET, "terrain": terrain}},
                     tmp_path / f"h{h}")
        out[h] = (r, terrain)
    assert ground.passed(*out[0.03])
    assert not ground.passed(*out[0.15])  # higher than the hips: it cannot get past
    assert (out[0.03][0]["hanging_swing_s"] or 0.0) < 0.5


def test_ground_seeds_are_different_starts_of_the_same_obstacle(tmp_path):
    """The seeds of experiment 5 must be different runs: an obstacle does not use the terrain
    seed, so each seed is also the start stand's (the two runs used to be copies)."""
    ex = {"obstacle_height_m": [0.03], "seeds": [1, 2]}
    sweeps = ground.sweeps({"duration_s": 6.0, "speed_mps": 0.12, "output": QUIET}, ex)
    assert [(seed, sw["base"]["start"]["seed"], sw["grid"]["terrain"][0]["seed"]) for seed, sw in sweeps] == \
        [(1, 1, 1), (2, 2, 2)]
    rows = [_rows(sw, tmp_path / f"s{seed}")[0] for seed, sw in sweeps]
    assert rows[0]["body_distance_m"] != rows[1]["body_distance_m"]


def test_param_map_without_contralateral_rules_2_and_3_the_tripod_weakens(tmp_path):
    """Experiment 6's map with the contralateral rule 1 (an addition to the paper) switched
    off, so that the paper's contralateral influences 2 and 3 are all that couples the sides."""
    rows = _rows({"base": {"duration_s": 12.0, "speed_mps": 0.25, "output": dict(QUIET, settle_s=4.0),
                           "controller": {"coordination.r1_contra": 0.0}},
                  "grid": {"controller.coordination.r2_contra": [0.0, 0.4],
                           "controller.coordination.r3_contra": [0.0]}}, tmp_path)
    off = next(r for r in rows if r["controller.coordination.r2_contra"] == 0.0)
    on = next(r for r in rows if r["controller.coordination.r2_contra"] == 0.4)
    assert on["tripod_coordination_strength"] > off["tripod_coordination_strength"] + 0.3
