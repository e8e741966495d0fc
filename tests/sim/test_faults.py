"""Faults on the bus and in the legs (issue 9, docs/faults.md): the controller's behaviour
under each fault, asserted as a property of the walk, the neighbour tables and the frames.

Each run is a few simulated seconds; the whole file runs in well under a minute on one core.
The neighbour tables are read after every tick through a wrapper around LegNetwork.tick_q16
that only observes (what each leg's firmware holds valid for its step).
"""
from __future__ import annotations

import math
from pathlib import Path

import can
import pytest

from walknet_sim import analysis, cli, faults, protocol, scenario, simbus
from walknet_sim.bus import LegNetwork
from walknet_sim.firmware import LEGS, Firmware

PERIOD_MS = 10
SETTLE_S = 3.0  # the start transient left out of the gait measures
OTHERS = [leg for leg in LEGS if leg != "R2"]


def _run(tmp: Path, name: str, **data):
    """A run; returns (summary, GaitSeries, per tick: {leg: valid neighbours})."""
    data.setdefault("output", {"video": False})
    summary, tables = faults.observe_run(data, tmp / name)
    assert summary["error"] is None
    return summary, analysis.as_series(tmp / name), tables


def _lift_offs(series, leg: str):
    return series.t[analysis.leg_events(series.swing[LEGS.index(leg)]).lo]


def _dominant_gait(metrics) -> str:
    g = metrics["gait_fractions"]
    return max(("tripod", "tetrapod", "wave"), key=lambda k: g[k])


def _circ(a: float, b: float) -> float:
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


def _phases(series, leg: str, ref: str, t0: float):
    """Phase of each lift-off of `leg` after t0 in the lift-off cycle of `ref`."""
    t = series.t
    lo_ref = analysis.leg_events(series.swing[LEGS.index(ref)]).lo
    lo = analysis.leg_events(series.swing[LEGS.index(leg)]).lo
    lo = lo[t[lo] >= t0]
    return analysis.relative_phases(t, lo_ref, lo)


def _frames(run_dir: Path, name: str, t0: float, t1: float):
    db = protocol.load_dbc()
    fid = db.get_message_by_name(name).frame_id
    out = []
    for msg in can.LogReader(str(run_dir / "can.log")):
        if msg.arbitration_id == fid and t0 <= msg.timestamp < t1:
            out.append((msg.timestamp, db.decode_message(fid, bytes(msg.data))))
    return out


# -- the scenario keys ------------------------------------------------------------------------

@pytest.mark.parametrize("table, key", [
    ({"kind": "drop"}, "fault[0].kind"),
    ({"kind": "loss"}, "fault[0].p"),                       # required
    ({"kind": "loss", "p": 1.5}, "fault[0].p"),
    ({"kind": "loss", "p": 0.1, "ticks": 3}, "fault[0].ticks"),  # not a key of loss
    ({"kind": "delay", "leg": "R2"}, "fault[0].ticks"),
    ({"kind": "delay", "leg": "R2", "ticks": 0}, "fault[0].ticks"),
    ({"kind": "reset", "leg": "BODY"}, "fault[0].leg"),     # the body has no firmware to reset
    ({"kind": "reset", "leg": "R2", "duration_s": 1.0}, "fault[0].duration_s"),
    ({"kind": "silent", "leg": "R7"}, "fault[0].leg"),
    ({"kind": "silent", "leg": "R2", "t_s": 99.0}, "fault[0].t_s"),  # after the end of the run
    ({"kind": "babble", "rate_hz": "fast"}, "fault[0].rate_hz"),
    ({"kind": "burst", "duration_s": -1.0}, "fault[0].duration_s"),
])
def test_a_bad_fault_is_refused_naming_the_key(table, key):
    with pytest.raises(scenario.ScenarioError) as e:
        scenario.from_dict({"duration_s": 5.0, "fault": [table]})
    assert f"'{key}'" in str(e.value)


def test_faults_need_the_lockstep_bus():
    with pytest.raises(scenario.ScenarioError, match="'fault'"):
        scenario.from_dict({"bus": {"interface": "virtual"}, "fault": [{"kind": "loss", "p": 0.1}]})


