"""can.log reading (walknet_sim.canlog): candump -L parsing, decoding with the project's DBC,
per-tick series, metrics from the log alone, and the comparison with trace.csv."""

import numpy as np
import pytest

from walknet_sim import analysis as an
from walknet_sim import canlog, synthetic as sy
from walknet_sim.paths import DBC_PATH
from walknet_sim.recorder import LEGS

pytestmark = pytest.mark.skipif(not DBC_PATH.exists(), reason="can_protocol/walknet.dbc missing")


@pytest.fixture(scope="module")
def db():
    return canlog.load_dbc()


def test_parse_line_forms():
    f = canlog.parse_line("(1.230000) vcan0 021#0102030405060708")
    assert (f.t, f.channel, f.can_id, f.data, f.extended) == (1.23, "vcan0", 0x21,
                                                              bytes(range(1, 9)), False)
    f = canlog.parse_line("(0.5) can1 12345678#AB")
    assert f.extended and f.can_id == 0x12345678 and f.data == b"\xab"
    assert canlog.parse_line("(0.5) vcan0 017#R") == "remote"
    assert canlog.parse_line("(0.5) vcan0 017#") .data == b""
    for bad in ["", "garbage", "(x) vcan0 021#00", "(1.0) vcan0 021#0", "(1.0) vcan0 921#00",
                "(1.0) vcan0 021#001122334455667788", "1.0 vcan0 021#00", "(1.0) vcan0 02G#00"]:
        assert canlog.parse_line(bad) is None, bad


def test_format_line_is_read_back():
    line = canlog.format_line(12.345678, 0x21, b"\x01\xff", "vcan0")
    assert line == "(12.345678) vcan0 021#01FF"
    f = canlog.parse_line(line)
    assert f.t == pytest.approx(12.345678) and f.data == b"\x01\xff"


@pytest.mark.parametrize("kind", ["tripod", "tetrapod", "wave"])
def test_round_trip_metrics_agree(tmp_path, kind):
    s = sy.ideal_series(kind, 8.0)
    sy.write_run(tmp_path, s)
    log = canlog.load_log(tmp_path / "can.log")
    assert np.array_equal(log.series.swing, s.swing)
    assert np.array_equal(log.series.contact, s.contact)
    assert np.abs(log.series.foot_x - s.foot_x).max() <= 1e-4 + 1e-9   # one LSB of FOOT_X
    assert log.stats.malformed == 0 and sum(log.stats.alive_gaps.values()) == 0
    m_can = canlog.metrics_from_log(log)
    m_tr = an.metrics_from_trace(tmp_path / "trace.csv")
    for key in ("steps_per_leg", "gait_fractions", "swing_duration_s", "stance_duration_s"):
        assert m_can[key] == m_tr[key]
    assert m_can["tripod_coordination_strength"] == m_tr["tripod_coordination_strength"]
    assert m_can["speed_command_mps"] == pytest.approx(m_tr["mean_body_speed_mps"], abs=1e-4)
    rep = canlog.analyze_run(tmp_path)
    assert rep["agree"] is True, canlog.format_report(rep)
    assert rep["lag_ticks"] == 0 and rep["common_ticks"] == s.n
    assert "AGREE" in canlog.format_report(rep)


def test_log_is_readable_by_python_can(tmp_path):
    import can
    s = sy.ideal_series("tripod", 1.0)
    canlog.write_log_from_series(tmp_path / "can.log", s)
    msgs = list(can.LogReader(str(tmp_path / "can.log")))
    frames, _ = canlog.read_log(tmp_path / "can.log")
    assert len(msgs) == len(frames) == s.n * 6 + s.n // 2
    assert all(bytes(m.data) == f.data and m.arbitration_id == f.can_id
               for m, f in zip(msgs, frames))


