"""Closed loop: the six unmodified firmware agents walk the Box2D body over the bus.

These are the proofs of issue 4 and of the paper's section 3: the gait emerges from the
local rules (tetrapod/wave when slow, tripod when fast), swing duration stays about
constant while stance duration falls with speed, the body follows the speed command,
nothing falls, the log alone tells the same story as the trace, and a run is
reproducible byte for byte.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from walknet_sim import analysis, scenario
from walknet_sim.firmware import Firmware
from walknet_sim.simulation import analyze_run, run_scenario

SLOW, MEDIUM, FAST = 0.05, 0.12, 0.25
SETTLE_S = 10.0  # the start transient left out of the gait measures


def _run(tmp: Path, name: str, **data) -> tuple[dict, Path]:
    data.setdefault("output", {"video": False})
    out = tmp / name
    summary = run_scenario(scenario.from_dict(data), out, pictures=False)
    assert summary["error"] is None
    return summary, out


@pytest.fixture(scope="module")
def flat_runs(tmp_path_factory):
    """60 s on flat ground at three speeds spread over the supported range, each from a
    seeded random start (the default stand is staggered like a tripod: no proof starts
    from the answer)."""
    tmp = tmp_path_factory.mktemp("flat")
    runs = {}
    for v in (SLOW, MEDIUM, FAST):
        summary, out = _run(tmp, f"v{v}", speed_mps=v, duration_s=60.0,
                            start={"mode": "random", "seed": 11})
        runs[v] = (summary, out, analysis.metrics_from_trace(out, skip_s=SETTLE_S))
    return runs


def test_speeds_span_the_supported_range():
    lo, hi = Firmware().speed_range()  # WN_SPEED_MIN/MAX of config.h
    assert (lo, hi) == pytest.approx((0.03, 0.25), abs=1e-4)
    assert lo <= SLOW < MEDIUM < FAST <= hi
    assert SLOW - lo < 0.25 * (hi - lo) and hi - FAST < 0.25 * (hi - lo)


@pytest.mark.parametrize("v", [SLOW, MEDIUM, FAST])
def test_walks_sixty_seconds_without_a_fall(flat_runs, v):
    summary, _, _ = flat_runs[v]
    assert summary["sim_time_s"] == pytest.approx(60.0)
    assert summary["falls"] == 0
    assert all(n >= 10 for n in summary["steps_per_leg"].values())


@pytest.mark.parametrize("v", [SLOW, MEDIUM, FAST])
def test_body_speed_follows_the_command(flat_runs, v):
    _, _, m = flat_runs[v]
    assert m["mean_body_speed_mps"] == pytest.approx(v, rel=0.15)


def test_slow_walking_is_tetrapod_or_wave(flat_runs):
    g = flat_runs[SLOW][2]["gait_fractions"]
    slow = g["tetrapod"] + g["wave"]
    assert slow > 0.5
    assert slow > 5 * g["tripod"]
    assert slow > g["other"] and slow > g["all_down"]


def test_fast_walking_is_tripod(flat_runs):
    m = flat_runs[FAST][2]
    g = m["gait_fractions"]
    assert g["tripod"] > 0.6
    assert g["tripod"] > max(v for k, v in g.items() if k != "tripod")
    assert m["tripod_coordination_strength"] > 0.6
    # contralateral neighbours alternate (phase 0.5) in a tripod
    for pair, p in m["phase_contralateral"].items():
        assert p["phase"] == pytest.approx(0.5, abs=0.1), pair


def test_medium_speed_is_tetrapod(flat_runs):
    g = flat_runs[MEDIUM][2]["gait_fractions"]
    assert g["tetrapod"] > 0.5


def test_swing_duration_constant_while_stance_duration_falls(flat_runs):
    swing = [flat_runs[v][2]["mean_swing_duration_s"] for v in (SLOW, MEDIUM, FAST)]
    stance = [flat_runs[v][2]["mean_stance_duration_s"] for v in (SLOW, MEDIUM, FAST)]
    assert max(swing) / min(swing) < 1.25
    assert stance[0] > stance[1] > stance[2]
    assert stance[0] > 3 * stance[2]
    # with a PEP threshold and a constant swing, period ~ Tsw + L / v (walknet-parameters.md)
    duty = [flat_runs[v][2]["mean_duty_factor"] for v in (SLOW, MEDIUM, FAST)]
    assert duty[0] > duty[1] > duty[2]


def test_can_log_alone_agrees_with_the_trace(flat_runs):
    _, out, _ = flat_runs[MEDIUM]
    report = analyze_run(out)
    assert report["agree"], report["disagreements"]
    assert report["common_ticks"] >= 5990


def test_same_arguments_give_a_byte_identical_can_log(tmp_path):
    a, out_a = _run(tmp_path, "a", duration_s=5.0, start={"mode": "random", "seed": 7})
    b, out_b = _run(tmp_path, "b", duration_s=5.0, start={"mode": "random", "seed": 7})
    assert (out_a / "can.log").read_bytes() == (out_b / "can.log").read_bytes()
    assert (out_a / "trace.csv").read_bytes() == (out_b / "trace.csv").read_bytes()
    # the summary (made from the run's memory) says what trace.csv and can.log say
    m = analysis.metrics_from_trace(out_a)
    for key in ("steps_per_leg", "gait_fractions", "swing_duration_s", "stance_duration_s",
                "tripod_coordination_strength", "body_distance_m"):
        assert a[key] == pytest.approx(m[key], abs=1e-6), key
    assert a["frames_on_bus"] == len((out_a / "can.log").read_text().splitlines())
    c, out_c = _run(tmp_path, "c", duration_s=5.0, start={"mode": "random", "seed": 8})
    assert (out_a / "can.log").read_bytes() != (out_c / "can.log").read_bytes()


def test_python_can_virtual_bus_gives_the_same_log(tmp_path):
    """The lockstep bus is only faster: on python-can's own virtual interface the frames
    and their order are the same. (In lockstep by name: asynchronously, walknet-sim carries
    frames in bus time and virtual delivers them as they are sent, so the logs differ.)"""
    lock = {"mode": "lockstep"}
    _, out_a = _run(tmp_path, "sim", duration_s=3.0, timing=lock)
    _, out_b = _run(tmp_path, "virtual", duration_s=3.0, bus={"interface": "virtual"}, timing=lock)
    assert (out_a / "can.log").read_bytes() == (out_b / "can.log").read_bytes()


@pytest.mark.parametrize("start,v", [("same-x", SLOW), ("same-x", MEDIUM), ("same-x", 0.16),
                                     ("same-x", 0.20), ("same-x", FAST), ("random", 0.08),
                                     ("random", FAST)])
def test_any_start_reaches_the_gait(tmp_path, start, v):
    """Fig 7b: contralateral legs starting at the same x (they reach their PEP together)
    and random starts find the normal coordination after a few steps, at every speed:
    contralateral neighbours alternate instead of stepping together, and the gait is
    the one of its speed (slow: tetrapod/wave, fast: tripod, between: the two mixed)."""
    _, out = _run(tmp_path, start, duration_s=25.0, speed_mps=v, start={"mode": start, "seed": 5})
    m = analysis.metrics_from_trace(out, skip_s=SETTLE_S)
    g = m["gait_fractions"]
    assert g["other"] < 0.1
    for pair, p in m["phase_contralateral"].items():
        assert 0.25 < p["phase"] < 0.75, pair  # alternating, not in phase
    if v <= 0.08:
        assert g["tetrapod"] + g["wave"] > 0.8
    elif v >= FAST:
        assert g["tripod"] > 0.6
    else:
        assert g["tetrapod"] + g["tripod"] > 0.6


def test_coordination_recovers_after_a_held_leg(tmp_path):
    """Fig 7a: the right middle leg is held early in a power stroke (its servos do not
    follow the controller for 0.5 s); the normal coordination is regained right after:
    the gait and R2's phase against its neighbours return to those of the free walk."""
    base, out0 = _run(tmp_path, "free", duration_s=20.0, speed_mps=MEDIUM)
    s0 = analysis.as_series(out0)
    r2 = analysis.LEGS.index("R2")
    td = [k for k in range(1, s0.n) if s0.t[k] > 8.0 and s0.swing[r2, k - 1] and not s0.swing[r2, k]][0]
    t_hold = float(s0.t[td]) + 0.05  # in the power stroke, well before the PEP
    held, out1 = _run(tmp_path, "held", duration_s=20.0, speed_mps=MEDIUM,
                      perturbation=[{"leg": "R2", "t_s": t_hold, "duration_s": 0.5}])
    assert held["falls"] == 0
    s1 = analysis.as_series(out1)
    k0, k1 = int(round(t_hold / 0.01)), int(round((t_hold + 0.5) / 0.01))
    assert not s1.swing[r2, k0:k1].any(), "R2 should stay in its power stroke while held"
    assert (s1.swing != s0.swing).any(), "the perturbation changed nothing"
    after = t_hold + 0.5 + 2.0
    m0 = analysis.metrics_from_series(s0.window(after, None))
    m1 = analysis.metrics_from_series(s1.window(after, None))
    for gait in ("tripod", "tetrapod", "wave"):
        assert m1["gait_fractions"][gait] == pytest.approx(m0["gait_fractions"][gait], abs=0.1), gait
    assert m1["phase_contralateral"]["R2/L2"]["phase"] == pytest.approx(
        m0["phase_contralateral"]["R2/L2"]["phase"], abs=0.1)