def test_command_line_faults_are_the_same_tables(tmp_path):
    toml = tmp_path / "f.toml"
    toml.write_text('duration_s = 6.0\nfault_seed = 4\n[[fault]]\nkind = "loss"\np = 0.1\n'
                    '[[fault]]\nkind = "reset"\nleg = "R2"\nt_s = 5\n')
    from_file = scenario.load(toml)
    args = cli._parser().parse_args(["run", "--duration", "6", "--fault", "loss:p=0.1",
                                     "--fault", "reset:leg=R2,t_s=5"])
    from_cli = cli._scenario_from_args(args)
    assert from_cli.fault == from_file.fault
    assert [f.kind for f in from_cli.fault] == ["loss", "reset"]
    assert cli.main(["run", "--duration", "1", "--fault", "loss:p=2", "--out", str(tmp_path / "x")]) == 2


# -- the bus: arbitration and bit time ----------------------------------------------------------

def test_arbitration_lowest_id_first_and_a_tick_carries_what_fits():
    ch = "arb-test"
    a = simbus.Arbiter(ch, PERIOD_MS)
    flood, urgent, slow, rx = (simbus.SimBus(ch) for _ in range(4))
    simbus.attach_arbiter(ch, a)
    try:
        for i in range(50):
            flood.send(can.Message(arbitration_id=0x300, data=bytes([i] * 8), is_extended_id=False))
        slow.send(can.Message(arbitration_id=0x700, data=bytes(8), is_extended_id=False))
        urgent.send(can.Message(arbitration_id=0x010, data=bytes(8), is_extended_id=False))
        assert rx.drain() == []  # nothing is on the wire before the tick ends
        a.end_tick(0)
        got = rx.drain()
        bits = protocol.frame_bits(8)
        assert len(got) == 5000 // bits  # 37 frames of 135 bits in 10 ms at 500 kbit/s
        ids = [m.arbitration_id for m in got]
        assert 0x010 in ids and 0x700 not in ids  # the lowest id won, the highest waits
        assert [m.data[0] for m in got if m.arbitration_id == 0x300] == list(range(36))  # in order
        # the next tick: 14 flood frames are left; a new frame of the same id supersedes a
        # waiting one of that sender, the 0x700 finally goes out
        flood.send(can.Message(arbitration_id=0x300, data=bytes([99] * 8), is_extended_id=False))
        a.end_tick(10)
        got = rx.drain()
        ids = [m.arbitration_id for m in got]
        assert ids.count(0x300) == 14 and 0x700 in ids
        assert 36 not in [m.data[0] for m in got] and got[-1].data[0] == 99  # the oldest was replaced
        assert a.stats["superseded"] == 1 and got[0].timestamp == pytest.approx(0.010)
    finally:
        for b in (flood, urgent, slow, rx):
            b.shutdown()


def test_without_contention_the_arbiter_changes_no_frame():
    """A tick that fits goes out as it was sent: the log of a fault-free run is the one of a
    bus without arbitration (the can.log that is compared with a real SocketCAN bus)."""
    fw = Firmware()
    logs = []
    for arbitrated in (False, True):
        ch = f"noarb-{arbitrated}"
        with LegNetwork(fw, interface="walknet-sim", channel=ch) as net:
            inj = faults.FaultInjector([], 1, net, fw, PERIOD_MS, ch) if arbitrated else None
            q = fw.config("L1")["geometry"]["q_rest"]
            for k in range(120):
                net.tick(k * PERIOD_MS, {leg: (q, True) for leg in LEGS}, walk=True, speed=0.12)
            if inj is not None:
                inj.close()
            logs.append([(m.arbitration_id, bytes(m.data), m.timestamp) for m in net.sniffer.frames])
    assert len(logs[0]) > 800 and logs[0] == logs[1]


def test_same_faults_and_seed_give_the_same_log_byte_for_byte(tmp_path):
    data = {"duration_s": 3.0, "fault_seed": 7,
            "fault": [{"kind": "loss", "p": 0.2}, {"kind": "babble", "rate_hz": 3000, "t_s": 1.0, "duration_s": 0.5},
                      {"kind": "rogue", "leg": "L3", "t_s": 1.5, "duration_s": 0.5},
                      {"kind": "reset", "leg": "R1", "t_s": 2.0}]}
    a, _, _ = _run(tmp_path, "a", **data)
    b, _, _ = _run(tmp_path, "b", **data)
    c, _, _ = _run(tmp_path, "c", **dict(data, fault_seed=8))
    assert (tmp_path / "a" / "can.log").read_bytes() == (tmp_path / "b" / "can.log").read_bytes()
    assert (tmp_path / "a" / "trace.csv").read_bytes() == (tmp_path / "b" / "trace.csv").read_bytes()
    assert a["faults"]["nodes"] == b["faults"]["nodes"]
    assert (tmp_path / "a" / "can.log").read_bytes() != (tmp_path / "c" / "can.log").read_bytes()
    assert [f["kind"] for f in a["faults"]["applied"]] == ["loss", "babble", "rogue", "reset"]
    assert a["faults"]["nodes"]["R1"]["resets"] == 1 and a["faults"]["babble_frames_sent"] == 1500