def test_malformed_lines_are_counted_and_skipped(tmp_path):
    s = sy.ideal_series("tripod", 3.0)
    sy.write_run(tmp_path, s)
    p = tmp_path / "can.log"
    lines = p.read_text().splitlines()
    lines.insert(10, "this is not a frame")
    lines.insert(20, "(0.1) vcan0 021#12345")            # odd number of hex digits
    lines.insert(30, "(0.2) vcan0 7FF#0011")              # well-formed, id unknown to the DBC
    lines.insert(40, "(0.2) vcan0 021#00")                # LEG_STATE_L1 too short to decode
    p.write_text("\n".join(lines) + "\n")
    rep = canlog.analyze_run(tmp_path)
    c = rep["can_metrics"]["can"]
    assert c["malformed"] == 2 and c["malformed_lines"] == [11, 21]
    assert c["unknown_id"] == 1 and c["undecodable"] == 1
    assert rep["agree"] is True, canlog.format_report(rep)


def test_lost_frames_are_filled_and_seen_in_alive(tmp_path):
    s = sy.ideal_series("tripod", 3.0)
    sy.write_run(tmp_path, s)
    p = tmp_path / "can.log"
    # drop L2's frame of tick 100 (id 0x022 at t = 1.000000)
    lines = [ln for ln in p.read_text().splitlines() if not ln.startswith("(1.000000) vcan0 022#")]
    p.write_text("\n".join(lines) + "\n")
    log = canlog.load_log(p)
    assert log.stats.alive_gaps["L2"] == 1 and log.stats.alive_gaps["L1"] == 0
    assert log.series.missing["L2"] == 1
    assert log.series.swing[1, 100] == s.swing[1, 99]


def test_a_changed_tick_is_found(tmp_path, db):
    s = sy.ideal_series("tripod", 4.0)
    sy.write_run(tmp_path, s)
    bad = sy.ideal_series("tripod", 4.0)
    bad.swing[0, 200] = ~bad.swing[0, 200]       # one tick of L1 flipped, only in the log
    canlog.write_log_from_series(tmp_path / "can.log", bad)
    rep = canlog.analyze_run(tmp_path)
    assert rep["agree"] is False
    assert "mismatched_ticks.swing" in rep["comparison"]["disagree"]
    assert "BAD" in canlog.format_report(rep)


def test_constant_lag_is_aligned(tmp_path):
    # frames stamped one tick late (e.g. sent at the end of the tick): still agree
    s = sy.ideal_series("wave", 6.0)
    sy.write_run(tmp_path, s)
    late = sy.ideal_series("wave", 6.0)
    late.t = np.round(late.t + 0.01, 6)
    canlog.write_log_from_series(tmp_path / "can.log", late)
    rep = canlog.analyze_run(tmp_path)
    assert rep["lag_ticks"] == 1
    assert rep["agree"] is True, canlog.format_report(rep)


def test_position_tolerance(tmp_path):
    s = sy.ideal_series("tripod", 3.0)
    sy.write_run(tmp_path, s)
    off = sy.ideal_series("tripod", 3.0)
    off.foot_x = off.foot_x + 0.005                 # 5 mm: beyond the 2 mm tolerance
    canlog.write_log_from_series(tmp_path / "can.log", off)
    rep = canlog.analyze_run(tmp_path)
    assert rep["comparison"]["disagree"] == ["max_abs.foot_x_m"]
    assert canlog.analyze_run(tmp_path, pos_tol_m=0.006)["agree"] is True


def test_bus_load_of_the_synthetic_log(tmp_path):
    s = sy.ideal_series("tripod", 2.0)
    sy.write_run(tmp_path, s)
    m = canlog.metrics_from_log(tmp_path / "can.log")
    # 6 LEG_STATE frames (8 bytes) per 10 ms tick + BODY_COMMAND (3 bytes) every 20 ms, with
    # worst-case bit stuffing: 135 bits for 8 bytes, 85 for 3 (47 + 8n + (33 + 8n) // 4)
    bits_per_s = (6 * 135 + 0.5 * 85) / 0.01
    assert m["can"]["bus_load_500k"] == pytest.approx(bits_per_s / 500_000, rel=0.01)


def test_every_leg_message_is_known(db):
    for leg in LEGS:
        msg = db.get_message_by_name(f"LEG_STATE_{leg}")
        names = {sg.name for sg in msg.signals}
        assert {"SWING", "GROUND_CONTACT", "FOOT_X", "FOOT_Z", "PEP_X",
                "TIME_SINCE_TOUCHDOWN", "ALIVE"} <= names
