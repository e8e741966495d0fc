"""An open-loop tripod gait for testing and benchmarking the plant (not the controller).

Each leg's foot follows a fixed path in its hip frame: a straight power stroke from
the AEP back to the PEP at stance height, then a lifted return stroke; the tripods
{L1, R2, L3} and {R1, L2, R3} alternate. Joint targets come from leg_ik, which keeps
the coxa vertical (q0 = -pi/2, as in the rest posture) and solves femur and tibia
as a two-link leg with the ankle bent backwards (q2 < 0, the rest posture's branch).
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import LegGeometry, RobotGeometry

TRIPOD_A = (0, 4, 2)   # L1 R2 L3
TRIPOD_B = (3, 1, 5)   # R1 L2 R3


def leg_ik(leg: LegGeometry, x: float, z: float, q0: float = -math.pi / 2):
    """Joint angles (q0, q1, q2) that put the tibia tip at (x, z) relative to the hip."""
    l0, l1, l2 = leg.seg_len
    kx, kz = l0 * math.cos(q0), l0 * math.sin(q0)
    dx, dz = x - kx, z - kz
    c2 = (dx * dx + dz * dz - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q2 = -math.acos(min(1.0, max(-1.0, c2)))
    a1 = math.atan2(dz, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return (q0, a1 - q0, q2)


def tripod_targets(t: float, geometry: RobotGeometry, period: float = 1.0,
                   step: float = 0.06, height: float = 0.110, lift: float = 0.03,
                   x_mid: float = 0.0) -> np.ndarray:
    """6 x 3 joint targets at time t (s). Body speed about step / (period / 2)."""
    out = np.zeros((6, 3))
    for group, offset in ((TRIPOD_A, 0.0), (TRIPOD_B, 0.5)):
        ph = ((t / period) + offset) % 1.0
        if ph < 0.5:      # return stroke: PEP -> AEP, lifted on a half sine
            u = ph / 0.5
            x = x_mid - step / 2 + step * u
            z = -height + lift * math.sin(math.pi * u)
        else:             # power stroke: AEP -> PEP on the ground
            u = (ph - 0.5) / 0.5
            x = x_mid + step / 2 - step * u
            z = -height
        for i in group:
            out[i] = leg_ik(geometry.legs[i], x, z)
    return out