# -- the behaviour the controller must show -----------------------------------------------------

@pytest.mark.parametrize("v", [0.05, 0.12, 0.25])
def test_ten_percent_loss_walks_on_with_the_same_gait(tmp_path, v):
    base, s0, _ = _run(tmp_path, "base", speed_mps=v, duration_s=10.0)
    lossy, s1, _ = _run(tmp_path, "loss", speed_mps=v, duration_s=10.0, fault=[{"kind": "loss", "p": 0.1}])
    lost = sum(n["lost"] for n in lossy["faults"]["nodes"].values())
    assert lost == pytest.approx(0.1 * 6 * lossy["frames_on_bus"], rel=0.1)  # every receiver lost 10 %
    assert base["falls"] == 0 and lossy["falls"] == 0
    m0, m1 = analysis.metrics_from_trace(s0, SETTLE_S), analysis.metrics_from_trace(s1, SETTLE_S)
    assert _dominant_gait(m1) == _dominant_gait(m0)
    # every contralateral phase within 0.1 of the lossless walk's, or of its left-right mirror
    # (p -> 1 - p on all three pairs at once: the same coordination with the other side leading;
    # at 0.12 m/s both are stable and a perturbation can pick either, see docs/faults.md)
    pairs = m0["phase_contralateral"]
    shift = min(max(_circ(m1["phase_contralateral"][k]["phase"], (1.0 - p["phase"]) % 1.0 if mirror else p["phase"])
                    for k, p in pairs.items()) for mirror in (False, True))
    assert shift <= 0.1, (m0["phase_contralateral"], m1["phase_contralateral"])
    assert lossy["body_distance_m"] == pytest.approx(base["body_distance_m"], rel=0.05)


@pytest.mark.parametrize("mode", ["lockstep", "async"])
@pytest.mark.parametrize("kind", ["silent", "bus_off"])
def test_stale_neighbour_detected_within_three_ticks_and_rejoins(tmp_path, kind, mode):
    t0, t1 = 4.0, 5.0
    timing = {"mode": mode}
    _, ref, _ = _run(tmp_path, "ref", duration_s=9.0, timing=timing)
    summary, s, tables = _run(tmp_path, kind, duration_s=9.0, timing=timing,
                              fault=[{"kind": kind, "leg": "R2", "t_s": t0, "duration_s": t1 - t0}])
    k0, k1 = round(t0 * 100), round(t1 * 100)
    # On six clocks R2's last frame may leave up to one period before t0 and a receiver takes
    # a frame at its own next tick: one tick more each way than in lockstep (docs/faults.md).
    late = 0 if mode == "lockstep" else 1
    assert all("R2" in tables[k0 - 1][leg] for leg in OTHERS)
    for leg in OTHERS:
        first = next(k for k in range(k0, k1) if "R2" not in tables[k][leg])
        assert first - k0 <= 3 + late, (leg, first - k0)
        # stale for the rest of the fault: R2 has no influence on any leg's coordination
        assert all("R2" not in tables[k][leg] for k in range(first, k1))
        back = next(k for k in range(k1, len(tables)) if "R2" in tables[k][leg])
        assert back - k1 <= 2 + late, (leg, back - k1)
    assert summary["falls"] == 0
    assert all(summary["faults"]["nodes"][leg]["stale"] >= 1 for leg in OTHERS)
    if kind == "bus_off":
        assert summary["faults"]["nodes"]["R2"]["bus_off_events"] == 1
        assert summary["faults"]["nodes"]["R2"]["error_frames"] == faults.TEC_BUS_OFF // faults.TEC_PER_ERROR
    # back in coordination within 2 of its steps: from its third lift-off after t1 on, R2's
    # phases to its contralateral and ipsilateral neighbours are those of the fault-free walk
    lo = _lift_offs(s, "R2")
    t_rejoin = lo[lo >= t1][2]
    for ref_leg in ("L2", "R1"):
        p_ref, _ = analysis.circular_mean(_phases(ref, "R2", ref_leg, t_rejoin))
        for p in _phases(s, "R2", ref_leg, t_rejoin):
            assert _circ(p, p_ref) <= 0.1, (ref_leg, p, p_ref)


