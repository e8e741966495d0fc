"""The key property of each experiment of docs/experiments.md (2-6), asserted on a small
sweep through the same sweep engine and the same helpers as the experiment scripts
(tools/experiments/). Experiment 1 has tests/sim/test_experiment_oscillators.py."""
from __future__ import annotations

import math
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
    """R3 held 0.6 s late in its power stroke (at 0.8 of it, placed in the free walk as
    experiment 3 places it) at 0.06 m/s from start seed 4, a hold of experiment 3: its return
    stroke falls due during the hold. It keeps trying, holds R2 back (rule 1) and swings when
    it is let go, before R2, coordinated at its first step. When a held leg gave its return
    stroke up after 300 ms, R2 went first and R3 took 3. In lockstep, so that the free walk that
    places the hold is the same on every machine and version of the clocks: on six clocks the
    same seed places the hold elsewhere in the cycle (at 8.94 s instead of 10.22 s), where a
    neighbour must lift as R3 is let go, R3 gives way and takes 3 steps; experiment 3 counts
    such holds at full size (docs/experiments.md section 3, docs/timing.md)."""
    import numpy as np
    from walknet_sim import analysis, recovery, scenario
    from walknet_sim.recorder import LEGS
    from walknet_sim.simulation import run_scenario

    data = {"duration_s": 24.0, "speed_mps": 0.06, "output": QUIET, "start": {"mode": "random", "seed": 4},
            "timing": {"mode": "lockstep"}}
    run_scenario(scenario.from_dict(dict(data)), tmp_path / "free", pictures=False)
    t_s = perturbation.hold_start(perturbation.stance_phases(tmp_path / "free", "R3", 8.0), 0.8)
    hold = {"leg": "R3", "t_s": t_s, "duration_s": 0.6}
    summary = run_scenario(scenario.from_dict(dict(data, perturbation=[hold])), tmp_path, pictures=False)
    assert summary["falls"] == 0
    assert summary["recovery"][0]["recovery_steps"] == 1
    s = analysis.as_series(tmp_path)
    release = hold["t_s"] + hold["duration_s"]
    held = (s.t >= hold["t_s"]) & (s.t < release)
    assert np.any(s.swing[LEGS.index("R3")][held] > 0)  # its return stroke fell due while it was held
    r3 = analysis.leg_events(s.swing[LEGS.index("R3")])
    r2 = analysis.leg_events(s.swing[LEGS.index("R2")])
    r3_down = s.t[r3.td][s.t[r3.td] >= release][0]     # the held leg's swing ends after the release
    assert r3_down - release < 0.5                     # one swing from where it was held
    # R2 waits for it: no lift-off of R2 during the hold or R3's swing, but for the last
    # 30 ms of that swing (the lowering), which the measure does not count as an overlap
    r2_up = s.t[r2.lo][s.t[r2.lo] >= hold["t_s"]][0]
    assert r2_up >= r3_down - recovery.OVERLAP_TOLERANCE_S, (r2_up, r3_down)


def test_a_swing_that_hurries_stops_the_delay_of_a_long_hold_from_going_round(tmp_path):
    """L2 held 1.0 s late in its power stroke (at 0.8, placed as experiment 3 places it) at
    0.22 m/s from start seed 1. Released, L2 and R2 are both overdue, and R2, held back at its
    most posterior PEP, has to lift during L2's swing; without the hurry (hurry_max 1) that
    delay goes on round the robot (L1-R1, then L1-L2 overlap) and L2 needs 3 steps. With it
    the swings that a neighbour at its limit waits for land sooner: fewer overlaps after the
    release, and L2 is back within 2 steps."""
    from walknet_sim import analysis, recovery, scenario
    from walknet_sim.simulation import run_scenario

    got = {}
    for hurry_max in (1.0, None):
        # the case as it was found, in lockstep (on six clocks the same seed is another walk)
        data = {"duration_s": 18.0, "speed_mps": 0.22, "output": QUIET, "start": {"mode": "random", "seed": 1},
                "timing": {"mode": "lockstep"}}
        if hurry_max is not None:
            data["controller"] = {"movement": {"hurry_max": hurry_max}}
        out = tmp_path / str(hurry_max)
        run_scenario(scenario.from_dict(dict(data)), out / "free", pictures=False)
        t_s = perturbation.hold_start(perturbation.stance_phases(out / "free", "L2", 8.0), 0.8)
        hold = {"leg": "L2", "t_s": t_s, "duration_s": 1.0}
        summary = run_scenario(scenario.from_dict(dict(data, perturbation=[hold])), out, pictures=False)
        assert summary["falls"] == 0
        after = [o for o in recovery.neighbour_overlaps(analysis.as_series(out)) if o[0] > t_s + 1.0]
        got[hurry_max] = (summary["recovery"][0]["recovery_steps"], len(after))
    (plain, plain_overlaps), (hurried, hurried_overlaps) = got[1.0], got[None]
    assert plain == 3, got
    assert hurried is not None and hurried <= 2, got
    assert hurried_overlaps < plain_overlaps, got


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
    # the goal, 95 %, of these 10: all of them
    assert len(ok) >= math.ceil(0.95 * len(rows)), [(r["start.seed"], r["steps_to_regular"], r["falls"]) for r in rows]


