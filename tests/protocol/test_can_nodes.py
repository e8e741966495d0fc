"""Six firmware leg nodes (host library through cffi) on a python-can virtual bus.

Synthetic sensors: an ideal servo (the joint angles of a tick are the targets of the
last one), ground contact whenever the leg reports stance. A separate sniffer Bus decodes
what the legs exchange with the DBC.
"""
import itertools

import can
import pytest

from walknet_sim import protocol
from walknet_sim.bus import LegNetwork, open_bus
from walknet_sim.firmware import LEGS, make_cdef

_chan = itertools.count()
PERIOD_MS = 10


def channel():
    return f"walknet-test-{next(_chan)}"


class Run:
    """A LegNetwork driven with ideal-servo sensors; records each leg's own state per tick."""

    def __init__(self, fw, log_path=None, speed=0.1, legs=LEGS):
        self.net = LegNetwork(fw, channel=channel(), log_path=log_path, log_channel="can0", legs=legs)
        self.q = {leg: list(fw.config(leg)["geometry"]["q_rest"]) for leg in LEGS}
        self.gc = {leg: True for leg in LEGS}
        self.own = []  # per tick: {leg: own state}
        self.speed = speed
        self.t = 0

    def tick(self, walk=True):
        sensors = {leg: (self.q[leg], self.gc[leg]) for leg in LEGS}
        targets = self.net.tick(self.t, sensors, walk=walk, speed=self.speed)
        self.own.append({leg: self.net.nodes[leg].node.own_state() for leg in LEGS})
        for leg in LEGS:
            self.q[leg] = targets[leg]
            self.gc[leg] = not self.own[-1][leg]["swing"]
        self.t += PERIOD_MS

    def run(self, ticks, **kw):
        for _ in range(ticks):
            self.tick(**kw)
        return self

    def node(self, leg):
        return self.net.nodes[leg].node


def test_cdefs_come_from_the_real_headers():
    cdef = make_cdef()
    assert "wn_node_t" in cdef and "wn_agent_step" in cdef and "wn_config_default" in cdef
    assert "#" not in cdef


def test_layout_and_config_from_firmware(fw):
    fw.check_layout()  # raises on drift between cffi and the compiler
    cfg = fw.config("L1")
    raw = fw.config_struct("L1")
    assert cfg["movement"]["control_period_ms"] == raw.movement.control_period_ms == PERIOD_MS
    assert cfg["stale_after_ms"] == raw.stale_after_ms > 0
    assert cfg["geometry"]["seg_len"][1] == raw.geometry.seg_len[1] / 65536
    assert fw.config("L1")["geometry"]["hip_x"] > fw.config("L3")["geometry"]["hip_x"]


def test_six_nodes_exchange_frames_that_decode(fw, db, tmp_path):
    r = Run(fw, log_path=tmp_path / "can.log").run(120)
    r.net.close()
    frames = r.net.sniffer.frames
    counts = {}
    for m in frames:
        name, _sig = protocol.decode(m.arbitration_id, m.data, db)  # every frame decodes
        counts[name] = counts.get(name, 0) + 1
        assert m.dlc == db.get_message_by_frame_id(m.arbitration_id).length
    for leg in LEGS:
        assert counts[f"LEG_STATE_{leg}"] == 120          # every tick
        assert counts[f"HEARTBEAT_{leg}"] == 12           # t = 0, 100, ..., 1100 ms
        assert counts[f"DIAGNOSTICS_{leg}"] == 1          # t = 1000 ms
    assert counts["BODY_COMMAND"] == 60                   # every 20 ms
    # ALIVE advances by one per frame, for every leg
    for leg in LEGS:
        alive = [db.decode_message(m.arbitration_id, m.data)["ALIVE"] for m in frames
                 if m.arbitration_id == protocol.leg_state_id(leg)]
        assert all((b - a) % 16 == 1 for a, b in zip(alive, alive[1:]))
    # the log file holds the same frames, decodable with the DBC
    logged = list(can.LogReader(str(tmp_path / "can.log")))
    assert len(logged) == len(frames)
    for m in logged:
        db.decode_message(m.arbitration_id, m.data)
    for leg in LEGS:
        assert r.node(leg).drops() == dict.fromkeys(("dlc", "unknown_id", "range", "alive", "own_id"), 0)


def test_state_reaches_the_neighbours_tables(fw):
    r = Run(fw).run(30)
    last_sent = r.own[-2]  # what each leg sent in the previous tick
    for receiver in LEGS:
        node = r.node(receiver)
        assert node.valid_neighbours() == set(LEGS) - {receiver}
        for sender in set(LEGS) - {receiver}:
            got, sent = node.neighbour(sender), last_sent[sender]
            assert got["swing"] == sent["swing"] and got["ground_contact"] == sent["ground_contact"]
            for k in ("foot_x", "foot_z", "pep_x"):
                assert abs(got[k] - sent[k]) <= 0.00005 + 1 / 65536  # 0.1 mm resolution
            assert got["ms_since_touchdown"] == sent["ms_since_touchdown"]
    r.net.close()