def test_reset_leg_rejoins_within_two_steps(tmp_path):
    t0 = 4.0
    _, ref, _ = _run(tmp_path, "ref", duration_s=8.0)
    summary, s, tables = _run(tmp_path, "reset", duration_s=8.0, fault=[{"kind": "reset", "leg": "R2", "t_s": t0}])
    assert summary["falls"] == 0
    assert summary["faults"]["nodes"]["R2"]["resets"] == 1
    beats = _frames(tmp_path / "reset", "HEARTBEAT_R2", t0, t0 + 0.2)
    assert beats[0][1]["UPTIME"] < 0.05  # the board really booted again (ms since boot)
    k0 = round(t0 * 100)
    # its neighbours trust it again within 3 ticks (a restarted ALIVE counter is a jump)
    assert all("R2" in tables[k][leg] for leg in OTHERS for k in range(k0 + 3, k0 + 50))
    lo = _lift_offs(s, "R2")
    t_rejoin = lo[lo >= t0][1]  # after 2 of its steps
    for ref_leg in ("L2", "R1", "R3"):
        p_ref, _ = analysis.circular_mean(_phases(ref, "R2", ref_leg, t0 - 2.0))
        for p in _phases(s, "R2", ref_leg, t_rejoin):
            assert _circ(p, p_ref) <= 0.1, (ref_leg, p, p_ref)


def test_lost_body_command_brings_every_leg_to_a_safe_stand(tmp_path):
    t0, t1 = 4.0, 5.5
    summary, s, _ = _run(tmp_path, "body", duration_s=8.5,
                         fault=[{"kind": "silent", "leg": "BODY", "t_s": t0, "duration_s": t1 - t0}])
    limit = t0 + 0.1 + 0.01  # WN_NODE_BODY_TIMEOUT_MS after the last command, plus a tick
    for leg in LEGS:
        lo = _lift_offs(s, leg)
        assert not any((lo >= limit) & (lo < t1)), leg  # no new return stroke
    stand = (s.t >= t0 + 0.5) & (s.t < t1)
    assert not s.swing[:, stand].any()        # every leg in stance 0.5 s after the loss
    assert s.contact[:, stand].all()
    assert summary["falls"] == 0
    # the walk resumes: every leg steps again and the body moves on
    for leg in LEGS:
        lo = _lift_offs(s, leg)
        assert sum((lo >= t1) & (lo < t1 + 2.5)) >= 2, leg
    after = (s.t >= t1) & (s.t <= t1 + 2.5)
    assert s.body_x[after][-1] - s.body_x[after][0] > 0.5 * 0.12 * 2.5
    during = (s.t >= t0 + 0.5) & (s.t < t1)
    assert abs(s.body_x[during][-1] - s.body_x[during][0]) < 0.01  # it stood


def test_rogue_on_a_legs_id_is_detected_reported_and_not_trusted(tmp_path):
    t0, t1 = 4.0, 5.5
    summary, s, tables = _run(tmp_path, "rogue", duration_s=8.0,
                              fault=[{"kind": "rogue", "leg": "R2", "t_s": t0, "duration_s": t1 - t0}])
    nodes = summary["faults"]["nodes"]
    assert summary["falls"] == 0
    assert nodes["R2"]["own_id_conflicts"] >= 150   # the real R2 hears its id from someone else
    for leg in OTHERS:                              # its neighbours see the ALIVE counter jump
        assert nodes[leg]["alive_drops"] >= 100, leg
    k0, k1 = round(t0 * 100), round(t1 * 100)
    for leg in OTHERS:  # the id is not trusted while two boards send it
        assert all("R2" not in tables[k][leg] for k in range(k0 + 2, k1)), leg
        assert all("R2" in tables[k][leg] for k in range(k1 + 3, k1 + 50)), leg
    # DIAGNOSTICS reports it: R2 counts own-id frames, L2 counts ALIVE drops and marks R2
    diag_r2 = _frames(tmp_path / "rogue", "DIAGNOSTICS_R2", t0 + 0.5, t1 + 0.5)
    assert any(d["DROP_OWN_ID"] > 0 for _, d in diag_r2)
    diag_l2 = _frames(tmp_path / "rogue", "DIAGNOSTICS_L2", t0 + 0.5, t1)
    assert diag_l2 and all(d["DROP_ALIVE"] > 0 and d["STALE_NEIGHBOURS"] & (1 << LEGS.index("R2"))
                           for _, d in diag_l2)


