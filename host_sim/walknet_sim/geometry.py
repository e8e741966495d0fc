"""Robot geometry for the plant: body, six planar three-segment legs, masses.

The numbers are the firmware's (firmware/core/config.c, struct wn_leg_geometry_t);
the simulator passes them in through the firmware binding, so the defaults here
only mirror them for tests and tools that run without the host library.

Frames and conventions (must match firmware/include/walknet/types.h exactly):
- sagittal plane, x forward (to the right), z up, metres, radians;
- body frame origin at the body centre on the hip line (hips at z = 0);
- q0 = angle of segment 1 (coxa) against the body x axis, q1 = segment 2 (femur)
  against segment 1, q2 = segment 3 (tibia) against segment 2, all counter-clockwise
  positive. The foot is the tibia tip (the centre of the foot circle in the plant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence, Tuple

LEG_NAMES: Tuple[str, ...] = ("L1", "L2", "L3", "R1", "R2", "R3")
"""Leg order of the firmware (wn_leg_id_t): left front, middle, hind, then right."""

Triple = Tuple[float, float, float]


@dataclass(frozen=True)
class LegGeometry:
    """One planar leg: hip position in the body frame, segments, limits, rest posture."""

    hip_x: float
    hip_z: float = 0.0
    seg_len: Triple = (0.040, 0.080, 0.100)          # coxa, femur, tibia, m
    joint_min: Triple = (-2.6, 0.0, -2.9)            # rad
    joint_max: Triple = (-0.5, 2.8, -0.5)            # rad
    q_rest: Triple = (-1.571, 1.454, -2.373)         # foot at (0, -0.110) from the hip
    seg_mass: Triple = (0.10, 0.10, 0.08)            # kg: coxa + q1 servo, femur + q2 servo, tibia + foot


@dataclass(frozen=True)
class BodyGeometry:
    """The rigid body (a box): its centre is the body frame origin, on the hip line."""

    length: float = 0.40   # m
    height: float = 0.05   # m
    mass: float = 1.5      # kg


def _default_legs() -> Tuple[LegGeometry, ...]:
    hips = (0.150, 0.000, -0.150)
    return tuple(LegGeometry(hip_x=hx) for hx in hips) * 2


@dataclass(frozen=True)
class RobotGeometry:
    """Everything the plant builds the robot from. legs are in LEG_NAMES order."""

    body: BodyGeometry = field(default_factory=BodyGeometry)
    legs: Tuple[LegGeometry, ...] = field(default_factory=_default_legs)
    foot_radius: float = 0.008   # m, the hemisphere (circle) centred on the tibia tip
    seg_radius: float = 0.006    # m, capsule radius of the segments (collide with own track only)

    def __post_init__(self) -> None:
        if len(self.legs) != len(LEG_NAMES):
            raise ValueError(f"need {len(LEG_NAMES)} legs, got {len(self.legs)}")

    @property
    def total_mass(self) -> float:
        return self.body.mass + sum(sum(leg.seg_mass) for leg in self.legs)


def joint_points(leg: LegGeometry, q: Sequence[float]) -> Tuple[Tuple[float, float], ...]:
    """Hip, knee (end of segment 1), ankle (end of segment 2) and foot (tibia tip),
    relative to the hip in the body frame, for joint angles q (firmware convention)."""
    x, z, a = 0.0, 0.0, 0.0
    pts = [(x, z)]
    for length, qi in zip(leg.seg_len, q):
        a += qi
        x += length * math.cos(a)
        z += length * math.sin(a)
        pts.append((x, z))
    return tuple(pts)


def foot_position(leg: LegGeometry, q: Sequence[float]) -> Tuple[float, float]:
    """Tibia tip relative to the hip (body frame), as the firmware's direct kinematics."""
    return joint_points(leg, q)[-1]


def segment_angles(q: Sequence[float]) -> Triple:
    """Absolute angle of each segment against the body x axis."""
    a0 = q[0]
    a1 = a0 + q[1]
    return (a0, a1, a1 + q[2])