def test_a_released_leg_goes_on_at_the_commanded_speed(tmp_path):
    """A leg held for 1 s in its power stroke at 0.22 m/s: once free, its foot goes on from
    where it was at about the commanded speed. Without the bound on the power-stroke target
    (movement.max_lead) the target integrated on through the hold, 0.22 m behind the foot,
    and the released leg struck back at about 0.6 m/s, past its PEP, whatever rule 1 said."""
    v, hold = 0.22, 1.0
    _, out0 = _run(tmp_path, "free", duration_s=10.0, speed_mps=v)
    s0 = analysis.as_series(out0)
    l1 = analysis.LEGS.index("L1")
    td = [k for k in range(1, s0.n) if s0.t[k] > 8.0 and s0.swing[l1, k - 1] and not s0.swing[l1, k]][0]
    t_hold = round(float(s0.t[td]) + 0.03, 2)  # early in a power stroke: the PEP cannot pass the foot
    held, out = _run(tmp_path, "held", duration_s=t_hold + hold + 1.5, speed_mps=v,
                     perturbation=[{"leg": "L1", "t_s": t_hold, "duration_s": hold}])
    assert held["falls"] == 0
    s = analysis.as_series(out)
    k0, k1 = int(round((t_hold + hold) / s.dt)), int(round((t_hold + hold + 0.2) / s.dt))
    assert not s.swing[l1, k0 - 5:k0].any(), "L1 should be in its power stroke at the release"
    stance = ~s.swing[l1, k0:k1]
    speed = -np.diff(s.foot_x[l1, k0:k1])[stance[1:]] / s.dt
    assert speed.size >= 4  # a few ticks of power stroke: rule 2 may have put its PEP near the foot
    assert speed.max() < 2.0 * v, f"released foot moved back at {speed.max():.2f} m/s"


