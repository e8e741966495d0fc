"""The coordination measures of recovery.py on synthetic swing patterns with a known answer."""
from __future__ import annotations

import numpy as np
import pytest

from walknet_sim import analysis as an
from walknet_sim import recovery as rc
from walknet_sim.recorder import LEGS
from walknet_sim.synthetic import IDEAL_GAITS

DT = 0.01


def ideal(gait: str, cycles: int) -> np.ndarray:
    period, swing, offsets = IDEAL_GAITS[gait]
    k = np.arange(period * cycles)
    return np.array([((k - round(o * period)) % period) < swing for o in offsets])


@pytest.mark.parametrize("gait", sorted(IDEAL_GAITS))
def test_a_regular_gait_is_regular_from_the_start(gait):
    m = rc.regularity(an.series_from_swing(ideal(gait, 8), DT))
    assert m == {"regular_from_s": 0.0, "steps_to_regular": 0, "neighbour_overlap_s": 0.0,
                 "neighbour_overlaps": 0}


def test_in_phase_neighbours_until_they_part():
    sw = ideal("tripod", 10)
    period, swing, _ = IDEAL_GAITS["tripod"]
    # R1 swings with L1 (its contralateral neighbour) for its first three cycles
    sw[LEGS.index("R1"), :3 * period] = sw[LEGS.index("L1"), :3 * period]
    m = rc.regularity(an.series_from_swing(sw, DT))
    last_overlap_end = (2 * period + swing) * DT
    assert m["regular_from_s"] == pytest.approx(last_overlap_end)
    # L1's lift-offs at 1 and 2 periods come before it (a swing under way at t = 0 is no
    # lift-off, as in steps_per_leg)
    assert m["steps_to_regular"] == 2
    # each of those swings overlaps L1's (contralateral) and R2's (ipsilateral, L1's group)
    assert m["neighbour_overlaps"] == 6
    assert m["neighbour_overlap_s"] == pytest.approx(6 * swing * DT)


def test_a_shared_tick_at_a_hand_over_is_no_overlap_but_four_are():
    sw = ideal("tripod", 6)
    i = LEGS.index("R1")
    j = np.nonzero(np.diff(sw[i].astype(int)) == -1)[0][0] + 1  # R1's first touchdown
    sw[i, j:j + 2] = True  # R1 touches down two ticks late: shares them with L1's swing
    assert rc.regularity(an.series_from_swing(sw, DT))["neighbour_overlaps"] == 0
    sw[i, j:j + 4] = True  # four ticks: 40 ms > the 30 ms tolerance
    # R1 now shares 40 ms with L1 (contralateral) and with R2 (ipsilateral): two overlaps
    assert rc.regularity(an.series_from_swing(sw, DT))["neighbour_overlaps"] == 2


def test_never_regular_is_none():
    sw = ideal("tripod", 6)
    sw[LEGS.index("R1")] = sw[LEGS.index("L1")]  # in phase all the run
    m = rc.regularity(an.series_from_swing(sw, DT))
    assert m["regular_from_s"] is None and m["steps_to_regular"] is None


def test_hanging_swing_is_the_longest_swing_with_contact():
    sw = ideal("tripod", 4)
    contact = ~sw
    i = LEGS.index("L2")
    k = np.nonzero(sw[i])[0][:30]
    contact[i, k] = True  # 30 ticks of its first swing on the ground
    assert rc.hanging_swing_s(an.series_from_swing(sw, DT, contact=contact)) == pytest.approx(0.30)
    assert rc.hanging_swing_s(an.series_from_swing(sw, DT, contact=~sw)) == 0.0


def test_recovery_steps_count_the_held_legs_steps_until_its_phase_is_back():
    period, swing, _ = IDEAL_GAITS["tripod"]
    sw = ideal("tripod", 14)
    i = LEGS.index("R2")  # reference: its phase in L2's cycle is 0.5
    hold0, release = 4 * period + 60, 5 * period + 10  # held in stance for a cycle
    row = sw[i].copy()
    # after the release, R2's next two lift-offs come 30 ticks late (phase 0.8), then it is back
    late = np.zeros_like(row)
    for c in (5, 6):
        start = c * period + 50
        row[start:start + swing] = False
        late[start + 30:start + 30 + swing] = True
    sw[i] = row | late
    sw[i, hold0:release] = False
    r = rc.recovery_steps(an.series_from_swing(sw, DT), "R2", hold0 * DT, release * DT)
    assert r["reference"] == "last third of the run" and r["reference_phase"] == pytest.approx(0.5)
    assert r["pre_hold_phase"] == pytest.approx(0.5)
    assert r["recovery_steps"] == 3  # two late steps, the third is back at 0.5


def test_the_reference_is_the_steady_walk_not_a_drift_before_the_hold():
    """A walk still drifting towards its steady phase before the hold (a slow walk from a
    random start) is back when it reaches the steady phase, not the drifting one."""
    period, swing, _ = IDEAL_GAITS["tripod"]
    sw = ideal("tripod", 16)
    i = LEGS.index("R2")
    row = np.zeros_like(sw[i])
    for c in range(16):  # R2's phase drifts 0.8 -> 0.5 over the first cycles, then stays
        shift = max(0, 30 - 10 * c)
        start = c * period + shift  # R2 lifts half a cycle after L2 when shift = 0
        row[start:start + swing] = True
    sw[i] = row[:sw.shape[1]]
    hold0, release = 4 * period + 60, 4 * period + 90
    r = rc.recovery_steps(an.series_from_swing(sw, DT), "R2", hold0 * DT, release * DT)
    assert r["reference_phase"] == pytest.approx(0.5)
    assert r["pre_hold_phase"] > 0.55  # the drift the walk had before the hold
    assert r["recovery_steps"] == 1
