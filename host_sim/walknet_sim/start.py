"""Start positions of the legs: where each foot stands when the run begins.

These are initial physical conditions of the plant, not part of the controller: each
agent reads its own joint angles at its first tick and decides from them (on the
ground -> power stroke). Modes:
  random   (the default) every foot uniform in [PEP + 5 mm, AEP - 5 mm], from a seeded
           generator: a start that does not contain the answer;
  tripod   a staggered stand: alternate legs of a side at +-0.4 of the half stroke, the
           right side mirrored, so the legs stand where a tripod gait has them (the default
           of earlier versions);
  same-x   contralateral legs at the same x (Fig 7b): L1 = R1 forward, L2 = R2 mid,
           L3 = R3 back, so contralateral neighbours reach their PEP together.
mirror = true swaps the left and the right legs of any of these stands (its mirror image), so
that a run and its mirror run test the controller's left-right symmetry.
Joint angles come from a closed-form inverse kinematics of the femur-tibia pair with
the coxa at its rest angle (the knee-forward branch of the rest posture).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .geometry import LEG_NAMES, LegGeometry


def leg_ik(leg: LegGeometry, foot_x: float, foot_z: float) -> tuple[float, float, float]:
    """Joint angles (q0, q1, q2) that put the tibia tip at (foot_x, foot_z) from the hip."""
    l1, l2, l3 = leg.seg_len
    q0 = leg.q_rest[0]
    kx, kz = l1 * math.cos(q0), l1 * math.sin(q0)
    dx, dz = foot_x - kx, foot_z - kz
    d = math.hypot(dx, dz)
    if not abs(l2 - l3) < d < l2 + l3:
        raise ValueError(f"foot ({foot_x:.3f}, {foot_z:.3f}) out of reach of the leg")
    a = math.atan2(dz, dx)
    b = math.acos((l2 * l2 + d * d - l3 * l3) / (2 * l2 * d))
    femur = a + b  # knee forward of the hip-foot line, as in the rest posture
    knee = (kx + l2 * math.cos(femur), kz + l2 * math.sin(femur))
    tibia = math.atan2(foot_z - knee[1], foot_x - knee[0])
    q1 = femur - q0
    q2 = math.atan2(math.sin(tibia - femur), math.cos(tibia - femur))
    return (q0, q1, q2)


def start_feet(mode: str, seed: int, pep_x: float, aep_x: float) -> list[float]:
    """Foot x (relative to each hip) of L1 L2 L3 R1 R2 R3."""
    half = (aep_x - pep_x) / 2.0
    mid = (aep_x + pep_x) / 2.0
    if mode == "tripod":
        left = [mid + 0.4 * half, mid - 0.4 * half, mid + 0.4 * half]
        right = [mid - 0.4 * half, mid + 0.4 * half, mid - 0.4 * half]
        return left + right
    if mode == "same-x":
        left = [mid + 0.6 * half, mid, mid - 0.6 * half]
        return left + left
    if mode == "random":
        rng = np.random.default_rng(seed)
        return [float(x) for x in rng.uniform(pep_x + 0.005, aep_x - 0.005, size=len(LEG_NAMES))]
    raise ValueError(f"unknown start mode {mode!r}")


def mirrored(xs: Sequence[float]) -> list[float]:
    """The same stand with the left (L1 L2 L3) and the right legs (R1 R2 R3) swapped."""
    return [*xs[3:], *xs[:3]]


def start_postures(mode: str, seed: int, legs: Sequence[LegGeometry], pep_x: float, aep_x: float,
                   stance_height: float, mirror: bool = False) -> list[tuple[float, float, float]]:
    """Joint angles of every leg for the start mode (mirrored: left and right swapped), feet at
    stance height."""
    xs = start_feet(mode, seed, pep_x, aep_x)
    if mirror:
        xs = mirrored(xs)
    return [leg_ik(leg, x, -stance_height) for leg, x in zip(legs, xs)]
