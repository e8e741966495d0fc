"""The time model of an asynchronous run (timing.py): clocks, validation, the bus in time,
and what a whole run shows of them in can.log."""
from __future__ import annotations

import random
from pathlib import Path

import can
import numpy as np
import pytest

from walknet_sim import protocol, scenario, simbus, timing
from walknet_sim.simulation import run_scenario

LEG_STATE = {0x21 + i: leg for i, leg in enumerate(("L1", "L2", "L3", "R1", "R2", "R3"))}


# -- clocks ------------------------------------------------------------------------------------

def test_clock_ticks_at_its_own_rate_and_reads_its_own_time():
    fast = timing.NodeClock("L1", 10_000, phase_us=2_500, drift_ppm=20_000.0, jitter_us=0,
                            rng=random.Random(1))
    ticks = [fast.next_tick() for _ in range(101)]
    # tick k at phase + k x 10 ms / 1.02 in global time; its own clock reads k x 10 ms
    assert ticks[0] == (2_500, 0)
    assert ticks[100][1] == 1000
    assert ticks[100][0] == 2_500 + -(-(1_000_000 * 10**9) // (10**9 + 20_000_000))
    periods = np.diff([t for t, _ in ticks])
    assert 9_803 <= periods.min() and periods.max() <= 9_805  # 10 ms / 1.02 = 9803.9 us
    assert fast.local_ms(ticks[50][0]) == 500


def test_jitter_is_bounded_drawn_per_tick_and_seeded():
    def times(seed):
        c = timing.NodeClock("R2", 10_000, 0, 0.0, 300, random.Random(seed))
        return [c.next_tick() for _ in range(500)]

    a, b, c = times(7), times(7), times(8)
    assert a == b and a != c
    late = [t - 10_000 * k for k, (t, _) in enumerate(a)]
    assert min(late) >= 0 and max(late) <= 300
    assert len(set(late)) > 100  # drawn per tick, not once
    assert all(ms == (10_000 * k + d) // 1000 for k, ((_, ms), d) in enumerate(zip(a, late)))


def test_random_phases_and_drifts_lie_within_their_bounds():
    clocks = timing.make_clocks(timing.Timing(seed=3, drift_ppm=50.0))
    assert set(clocks) == set(timing.NODES)
    for name, c in clocks.items():
        assert 0 <= c.phase_us < timing.period_us(name)
        assert abs(c.drift_ppm) <= 50.0
    assert len({c.phase_us for c in clocks.values()}) == 7
    fixed = timing.make_clocks(timing.Timing(phase_ms=[0, 1, 2, 3, 4, 5, 19.5],
                                             drift_ppm=[10, -10, 0, 0, 0, 0, 5]))
    assert [fixed[n].phase_us for n in timing.NODES] == [0, 1000, 2000, 3000, 4000, 5000, 19500]
    assert fixed["L1"].drift_ppm == 10 and fixed["L2"].drift_ppm == -10


@pytest.mark.parametrize("table, key", [
    ({"mode": "free"}, "timing.mode"),
    ({"drift_ppm": 60_000}, "timing.drift_ppm"),
    ({"drift_ppm": -5}, "timing.drift_ppm"),
    ({"drift_ppm": [0, 0, 0, 0, 0, 0, 50_001]}, "timing.drift_ppm[6]"),
    ({"drift_ppm": [0, 0]}, "timing.drift_ppm"),
    ({"jitter_us": -1}, "timing.jitter_us"),
    ({"jitter_us": 10_000}, "timing.jitter_us"),
    ({"phase_ms": [0, 0, 0, 10, 0, 0, 0]}, "timing.phase_ms[3]"),
    ({"phase_ms": [0, 0, 0, 0, 0, 0, 20]}, "timing.phase_ms[6]"),
    ({"phase_ms": [0, 0, 0, 0, 0, 0, -1]}, "timing.phase_ms[6]"),
    ({"phase_ms": "zero"}, "timing.phase_ms"),
    ({"seed": 1.5}, "timing.seed"),
    ({"jitter": 5}, "timing.jitter"),
])
def test_a_bad_timing_table_is_refused_with_its_key(table, key):
    with pytest.raises(scenario.ScenarioError) as e:
        scenario.from_dict({"timing": table})
    assert f"'{key}'" in str(e.value)


def test_async_needs_an_in_process_bus():
    with pytest.raises(scenario.ScenarioError, match="timing.mode"):
        scenario.from_dict({"bus": {"interface": "socketcan", "channel": "vcan0"}})
    sc = scenario.from_dict({"bus": {"interface": "socketcan", "channel": "vcan0"},
                             "timing": {"mode": "lockstep"}})
    assert sc.timing.mode == "lockstep"


# -- the bus in time ---------------------------------------------------------------------------

class _Channel:
    """Three SimBus nodes on a channel driven by a TimedArbiter."""

    def __init__(self, name):
        self.arb = timing.TimedArbiter(name)
        self.a, self.b, self.rx = simbus.SimBus(name), simbus.SimBus(name), simbus.SimBus(name)
        for bus, n in ((self.a, "A"), (self.b, "B"), (self.rx, "RX")):
            self.arb.name(bus, n)
        simbus.attach_arbiter(name, self.arb)

    def send(self, bus, can_id, t_us, data=b"\0" * 8):
        self.arb.now_us = t_us
        self.arb.advance(t_us)
        bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))

    def close(self):
        for bus in (self.a, self.b, self.rx):
            bus.shutdown()


