"""Tick clocks from a CAN log (walknet_sim.tickclock): on synthetic candump -L logs whose
nodes have known periods, phases, jitter and lost frames, and on a real lockstep run.

Tolerances (each test says which): with N ticks and jitter sd s the slope's own sd is about
s * sqrt(12) / N^1.5 and the intercept's 2 s / sqrt(N); the logs are stamped to 1 us
(candump -L's six decimals), which adds 0.29 us sd."""
from __future__ import annotations

import subprocess
import sys
import tomllib

import can
import numpy as np
import pytest

from walknet_sim import canlog, tickclock as tc

NOMINAL = {**{leg: 10_000.0 for leg in tc.protocol.LEGS}, "BODY": 20_000.0}
ID = {**{leg: tc.protocol.leg_state_id(leg) for leg in tc.protocol.LEGS}, "BODY": 0x017}


def frame_data(node: str, k: int) -> bytes:
    """A payload with the node's rolling counter at tick k (ALIVE bits 2..5, COUNTER 4..7)."""
    if node == "BODY":
        return bytes([(k % 16) << 4 | 1, 0xB0, 0x04])
    return bytes([(k % 16) << 2 | 2]) + bytes(7)


def synthetic_log(path, clocks: dict, n_ticks: int, t_start: float = 1000.0, seed: int = 0,
                  drop: dict | None = None, late: dict | None = None, other_frames: bool = True) -> dict:
    """A candump -L log: node -> (drift_ppm, phase_us, jitter_sd_us); tick k of a node at
    t_start + phase + k * period + N(0, sd) (legs n_ticks ticks, the body half as many);
    drop: node -> tick indices not sent; late: node -> {tick: us added}. Returns the
    residual noise actually added, node -> array (for the jitter figures)."""
    rng = np.random.default_rng(seed)
    lines, noise = [], {}
    for node, (drift, phase, sd) in clocks.items():
        period = NOMINAL[node] / (1 + drift * 1e-6)  # drift > 0: the clock runs fast (timing.py)
        n = n_ticks if node != "BODY" else n_ticks // 2
        e = rng.normal(0.0, sd, n) if sd else np.zeros(n)
        for k, us in (late or {}).get(node, {}).items():
            e[k] += us
        noise[node] = e
        for k in range(n):
            if k in (drop or {}).get(node, ()):
                continue
            t = t_start + (phase + k * period + e[k]) * 1e-6
            lines.append((t, f"({t:.6f}) vcan0 {ID[node]:03X}#{frame_data(node, k).hex().upper()}"))
            if other_frames and node != "BODY" and k % 10 == 3:  # a HEARTBEAT now and then
                hb = 0x70 + tc.protocol.NODE_ID[node]
                lines.append((t + 1e-5, f"({t + 1e-5:.6f}) vcan0 {hb:03X}#01000100000000"))
    lines.sort()
    path.write_text("".join(line + "\n" for _, line in lines))
    return noise


CLOCKS = {"L1": (0.0, 1234.0, 20.0), "L2": (35.0, 5678.0, 20.0), "L3": (-80.0, 9100.0, 20.0),
          "R1": (120.0, 300.0, 20.0), "R2": (-15.0, 7777.0, 20.0), "R3": (60.0, 4321.0, 20.0),
          "BODY": (-40.0, 15000.0, 20.0)}


def period_of(node: str) -> float:
    return NOMINAL[node] / (1 + CLOCKS[node][0] * 1e-6)


def test_periods_phases_and_jitter_of_known_clocks(tmp_path):
    """2000 ticks (20 s), 20 us jitter sd: period within 0.01 us (1 ppm), phase within 5 us,
    jitter sd within 10 %, max within 2 us of the noise put in."""
    noise = synthetic_log(tmp_path / "can.log", CLOCKS, 2000)
    clocks = tc.clocks_from_log(tmp_path / "can.log")
    assert list(clocks) == list(tc.NODES)
    ref = 1234.0
    for node, (drift, phase, sd) in CLOCKS.items():
        c = clocks[node]
        assert c.period_us == pytest.approx(period_of(node), abs=0.01), node
        assert c.drift_ppm == pytest.approx(drift, abs=1.0), node
        want = (phase - ref) % period_of(node)
        d = (c.phase_us - want + period_of(node) / 2) % period_of(node) - period_of(node) / 2
        assert abs(d) <= 5.0, (node, c.phase_us, want)
        assert c.jitter_sd_us == pytest.approx(sd, rel=0.10), node
        assert c.jitter_max_us == pytest.approx(np.abs(noise[node] - noise[node].mean()).max(), abs=2.0), node
        assert (c.missing, c.gaps, c.duplicates, c.indexed_by) == (0, 0, 0, "counter")
        assert c.frames == c.ticks == (2000 if node != "BODY" else 1000)
    assert clocks["L1"].phase_us == 0.0


