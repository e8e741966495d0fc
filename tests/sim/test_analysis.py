"""Gait measures (walknet_sim.analysis) and the run files (walknet_sim.recorder) on synthetic
gaits whose answer is known by construction: leg j swings when ((k - o_j) mod P) < S."""

import json
import math

import numpy as np
import pytest

from walknet_sim import analysis as an
from walknet_sim import recorder, synthetic as sy
from walknet_sim.recorder import LEGS

DT = 0.01


def expected_liftoffs(n, P, offset_ticks):
    # ticks k >= 1 where the swing phase begins: (k - o) mod P == 0
    return sum(1 for k in range(1, n) if (k - offset_ticks) % P == 0)


@pytest.mark.parametrize("kind", ["tripod", "tetrapod", "wave"])
def test_ideal_gait_class_fraction_is_one(kind):
    s = sy.ideal_series(kind, 12.0)
    m = an.metrics_from_trace(s)
    f = m["gait_fractions"]
    assert f[kind] == 1.0
    assert sum(f.values()) == pytest.approx(1.0)
    for other in an.GAIT_CLASSES:
        if other != kind:
            assert f[other] == 0.0


@pytest.mark.parametrize("kind", ["tripod", "tetrapod", "wave"])
def test_durations_steps_and_duty_are_exact(kind):
    P, S, offs = sy.IDEAL_GAITS[kind]
    n = 1200
    s = sy.ideal_series(kind, n * DT)
    m = an.metrics_from_trace(s)
    for i, leg in enumerate(LEGS):
        assert m["steps_per_leg"][leg] == expected_liftoffs(n, P, int(round(offs[i] * P)))
        assert m["swing_duration_s"][leg] == pytest.approx(S * DT, abs=1e-9)
        assert m["stance_duration_s"][leg] == pytest.approx((P - S) * DT, abs=1e-9)
        assert m["period_s"][leg] == pytest.approx(P * DT, abs=1e-9)
        assert m["duty_factor"][leg] == pytest.approx(1 - S / P, abs=1e-9)


def test_tripod_phases_and_strength():
    m = an.metrics_from_trace(sy.ideal_series("tripod", 10.0))
    assert m["tripod_coordination_strength"] == pytest.approx(1.0)
    assert m["tripod_group_steps"] > 10
    for e in list(m["phase_ipsilateral"].values()) + list(m["phase_contralateral"].values()):
        assert e["phase"] == pytest.approx(0.5, abs=1e-9)
        assert e["vector_strength"] == pytest.approx(1.0, abs=1e-9)
    assert m["phase_vs_L1"]["R2"]["phase"] == pytest.approx(0.0, abs=1e-9)
    assert m["phase_vs_L1"]["L2"]["phase"] == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize("kind,ipsi,contra", [("tetrapod", 1 / 3, 1 / 3), ("wave", 1 / 6, 0.5)])
def test_neighbour_phases_match_the_reference_table(kind, ipsi, contra):
    m = an.metrics_from_trace(sy.ideal_series(kind, 12.0))
    for e in m["phase_ipsilateral"].values():
        assert e["phase"] == pytest.approx(ipsi, abs=1e-6)
    for e in m["phase_contralateral"].values():
        assert e["phase"] == pytest.approx(contra, abs=1e-6)
    # legs of a tripod group never swing all together in these gaits
    assert m["tripod_coordination_strength"] == pytest.approx(0.0)


def test_tripod_strength_of_a_staggered_group():
    # group {L1,R2,L3}: L1 lifts at 0, R2 5 ticks, L3 10 ticks later, all swing 50 ticks:
    # together 40 ticks out of a 60-tick span -> 2/3; the other group is perfect -> 1.
    n, P, S = 1000, 100, 50
    k = np.arange(n)
    lag = {"L1": 0, "R2": 5, "L3": 10, "R1": 50, "L2": 50, "R3": 50}
    sw = np.array([((k - lag[leg]) % P) < S for leg in LEGS])
    m = an.metrics_from_series(an.series_from_swing(sw, DT))
    by = m["tripod_coordination_strength_by_group"]
    assert by["L1-R2-L3"] == pytest.approx(40 / 60)
    assert by["R1-L2-R3"] == pytest.approx(1.0)
    # the staggered group is not a tripod in the ticks where only part of it swings
    assert 0.5 < m["gait_fractions"]["tripod"] < 1.0


def test_frame_classes_of_chosen_sets():
    cases = {
        ("L1", "R2", "L3"): "tripod", ("R1", "L2", "R3"): "tripod",
        ("L1", "L2", "L3"): "other",
        ("L1", "R2"): "tetrapod", ("L3", "R1"): "tetrapod",
        ("L1", "R1"): "other",      # same segment
        ("L1", "L2"): "other",      # same side
        ("R3",): "wave", (): "all_down",
        ("L1", "R2", "L3", "R1"): "other",
    }
    sw = np.zeros((6, len(cases)), dtype=bool)
    for j, legs in enumerate(cases):
        for leg in legs:
            sw[LEGS.index(leg), j] = True
    cls = an.gait_class_per_tick(sw)
    assert [an.GAIT_CLASSES[c] for c in cls] == list(cases.values())