def test_lowest_id_wins_and_each_frame_arrives_at_its_end_of_frame():
    ch = _Channel("timing-test-1")
    try:
        ch.send(ch.a, 0x30, 1_000)
        ch.send(ch.b, 0x21, 1_000)   # the same microsecond: arbitration decides
        ch.arb.advance(1_001)
        assert ch.rx.drain() == []    # nothing has ended yet
        ch.arb.advance(10_000)
        got = ch.rx.drain()
        bits = protocol.frame_bits(8)
        assert [m.arbitration_id for m in got] == [0x21, 0x30]
        assert [round(m.timestamp * 1e6) for m in got] == [1_000 + 2 * bits, 1_000 + 4 * bits]
    finally:
        ch.close()


def test_a_frame_sent_while_the_bus_is_busy_waits_and_a_newer_state_replaces_a_waiting_one():
    ch = _Channel("timing-test-2")
    try:
        ch.send(ch.a, 0x40, 0)
        ch.send(ch.b, 0x50, 10)      # the bus is busy with 0x40: waits
        ch.send(ch.b, 0x50, 20, b"\1" * 8)  # its newer state replaces the waiting frame
        ch.send(ch.a, 0x41, 30)
        ch.arb.advance(5_000)
        got = ch.rx.drain()
        bits = protocol.frame_bits(8)
        assert [m.arbitration_id for m in got] == [0x40, 0x41, 0x50]
        assert bytes(got[2].data) == b"\1" * 8
        assert round(got[1].timestamp * 1e6) == 4 * bits
        assert ch.arb.stats["superseded"] == 1
    finally:
        ch.close()


# -- a whole run -------------------------------------------------------------------------------

def _leg_state_times(log: Path) -> dict[str, np.ndarray]:
    times: dict[str, list[float]] = {leg: [] for leg in LEG_STATE.values()}
    for m in can.LogReader(str(log)):
        if m.arbitration_id in LEG_STATE:
            times[LEG_STATE[m.arbitration_id]].append(m.timestamp)
    return {k: np.array(v) for k, v in times.items()}


def _run(tmp: Path, name: str, **timing_table) -> tuple[dict, Path]:
    sc = scenario.from_dict({"duration_s": 2.0, "output": {"video": False},
                             "timing": dict({"mode": "async"}, **timing_table)})
    out = tmp / name
    return run_scenario(sc, out, pictures=False), out / "can.log"


def test_each_leg_sends_at_its_own_phase_stamped_at_its_end_of_frame(tmp_path):
    phase_ms = [0.0, 1.7, 3.4, 5.1, 6.8, 8.5, 0.3]
    summary, log = _run(tmp_path, "a", phase_ms=phase_ms, drift_ppm=0.0, jitter_us=0.0)
    assert summary["error"] is None
    frame_us = 2 * protocol.frame_bits(8)
    for i, (leg, t) in enumerate(_leg_state_times(log).items()):
        after = (np.round(t * 1e6) - phase_ms[i] * 1000) % 10_000  # us after the leg's tick
        # a frame ends one frame time after its tick, later if it waited for the bus
        assert after.min() >= frame_us and np.median(after) < frame_us + 600, (leg, after.min())