def test_references_first_absolute_and_a_time(tmp_path):
    synthetic_log(tmp_path / "can.log", CLOCKS, 500, t_start=1000.0)
    first = tc.clocks_from_log(tmp_path / "can.log", reference="first")
    absolute = tc.clocks_from_log(tmp_path / "can.log", reference="absolute")
    at = tc.clocks_from_log(tmp_path / "can.log", reference=1000.0)
    t_first = min(f.t for f in canlog.read_log(tmp_path / "can.log")[0])  # R1's first frame, about 300 us in
    for node, (_, phase, _) in CLOCKS.items():
        p = period_of(node)
        for got, want in ((at[node].phase_us, phase % p), (absolute[node].phase_us, (1000e6 + phase) % NOMINAL[node]),
                          (first[node].phase_us, (phase - (t_first - 1000.0) * 1e6) % p)):
            assert abs((got - want + p / 2) % p - p / 2) <= 10.0, (node, got, want)
        assert 0.0 <= first[node].phase_us < p
    with pytest.raises(ValueError, match="reference"):
        tc.clocks_from_log(tmp_path / "can.log", reference="L9")


def test_lost_frames_are_holes_not_a_shift(tmp_path):
    """One lost frame, then five in a row, then one: the index after each hole is right
    (period within 0.01 us, 3 gaps, 7 missing), with the counter and without it."""
    drop = {"L2": {100, 200, 201, 202, 203, 204, 1500}, "BODY": {0}}
    synthetic_log(tmp_path / "can.log", CLOCKS, 2000, drop=drop)
    for use_counter in (True, False):
        c = tc.clocks_from_log(tmp_path / "can.log", use_counter=use_counter)
        assert (c["L2"].missing, c["L2"].gaps, c["L2"].frames, c["L2"].ticks) == (7, 3, 1993, 2000)
        assert c["L2"].period_us == pytest.approx(period_of("L2"), abs=0.01)
        assert c["L2"].indexed_by == ("counter" if use_counter else "time")
        # the body's first frame is lost: its ticks count from the second, its phase is the same
        assert (c["BODY"].missing, c["BODY"].frames, c["BODY"].ticks) == (0, 999, 999)
        p = period_of("BODY")
        want = (CLOCKS["BODY"][1] - 1234.0) % p
        assert abs((c["BODY"].phase_us - want + p / 2) % p - p / 2) <= 5.0


def test_a_late_frame_stays_on_its_tick_by_its_counter(tmp_path):
    """Frames 6-18 ms late (what a starved VM does; a node's frames stay in order, so the
    one after a late one is late too): by the counter each stays on its own tick and shows as
    a residual of its lateness; by time alone it lands on the next tick."""
    late = {"L3": {50: 6000.0, 400: 12000.0, 401: 8000.0, 900: 18000.0, 901: 8100.0, 902: 100.0}}
    clocks = {"L1": (0.0, 0.0, 0.0), "L3": (0.0, 2500.0, 0.0)}
    synthetic_log(tmp_path / "can.log", clocks, 1000, late=late)
    c = tc.clocks_from_log(tmp_path / "can.log")["L3"]
    assert (c.missing, c.duplicates) == (0, 0)
    assert c.jitter_max_us == pytest.approx(18000.0, abs=100.0)  # the fit moves a few us
    assert c.period_us == pytest.approx(10_000.0, abs=0.5)
    t = tc.clocks_from_log(tmp_path / "can.log", use_counter=False)["L3"]
    assert t.duplicates >= 3 and t.missing >= 3  # why the counter is used


