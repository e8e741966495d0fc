"""walknet.dbc: loads with cantools, follows the id scheme, carries the agreed names."""
import subprocess
import sys

from walknet_sim import protocol
from walknet_sim.paths import DBC_PATH, ROOT

LEGS = protocol.LEGS


def test_dbc_is_what_the_template_writes(tmp_path):
    out = tmp_path / "w.dbc"
    subprocess.run([sys.executable, str(ROOT / "can_protocol/tools/make_dbc.py"), str(out)], check=True)
    assert out.read_text() == DBC_PATH.read_text()


def test_classic_frames_unique_ids(db):
    ids = [m.frame_id for m in db.messages]
    # + BOARD_DIAGNOSTICS of 6 legs and of no leg, + UDS request/response of 6 legs and of no leg, functional
    assert len(ids) == len(set(ids)) == 7 + 1 + 3 * 6 + 7 + 2 * 7 + 1
    for m in db.messages:
        assert not m.is_extended_frame and m.frame_id <= 0x7FF and m.length <= 8


def test_id_scheme_function_high_node_low(db):
    for leg in LEGS:
        n = protocol.NODE_ID[leg]
        assert db.get_message_by_name(f"LEG_STATE_{leg}").frame_id == 0x20 | n
        assert db.get_message_by_name(f"HEARTBEAT_{leg}").frame_id == 0x70 | n
        assert db.get_message_by_name(f"DIAGNOSTICS_{leg}").frame_id == 0x50 | n
        assert db.get_message_by_name(f"EMERGENCY_STOP_{leg}").frame_id == n
        assert db.get_message_by_name(f"LEG_STATE_{leg}").senders == [leg]
    assert db.get_message_by_name("EMERGENCY_STOP").frame_id == 7
    assert db.get_message_by_name("BODY_COMMAND").frame_id == 0x17
    # urgency wins arbitration whatever the node: every stop < every command < every state
    stops = [m.frame_id for m in db.messages if m.name.startswith("EMERGENCY_STOP")]
    states = [m.frame_id for m in db.messages if m.name.startswith("LEG_STATE")]
    assert max(stops) < 0x17 < min(states)
    assert max(states) < min(m.frame_id for m in db.messages if m.name.startswith(("HEARTBEAT", "DIAGNOSTICS")))


def test_update_protocol_ids_below_every_walking_frame(db):
    """UDS on ISO-TP (docs/flashing.md): 0x700 + node requests, 0x708 + node responses, 0x7DF
    functional, and every one of them loses arbitration against every walking frame."""
    uds = {m.name: m.frame_id for m in db.messages if m.name.startswith("UDS_")}
    for leg in LEGS:
        n = protocol.NODE_ID[leg]
        assert uds[f"UDS_REQUEST_{leg}"] == 0x700 + n and uds[f"UDS_RESPONSE_{leg}"] == 0x708 + n
    assert uds["UDS_REQUEST_UNCONFIGURED"] == 0x700 and uds["UDS_RESPONSE_UNCONFIGURED"] == 0x708
    assert uds["UDS_FUNCTIONAL_REQUEST"] == 0x7DF
    walking = [m.frame_id for m in db.messages if not m.name.startswith("UDS_")]
    assert max(walking) < min(uds.values())
    assert all(db.get_message_by_frame_id(i).length == 8 for i in uds.values())


def test_agreed_signal_names_and_units(db):
    bc = db.get_message_by_name("BODY_COMMAND")
    assert {s.name for s in bc.signals} == {"WALK", "SPEED", "COUNTER"}
    assert bc.get_signal_by_name("SPEED").unit == "m/s"
    for leg in LEGS:
        ls = db.get_message_by_name(f"LEG_STATE_{leg}")
        assert {s.name for s in ls.signals} == {"SWING", "GROUND_CONTACT", "FOOT_X", "FOOT_Z", "PEP_X",
                                                "HELD_BACK", "TIME_SINCE_TOUCHDOWN", "ALIVE"}
        assert ls.get_signal_by_name("ALIVE").length == 4
        for name in ("FOOT_X", "FOOT_Z", "PEP_X"):
            s = ls.get_signal_by_name(name)
            assert s.unit == "m" and s.scale <= 0.0001 and s.minimum <= -0.25 and s.maximum >= 0.25
        assert ls.get_signal_by_name("TIME_SINCE_TOUCHDOWN").unit == "s"
        hb = db.get_message_by_name(f"HEARTBEAT_{leg}")
        assert {"STATE", "FW_VERSION", "UPTIME"} <= {s.name for s in hb.signals}
        assert dict(hb.get_signal_by_name("STATE").choices) == {0: "boot", 1: "standby", 2: "walking", 3: "fault"}
        dg = db.get_message_by_name(f"DIAGNOSTICS_{leg}")
        names = {s.name for s in dg.signals}
        assert {"STALE_NEIGHBOURS", "STEP_OVERRUNS"} <= names
        assert {"DROP_DLC", "DROP_UNKNOWN_ID", "DROP_RANGE", "DROP_ALIVE", "DROP_OWN_ID"} <= names


def test_cycle_times_are_attributes(db):
    assert db.get_message_by_name("LEG_STATE_L1").cycle_time == 10  # 100 Hz control rate
    assert db.get_message_by_name("BODY_COMMAND").cycle_time == 20
    assert db.get_message_by_name("HEARTBEAT_R3").cycle_time == 100
    assert db.get_message_by_name("DIAGNOSTICS_R3").cycle_time == 1000
    assert db.get_message_by_name("EMERGENCY_STOP").cycle_time is None  # event


def test_six_leg_states_share_one_layout(db):
    """The node uses one codec for all six LEG_STATE entries: their layouts must be equal."""
    def layout(m):
        return [(s.name, s.start, s.length, s.is_signed, s.scale, s.offset, s.minimum, s.maximum)
                for s in m.signals]
    ref = layout(db.get_message_by_name("LEG_STATE_L1"))
    for leg in LEGS:
        for kind in ("LEG_STATE", "HEARTBEAT", "DIAGNOSTICS"):
            assert layout(db.get_message_by_name(f"{kind}_{leg}")) == layout(db.get_message_by_name(f"{kind}_L1"))
    assert ref
