"""The float kinematics model on its own: direct kinematics vs the MMC inverse.

Checks that the model the C code is compared with is itself right: dk of the IK
result lands on the target over the stance/swing workspace (cold and warm start),
the posture is periodic over many step cycles (no drift), the mixed problem keeps the
tibia direction, and out-of-reach targets end within the joint limits.
"""

import math

import pytest

from walknet_sim.reference import kinematics as kin

G = {
    "seg_len": (0.040, 0.080, 0.100),
    "joint_min": (-2.6, 0.0, -2.9),
    "joint_max": (-0.5, 2.8, -0.5),
    "q_rest": (-1.571, 1.454, -2.373),
}


def _err(q, t):
    f = kin.dk_foot(G, q)
    return math.hypot(f[0] - t[0], f[1] - t[1])


def _cycle(step=0.004):
    corners = [(0.04, -0.11), (-0.04, -0.11), (-0.04, -0.07), (0.04, -0.07), (0.04, -0.11)]
    pts = []
    for (ax, az), (bx, bz) in zip(corners, corners[1:]):
        n = math.ceil(math.hypot(bx - ax, bz - az) / step - 1e-9)
        pts += [(ax + (bx - ax) * i / n, az + (bz - az) * i / n) for i in range(n)]
    return pts


def test_rest_posture_foot():
    x, z = kin.dk_foot(G, G["q_rest"])
    assert abs(x) < 2e-4 and abs(z + 0.110) < 2e-4


@pytest.mark.parametrize("ix", range(0, 9))
def test_cold_start_hits_target(ix):
    for iz in range(5):
        t = (-0.04 + 0.01 * ix, -0.11 + 0.01 * iz)
        m = kin.Mmc(G, G["q_rest"])
        q, used = m.inverse(G, t, 64, 0.0)
        assert used <= 64
        assert _err(q, t) < 1e-9
        assert all(lo <= v <= hi for v, lo, hi in zip(q, G["joint_min"], G["joint_max"]))


def test_warm_start_no_drift():
    path = _cycle()
    m = kin.Mmc(G, G["q_rest"])
    starts, worst = [], 0.0
    for _ in range(200):
        starts.append(m.angles(G))
        for t in path:
            q, used = m.inverse(G, t, 8, 13 / 65536)
            assert used <= 8
            worst = max(worst, _err(q, t))
    assert worst < 1e-9
    assert max(abs(a - b) for a, b in zip(starts[-1], starts[100])) < 1e-9


def test_mixed_keeps_tibia_direction():
    a3 = sum(G["q_rest"])
    m = kin.Mmc(G, G["q_rest"])
    q, _ = m.inverse_hold_l3(G, (0.0, -0.10), a3, 64, 0.0)
    assert abs(kin._wrap(sum(q) - a3)) < 1e-9
    assert _err(q, (0.0, -0.10)) < 1e-9


def test_out_of_reach_stays_in_limits():
    m = kin.Mmc(G, G["q_rest"])
    for t in [(0.3, -0.3), (0.0, -0.4), (0.2, 0.05), (0.0, 0.0), (100.0, -100.0)]:
        for _ in range(20):
            q, _ = m.inverse(G, t, 8, 13 / 65536)
        assert all(lo <= v <= hi for v, lo, hi in zip(q, G["joint_min"], G["joint_max"]))
    # straight down out of reach: the leg reaches as far down as the limits allow
    m = kin.Mmc(G, G["q_rest"])
    for _ in range(50):
        q, _ = m.inverse(G, (0.0, -0.4), 8, 0.0)
    assert kin.dk_foot(G, q)[1] < -0.2