def test_a_long_silence_on_schedule_counts_its_lost_frames(tmp_path):
    """40 frames of R2 lost in a row (more than two turns of the 4-bit counter) while its
    clock keeps its schedule: the time says how many turns, and the holes are counted."""
    synthetic_log(tmp_path / "can.log", CLOCKS, 1000, drop={"R2": set(range(300, 340))})
    for use_counter in (True, False):
        c = tc.clocks_from_log(tmp_path / "can.log", use_counter=use_counter)["R2"]
        assert (c.missing, c.gaps, c.frames, c.ticks) == (40, 1, 960, 1000), use_counter
        assert c.period_us == pytest.approx(period_of("R2"), abs=0.05)


def test_a_held_up_node_that_catches_up_lost_nothing(tmp_path):
    """What a starved VM does (measured: intervals of 0 to 80 ms, hold-ups of 250 ms and
    more): each tick at its 10 ms deadline or, if the node was held up, as soon as it runs
    again, back to back. Every frame is there (ALIVE +1 each), so none may be counted
    missing, and the period is the least-squares slope of the frames against their ticks."""
    rng = np.random.default_rng(3)
    n, t, times = 600, 0.0, []
    free = 0.0  # when the node next gets the CPU
    for k in range(n):
        if rng.random() < 0.03:
            free = max(free, k * 10_000.0) + rng.uniform(30_000.0, 400_000.0)  # held up
        t = max(k * 10_000.0, free, t) + rng.uniform(0.0, 3_000.0)
        free = t
        times.append(t)
    lines = [f"({5000.0 + x * 1e-6:.6f}) vcan0 021#{frame_data('L1', k).hex().upper()}\n"
             for k, x in enumerate(times)]
    (tmp_path / "can.log").write_text("".join(lines))
    c = tc.clocks_from_log(tmp_path / "can.log")["L1"]
    assert (c.frames, c.ticks, c.missing, c.duplicates) == (n, n, 0, 0)
    want = np.polyfit(np.arange(n), np.round(np.array(times)), 1)[0]
    assert c.period_us == pytest.approx(want, abs=0.01)
    assert c.period_us > 10_000.0 and c.jitter_max_us > 30_000.0


def test_large_drift_is_followed(tmp_path):
    """+-5000 ppm (0.5 %, an RC oscillator) over 3000 ticks: rounding to the nominal period
    would be half a tick off after 100 ticks; the running fit follows it."""
    clocks = {"L1": (5000.0, 0.0, 50.0), "R3": (-5000.0, 4000.0, 50.0), "BODY": (2000.0, 100.0, 50.0)}
    synthetic_log(tmp_path / "can.log", clocks, 3000)
    for use_counter in (True, False):
        got = tc.clocks_from_log(tmp_path / "can.log", use_counter=use_counter)
        for node, (drift, _, _) in clocks.items():
            assert got[node].drift_ppm == pytest.approx(drift, abs=2.0), (node, use_counter)
            assert (got[node].missing, got[node].duplicates) == (0, 0), (node, use_counter)


def test_frames_from_can_logreader_and_canlog_agree(tmp_path):
    synthetic_log(tmp_path / "can.log", CLOCKS, 300)
    a = tc.tick_clocks(can.LogReader(str(tmp_path / "can.log")))
    frames, _ = canlog.read_log(tmp_path / "can.log")
    b = tc.tick_clocks(frames)
    assert {n: c.as_dict() for n, c in a.items()} == {n: c.as_dict() for n, c in b.items()}


def test_timing_table_is_the_scenario_table(tmp_path):
    synthetic_log(tmp_path / "can.log", CLOCKS, 1000)
    clocks = tc.clocks_from_log(tmp_path / "can.log")
    table = tc.timing_table(clocks, seed=7)
    assert table["mode"] == "async" and table["seed"] == 7
    assert len(table["phase_ms"]) == len(table["drift_ppm"]) == 7
    for node, ph, drift in zip(tc.NODES, table["phase_ms"], table["drift_ppm"]):
        assert 0.0 <= ph < NOMINAL[node] / 1000.0
        assert drift == pytest.approx(CLOCKS[node][0], abs=1.5)
    assert table["jitter_us"] == pytest.approx(20.0 * 12 ** 0.5, rel=0.1)  # uniform [0, X]: sd X / sqrt(12)
    text = tc.timing_toml(table)
    assert tomllib.loads(text) == {"timing": table}
    del clocks["BODY"]
    with pytest.raises(ValueError, match="BODY"):
        tc.timing_table(clocks)