def test_rule1_coupling_and_duerr_coupling():
    s = sy.ideal_series("tripod", 10.0)
    m = an.metrics_from_trace(s)
    # anterior neighbour never swings while the posterior one does, and swings half the time
    for v in m["rule1_coupling"].values():
        assert v == pytest.approx(-0.5, abs=0.01)
    c = an.coupling_strength(s, "L2", "L1", delays_s=[0.0, 0.25, 0.6])
    assert c[0] == pytest.approx(-0.5, abs=0.01)   # sender just lifted: receiver in stance
    assert c[2] == pytest.approx(0.5, abs=0.01)    # half a cycle later: receiver swings


def test_partial_swings_at_the_ends_are_not_counted():
    sw = np.zeros((6, 100), dtype=bool)
    sw[0, :10] = True      # already swinging at the start: its touchdown at tick 10
    sw[0, 40:60] = True    # one complete swing of 20 ticks
    sw[0, 90:] = True      # lifted, not yet down at the end
    m = an.metrics_from_series(an.series_from_swing(sw, DT))
    assert m["steps_per_leg"]["L1"] == 2
    assert m["swing_duration_s"]["L1"] == pytest.approx(0.20)
    assert m["stance_duration_s"]["L1"] == pytest.approx(np.mean([0.30, 0.30]))
    assert m["steps_per_leg"]["L2"] == 0 and m["swing_duration_s"]["L2"] is None


def test_speed_and_distance():
    s = sy.ideal_series("tripod", 5.0, speed=0.12)
    m = an.metrics_from_trace(s)
    assert m["body_distance_m"] == pytest.approx(0.12 * (s.t[-1] - s.t[0]))
    assert m["mean_body_speed_mps"] == pytest.approx(0.12)
    assert m["stance_foot_speed_mps"] == pytest.approx(0.12, rel=1e-6)


def test_skip_drops_the_start():
    s = sy.ideal_series("tripod", 10.0)
    full = an.metrics_from_trace(s)
    part = an.metrics_from_trace(s, skip_s=5.0)
    assert part["ticks"] == full["ticks"] - 500
    assert sum(part["steps_per_leg"].values()) < sum(full["steps_per_leg"].values())


def test_trace_round_trip_through_csv(tmp_path):
    s = sy.ideal_series("tetrapod", 4.0)
    sy.write_trace(tmp_path / "trace.csv", s)
    back = an.as_series(tmp_path)        # a run dir works too
    assert np.array_equal(back.swing, s.swing)
    assert np.allclose(back.foot_x, s.foot_x, atol=1e-6)
    assert np.allclose(back.q, s.q, atol=1e-6)
    assert an.metrics_from_trace(back)["gait_fractions"] == an.metrics_from_trace(s)["gait_fractions"]


def test_missing_rows_repeat_the_previous_tick(tmp_path):
    s = sy.ideal_series("tripod", 1.0)
    sy.write_trace(tmp_path / "trace.csv", s)
    lines = (tmp_path / "trace.csv").read_text().splitlines()
    # drop R3's row of tick 30 (header is line 0, rows are tick-major in LEGS order)
    del lines[1 + 30 * 6 + 5]
    (tmp_path / "trace.csv").write_text("\n".join(lines) + "\n")
    back = an.as_series(tmp_path / "trace.csv")
    assert back.missing["R3"] == 1 and back.missing["L1"] == 0
    assert back.swing[5, 30] == s.swing[5, 29]


# ------------------------------------------------------------------------------------------
# recorder
# ------------------------------------------------------------------------------------------

def test_trace_writer_is_byte_reproducible_and_fixed(tmp_path):
    s = sy.ideal_series("wave", 2.0)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    sy.write_trace(a, s)
    sy.write_trace(b, s)
    assert a.read_bytes() == b.read_bytes()
    lines = a.read_text().splitlines()
    assert lines[0] == ",".join(recorder.TRACE_COLUMNS)
    assert len(lines) == 1 + 6 * s.n
    first = lines[1].split(",")
    assert first[1] == "L1" and first[2] in ("0", "1")
    assert all(len(v.split(".")[1]) == 6 for v in first[4:])


def test_format_float_never_writes_negative_zero():
    assert recorder.format_float(-1e-9) == "0.000000"
    assert recorder.format_float(-0.0) == "0.000000"
    assert recorder.format_float(-0.0000005001) == "-0.000001"
    assert recorder.format_float(float("nan")) == "nan"


def test_trace_writer_refuses_incomplete_rows(tmp_path):
    with recorder.TraceWriter(tmp_path / "t.csv") as w:
        with pytest.raises(KeyError):
            w.write_row(t_s=0.0, leg="L1", swing=0)


def test_summary_is_sorted_and_stable(tmp_path):
    summ = {"b": 1, "a": {"y": np.float64(0.1 + 0.2), "x": np.int64(3)}, "nan": float("nan"),
            "arr": np.array([1.5, 2.5]), "neg0": -0.0}
    p = recorder.write_summary(tmp_path / "summary.json", summ)
    text = p.read_text()
    assert text == recorder.summary_text(dict(reversed(list(summ.items()))))
    d = json.loads(text)
    assert list(d) == sorted(d)
    assert d["a"] == {"x": 3, "y": 0.3} and d["nan"] is None and d["arr"] == [1.5, 2.5]
    assert "-0.0" not in text


def test_metrics_are_json_serialisable(tmp_path):
    m = an.metrics_from_trace(sy.ideal_series("tripod", 3.0))
    recorder.write_summary(tmp_path / "s.json", m)
    back = json.loads((tmp_path / "s.json").read_text())
    assert back["gait_fractions"]["tripod"] == 1.0
    assert not any(isinstance(v, float) and math.isnan(v) for v in back.values())