def test_random_phases_and_drifts_show_in_can_log(tmp_path):
    summary, log = _run(tmp_path, "a", seed=5)
    times = _leg_state_times(log)
    phases = {leg: float(np.median((t * 1e6) % 10_000)) for leg, t in times.items()}
    assert len({round(p / 100) for p in phases.values()}) == 6, phases
    drift = [20_000, 0, -20_000, 0, 0, 0, 0]
    _, log = _run(tmp_path, "b", seed=5, drift_ppm=drift, jitter_us=0.0)
    counts = {leg: len(t) for leg, t in _leg_state_times(log).items()}
    # 2 s at 10 ms: a clock 2 % fast ticks about 4 times more, one 2 % slow 4 fewer
    assert counts["L1"] - counts["L2"] in (3, 4, 5) and counts["L2"] - counts["L3"] in (3, 4, 5), counts


def test_the_same_seed_gives_the_same_can_log_and_another_seed_another(tmp_path):
    _, a = _run(tmp_path, "a", seed=2)
    _, b = _run(tmp_path, "b", seed=2)
    _, c = _run(tmp_path, "c", seed=3)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()


# -- faults on the bus in time -----------------------------------------------------------------

def _frames(log: Path) -> list[tuple[float, int]]:
    return [(m.timestamp, m.arbitration_id) for m in can.LogReader(str(log))]


def test_a_burst_holds_the_timed_bus_and_the_newest_states_go_out_after_it(tmp_path):
    sc = scenario.from_dict({"duration_s": 1.5, "output": {"video": False},
                             "fault": [{"kind": "burst", "t_s": 0.5, "duration_s": 0.2}]})
    s = run_scenario(sc, tmp_path / "burst", pictures=False)
    stamps = [t for t, _ in _frames(tmp_path / "burst" / "can.log")]
    assert not [t for t in stamps if 0.5 + 0.0003 < t < 0.7], "a frame ended during the burst"
    after = [t for t in stamps if 0.7 <= t < 0.71]
    assert len(after) >= 6  # every leg's waiting LEG_STATE right after it (one per mailbox id)
    assert s["faults"]["bus"]["superseded"] > 0


def test_loss_on_the_timed_bus_loses_frames_at_the_receivers_only(tmp_path):
    sc = scenario.from_dict({"duration_s": 1.0, "output": {"video": False}, "fault_seed": 3,
                             "fault": [{"kind": "loss", "p": 0.3, "leg": "R2"}]})
    s = run_scenario(sc, tmp_path / "loss", pictures=False)
    nodes = s["faults"]["nodes"]
    assert nodes["R2"]["lost"] > 100 and all(nodes[leg]["lost"] == 0 for leg in ("L1", "L2", "R1"))
    clean = run_scenario(scenario.from_dict({"duration_s": 1.0, "output": {"video": False}}),
                         tmp_path / "clean", pictures=False)
    # the sniffer is a perfect listener: the log has every frame; what changes is what R2 did
    assert abs(s["frames_on_bus"] - clean["frames_on_bus"]) < 20


def test_bus_off_on_the_timed_bus_silences_the_sender_until_it_recovers(tmp_path):
    sc = scenario.from_dict({"duration_s": 2.0, "output": {"video": False},
                             "fault": [{"kind": "bus_off", "leg": "R2", "t_s": 0.5, "duration_s": 0.8}]})
    s = run_scenario(sc, tmp_path / "off", pictures=False)
    r2 = [t for t, i in _frames(tmp_path / "off" / "can.log") if i == 0x25]
    gap = max(b - a for a, b in zip(r2, r2[1:]))
    assert 0.75 < gap < 0.85, gap
    assert s["faults"]["nodes"]["R2"]["bus_off_events"] == 1
    assert s["faults"]["nodes"]["R2"]["error_frames"] == 32  # 256 / 8