@pytest.mark.parametrize("terrain", [
    {"kind": "irregular", "seed": 3, "amplitude_m": 0.01},
    {"kind": "obstacle", "x_m": 0.5, "height_m": 0.03, "length_m": 0.15},
    {"kind": "obstacle", "x_m": 0.5, "height_m": 0.03, "length_m": 0.15, "side": "left"},
    {"kind": "step", "x_m": 0.5, "height_m": 0.02},
])
def test_walks_over_uneven_ground(tmp_path, terrain):
    summary, _ = _run(tmp_path, terrain["kind"], duration_s=20.0, speed_mps=MEDIUM, terrain=terrain)
    assert summary["falls"] == 0
    assert summary["body_distance_m"] > 0.8 * MEDIUM * 20.0  # it got past the feature


@pytest.mark.parametrize("mode", ["lockstep", "async"])
@pytest.mark.parametrize("at_tick", [150, 1])
def test_a_crashed_run_keeps_its_logs(tmp_path, monkeypatch, at_tick, mode):
    import json

    from walknet_sim import plant as plant_mod

    calls = {"n": 0}
    step = plant_mod.Plant._physics_step
    # the first physics step of control tick at_tick - 1 (5 steps of 2 ms to a tick)

    def failing(self, targets, q):
        calls["n"] += 1
        if calls["n"] == 5 * (at_tick - 1) + 1:
            raise RuntimeError("physics exploded")
        step(self, targets, q)

    monkeypatch.setattr(plant_mod.Plant, "_physics_step", failing)
    out = tmp_path / "crash"
    summary = run_scenario(scenario.from_dict({"duration_s": 5.0, "output": {"video": False},
                                               "timing": {"mode": mode}}), out)
    assert "physics exploded" in summary["error"]
    lines = (out / "trace.csv").read_text().splitlines()
    assert len(lines) == 1 + at_tick * 6  # header and every tick that ran
    log = (out / "can.log").read_text().splitlines()
    # lockstep: the frames of every tick that ran; async: of every leg's ticks before the
    # physics stopped at (at_tick - 1) x 10 ms (a leg's first tick is at its phase)
    assert len(log) >= (at_tick if mode == "lockstep" else at_tick - 1) * 6
    assert all(float(line.split(")")[0][1:]) <= at_tick * 0.01 for line in log)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["error"] == summary["error"]
    assert on_disk["sim_time_s"] == pytest.approx((at_tick - 1) * 0.01)
    for name in ("robot.json", "terrain.json", "scenario.json"):
        assert (out / name).stat().st_size > 0, name