def test_babbling_node_the_emergency_stop_still_gets_through():
    fw = Firmware()
    ch = "babble-estop"
    fault = faults.Fault(kind="babble", rate_hz=6000.0, t_s=0.3)
    with LegNetwork(fw, interface="walknet-sim", channel=ch) as net:
        inj = faults.FaultInjector([fault], 1, net, fw, PERIOD_MS, ch)
        q = fw.config("L1")["geometry"]["q_rest"]
        sensors = {leg: (q, True) for leg in LEGS}
        for k in range(60):
            net.tick(k * PERIOD_MS, sensors, walk=True, speed=0.12)
        walking_before = {leg: nb.node.command[0] for leg, nb in net.nodes.items()}
        net.body.emergency_stop(60 * PERIOD_MS)  # sent into the babble
        net.tick(60 * PERIOD_MS, sensors, walk=True, speed=0.12)
        net.tick(61 * PERIOD_MS, sensors, walk=True, speed=0.12)
        assert all(nb.node.estop for nb in net.nodes.values())  # latched at the next step
        # nothing else got through: the babble (0x008) beats BODY_COMMAND and every leg frame
        assert not any(walking_before.values())  # the body command went stale: legs stand
        assert all(nb.node.valid_neighbours() == set() for nb in net.nodes.values())
        assert inj.arbiter.stats["saturated_ticks"] >= 25
        late = [m.arbitration_id for m in net.sniffer.frames if m.timestamp >= 0.35]
        assert set(late) == {faults.BABBLE_ID, 0x007}
        inj.close()


def test_babble_below_bus_capacity_costs_nothing_above_it_the_legs_stand(tmp_path):
    t0, t1 = 2.0, 4.0
    base, _, _ = _run(tmp_path, "base", duration_s=6.0)
    low, _, _ = _run(tmp_path, "low", duration_s=6.0,
                     fault=[{"kind": "babble", "rate_hz": 1500, "t_s": t0, "duration_s": t1 - t0}])
    high, s, _ = _run(tmp_path, "high", duration_s=6.0,
                      fault=[{"kind": "babble", "rate_hz": 6000, "t_s": t0, "duration_s": t1 - t0}])
    assert low["body_distance_m"] == pytest.approx(base["body_distance_m"], rel=0.01)
    assert high["falls"] == 0
    for leg in LEGS:  # no BODY_COMMAND gets through: no new return stroke, then walking again
        lo = _lift_offs(s, leg)
        assert not any((lo >= t0 + 0.12) & (lo < t1)), leg
        assert any(lo >= t1), leg
    assert high["faults"]["bus"]["saturated_ticks"] >= 190
    assert high["body_distance_m"] < base["body_distance_m"]


def test_fault_windows_are_marked_in_gait_png(tmp_path):
    from walknet_sim import plots

    summary, _, _ = _run(tmp_path, "m", duration_s=2.0,
                         fault=[{"kind": "silent", "leg": "R2", "t_s": 0.5, "duration_s": 0.5},
                                {"kind": "burst", "t_s": 1.0, "duration_s": 0.2}])
    w = plots.fault_windows(tmp_path / "m", 2.0)
    assert w["R2"] == [(0.5, 0.5), (1.0, pytest.approx(0.2))]
    assert w["L1"] == [(1.0, pytest.approx(0.2))]  # a bus-wide fault marks every leg
    path = plots.plot_gait(tmp_path / "m")
    assert path.exists() and path.stat().st_size > 10_000
    assert math.isclose(summary["sim_time_s"], 2.0)


def test_the_fault_scenarios_are_valid_and_cover_every_kind():
    """scenarios/faults_*.toml (docs/faults.md's table; tools/experiment_faults.py runs them)."""
    files = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("faults_*.toml"))
    kinds = set()
    for f in files:
        sc = scenario.load(f)
        assert sc.fault, f
        kinds |= {x.kind for x in sc.fault}
    assert kinds == set(faults.KINDS)