def test_a_phase_just_below_the_period_does_not_round_to_it():
    c = tc.NodeClock("L2", 0x22, 10_000.0, 10, 10, 0, 0, 0, "time", 0.0, 10_000.0, 0.0, 9999.9996, 0.0, 0.0)
    clocks = {n: c if n == "L2" else tc.NodeClock(n, 0, NOMINAL[n], 10, 10, 0, 0, 0, "time", 0.0, NOMINAL[n],
                                                   0.0, 0.0, 0.0, 0.0) for n in tc.NODES}
    assert tc.timing_table(clocks)["phase_ms"][1] == 0.0


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tickclock") / "run"
    p = subprocess.run([sys.executable, "-m", "walknet_sim.cli", "run", "--duration", "2", "--timing", "lockstep", "--no-pictures",
                        "--no-progress", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return out


def test_a_lockstep_run_has_one_phase_and_no_drift(lockstep_run):
    """The simulator's lockstep can.log stamps every frame of a tick with the tick's start:
    every node at phase 0 of L1 (the body sends on L1's tick 0), drift 0, jitter 0
    (within float rounding of the six-decimal stamps: 1e-3 us, 1e-3 ppm)."""
    clocks = tc.clocks_from_log(lockstep_run / "can.log")
    assert list(clocks) == list(tc.NODES)
    for node, c in clocks.items():
        assert c.phase_us == 0.0, node
        assert abs(c.drift_ppm) < 1e-3 and c.jitter_sd_us < 1e-3 and c.jitter_max_us < 1e-3, node
        assert (c.missing, c.gaps, c.duplicates) == (0, 0, 0) and c.frames == c.ticks, node
    assert clocks["L1"].ticks == 200 and clocks["BODY"].ticks == 100  # 2 s
    table = tc.timing_table(clocks)
    assert table["phase_ms"] == [0.0] * 7 and table["drift_ppm"] == [0.0] * 7 and table["jitter_us"] == 0.0


def test_analyze_prints_the_tick_clocks(lockstep_run):
    p = subprocess.run([sys.executable, "-m", "walknet_sim.cli", "analyze", str(lockstep_run)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "tick clocks" in p.stdout
    lines = [ln for ln in p.stdout.splitlines() if ln.strip().startswith(tuple(tc.NODES))
             and "period" in ln]
    assert len(lines) == 7
    assert all("phase   0.000" in ln and "drift     +0.0" in ln for ln in lines), lines
    assert sum("period  10000.00" in ln for ln in lines) == 6


def test_the_simulators_clocks_come_back_from_its_can_log(tmp_path):
    """Round trip: an asynchronous run with given clocks, its can.log alone, the [timing] table
    of tickclock, and the same clocks (phases shifted by the same frame time for every leg)."""
    from walknet_sim import scenario
    from walknet_sim.simulation import run_scenario

    given = {"mode": "async", "seed": 3, "phase_ms": [0.0, 1.5, 3.0, 4.5, 6.0, 7.5, 9.0],
             "drift_ppm": [300.0, -300.0, 0.0, 150.0, -150.0, 0.0, 0.0], "jitter_us": 400.0}
    run_scenario(scenario.from_dict({"duration_s": 4.0, "output": {"video": False}, "timing": given}),
                 tmp_path / "run", pictures=False)
    table = tc.timing_table(tc.clocks_from_log(tmp_path / "run" / "can.log"), seed=3)
    for i, node in enumerate(tc.NODES[:6]):
        assert table["drift_ppm"][i] == pytest.approx(given["drift_ppm"][i], abs=15.0), node
        assert table["phase_ms"][i] == pytest.approx(given["phase_ms"][i], abs=0.35), node
    assert table["jitter_us"] == pytest.approx(400.0, rel=0.25)
    assert scenario.from_dict({"timing": table}).timing.mode == "async"  # a table the simulator takes