def test_a_start_that_ties_the_contralateral_pairs_is_parted_by_rule1_one_tick_ahead(tmp_path):
    """The same-x start (Fig 7b): the left and right agents are identical, so from the same x
    the contralateral legs reach their PEPs in the same ticks, and each sees the other's state
    of the tick before. Without rule 1 one tick ahead (r1_yield = 0) the pairs part only slowly
    (at 0.25 m/s not within 5 steps); with it the walk is regular within 5 steps and sooner.
    (The random start of experiment 4 that first showed the tie, seed 99 at 0.05 m/s, no
    longer ties with the faster swing of the hurry's version.) In lockstep by name: a tie in
    one tick is what lockstep time makes; on six clocks the legs' phases part the pairs
    (docs/timing.md)."""
    rows = _rows({"base": {"duration_s": 20.0, "speed_mps": 0.25, "output": QUIET, "start": {"mode": "same-x"},
                           "timing": {"mode": "lockstep"}},
                  "grid": {"controller.coordination.r1_yield": [0, 1]}}, tmp_path)
    by = {r["controller.coordination.r1_yield"]: r for r in rows}
    assert not starts.success(by[0]), by[0]["steps_to_regular"]
    assert starts.success(by[1]), by[1]["steps_to_regular"]
    assert by[1]["steps_to_regular"] < by[0]["steps_to_regular"]
    assert by[1]["phase_contralateral.R1/L1.phase"] == pytest.approx(0.5, abs=0.1)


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


def test_beside_an_obstacle_under_one_side_no_leg_hangs(tmp_path):
    """The issue's case: an obstacle under the left legs only, where a return stroke whose foot
    cannot leave the ground used to go on for seconds. It now gives up after 300 ms once the
    foot has moved (docs/firmware.md), so no return stroke keeps its ground contact for half
    a second, and the robot gets past."""
    terrain = {"kind": "obstacle", "height_m": 0.04, "side": "left", "seed": 4}
    rows = _rows({"base": {"duration_s": 15.0, "speed_mps": 0.12, "output": QUIET, "start": {"seed": 4},
                           "terrain": terrain}, "grid": {"speed_mps": [0.12]}}, tmp_path)
    assert ground.passed(rows[0], terrain), rows[0]
    assert 0.0 < rows[0]["hanging_swing_s"] < 0.5, rows[0]["hanging_swing_s"]


def test_ground_seeds_are_different_starts_of_the_same_obstacle(tmp_path):
    """The seeds of experiment 5 must be different runs: an obstacle does not use the terrain
    seed, so each seed is also the start stand's (the two runs used to be copies)."""
    ex = {"obstacle_height_m": [0.03], "seeds": [1, 2]}
    sweeps = ground.sweeps({"duration_s": 6.0, "speed_mps": 0.12, "output": QUIET}, ex)
    assert [(seed, sw["base"]["start"]["seed"], sw["grid"]["terrain"][0]["seed"]) for seed, sw in sweeps] == \
        [(1, 1, 1), (2, 2, 2)]
    rows = [_rows(sw, tmp_path / f"s{seed}")[0] for seed, sw in sweeps]
    assert rows[0]["body_distance_m"] != rows[1]["body_distance_m"]


def test_ground_limits_every_seed_and_half_the_seeds_stop_at_the_first_height_below_their_share():
    """A limit holds at a height only if it held at every lower one: a lucky pass above a
    failure does not raise it, and half the seeds is a share, not a count."""
    per_h = [{"height_m": h, "runs": n, "passed": k} for h, n, k in
             [(0.01, 4, 4), (0.02, 4, 3), (0.03, 4, 4), (0.04, 4, 2), (0.05, 4, 1), (0.06, 4, 4), (0.07, 3, 1)]]
    assert ground._largest_held(per_h, 1.0) == 0.01
    assert ground._largest_held(per_h, 0.5) == 0.04
    assert ground._largest_held([{"height_m": 0.01, "runs": 4, "passed": 1}], 0.5) is None
    assert ground._largest_held([{"height_m": 0.01, "runs": 0, "passed": 0}], 0.5) is None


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