def test_stepping_order_does_not_matter(fw):
    """Every leg sees the frames of the previous tick, whatever order the harness steps the
    legs in: stepping them backwards gives every leg the same states tick by tick."""
    forward = Run(fw).run(200)
    backward = Run(fw, legs=tuple(reversed(LEGS))).run(200)
    assert any(t[leg]["swing"] for t in forward.own for leg in LEGS)  # it walked
    assert forward.own == backward.own
    forward.net.close()
    backward.net.close()


def test_silenced_node_goes_stale_within_documented_time(fw):
    """A leg that goes silent drops out of every neighbour's table exactly when the node
    layer documents it: stale_after_ms after its last frame arrived (docs/can_protocol.md:
    at most stale_after_ms + 2 control periods after that frame was sent)."""
    r = Run(fw).run(50)
    stale_after = fw.config("L2")["stale_after_ms"]
    r.net.silenced.add("L2")
    last_sent_ms = r.t - PERIOD_MS  # its last frame went out in the previous tick
    gone_at = None
    for _ in range(20):
        now = r.t
        r.tick()
        valid = {leg: "L2" in r.node(leg).valid_neighbours() for leg in set(LEGS) - {"L2"}}
        assert len(set(valid.values())) == 1  # every neighbour decides alike
        if not any(valid.values()):
            gone_at = now
            break
    assert gone_at is not None, "L2 never became stale"
    assert gone_at - last_sent_ms == stale_after + 2 * PERIOD_MS  # 70 ms with the defaults
    for leg in set(LEGS) - {"L2"}:
        assert r.node(leg).counters()["stale_events"] == 1
    r.net.close()


def test_same_run_gives_byte_identical_log(fw, tmp_path):
    for name in ("a.log", "b.log"):
        r = Run(fw, log_path=tmp_path / name).run(60)
        r.net.close()
    a, b = (tmp_path / "a.log").read_bytes(), (tmp_path / "b.log").read_bytes()
    assert a == b and len(a) > 1000
    first = a.decode().splitlines()[0]
    assert first.startswith("(0.000000)")  # simulation time, not wall clock


def test_body_command_silence_makes_the_legs_stand(fw):
    r = Run(fw).run(10)
    assert all(r.node(leg).command[0] for leg in LEGS)
    assert r.node("L1").state == "walking"
    r.net.body.next_ms = 10**9  # the body node stops sending
    r.run(11)  # 110 ms > WN_NODE_BODY_TIMEOUT_MS (100) after the last command
    for leg in LEGS:
        assert r.node(leg).command == (False, 0.0)
        assert r.node(leg).state == "standby"
    r.net.close()


def test_emergency_stop_over_the_bus_holds_joints(fw, db):
    r = Run(fw).run(20)
    r.net.body.emergency_stop(r.t, stop=True, reason=1)
    r.tick()
    held = {leg: list(r.q[leg]) for leg in LEGS}
    for leg in LEGS:
        assert r.node(leg).estop and r.node(leg).state == "fault"
    for _ in range(5):
        r.q = {leg: [a + 0.01 for a in r.q[leg]] for leg in LEGS}  # the legs are pushed
        r.tick()
    for leg in LEGS:
        assert r.node(leg).joint_targets() == pytest.approx(held[leg], abs=2 / 65536)
    hb = [db.decode_message(m.arbitration_id, m.data, decode_choices=True)
          for m in r.net.sniffer.frames[-60:] if m.arbitration_id >> 4 == protocol.FN_HEARTBEAT]
    assert all(h["STATE"] == "fault" for h in hb)
    r.net.body.emergency_stop(r.t, stop=False)  # released by the body
    r.tick()
    r.tick()
    assert not any(r.node(leg).estop for leg in LEGS)
    r.net.close()


def test_malformed_frame_on_the_bus_is_counted_by_every_leg(fw):
    r = Run(fw)
    r.run(3)
    chan = r.net.nodes["L1"].bus.channel_id
    rogue = open_bus("virtual", chan)
    rogue.send(can.Message(arbitration_id=protocol.leg_state_id("R3"), data=b"\0" * 5, is_extended_id=False))
    rogue.send(can.Message(arbitration_id=0x7FF, data=b"\0", is_extended_id=False))
    r.tick()
    for leg in LEGS:
        d = r.node(leg).drops()
        assert d["unknown_id"] == 1
        assert d["own_id" if leg == "R3" else "dlc"] == 1
    rogue.shutdown()
    r.net.close()


def test_a_speed_above_the_supported_range_is_clipped_and_counted(fw):
    """BODY_COMMAND carries up to 2 m/s; the legs take at most WN_SPEED_MAX and count every
    command they clipped (summary.json's node_counters.<leg>.clipped)."""
    top = fw.speed_range()[1]
    ok = Run(fw, speed=0.12).run(12)
    fast = Run(fw, speed=0.6).run(12)
    for leg in LEGS:
        assert ok.node(leg).counters()["clipped"] == 0
        assert fast.node(leg).counters()["clipped"] >= 1
        assert fast.node(leg).command[1] == pytest.approx(top, abs=1e-4)  # what the agent gets
    ok.net.close()
    fast.net.close()
