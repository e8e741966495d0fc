"""Thin adapter over pyb2d3 (Box2D v3.1): the only module that imports it.

It offers exactly what the plant needs - a world with fixed settings, static
ground polylines, dynamic boxes and capsules with collision filters, revolute
servo joints, batched reads of body state, contact begin/end events and rays -
so that the binding could be swapped (e.g. for box2d 2.3) in one file.

Settings and why (see ../shared/reference/platform-notes.md "Box2D from Python"):
- set_length_units_per_meter(0.1) before anything else is made: Box2D's linear
  slop becomes 0.5 mm and its speculative margin 2 mm (with 1.0 contacts would
  "touch" 20 mm early). This is process-global, hence done at import.
- contact_hertz 240 (the default 30 lets feet sink about 1.5 mm).
- sleeping disabled (motor commands do not wake sleeping bodies).
- one thread (no thread pool): results are bit-identical run to run.
- chains are one-sided and need ghost vertices: ground polylines are given
  left to right here and handed to Box2D right to left with a ghost at each end.
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np
import pyb2d3 as _b

LENGTH_UNITS_PER_METER = 0.1
_b.set_length_units_per_meter(LENGTH_UNITS_PER_METER)

# Box2D's own contact margin with these length units (4 x linear slop of 0.5 mm):
# a contact begins (manifold points exist) within this gap.
SPECULATIVE_DISTANCE_M = 4 * 0.005 * LENGTH_UNITS_PER_METER


def _filter(category: int, mask: int):
    f = _b.Filter()
    f.category_bits = category
    f.mask_bits = mask
    return f


class World:
    """One Box2D world. Create everything in a fixed order for determinism."""

    def __init__(self, gravity: float = -9.81, contact_hertz: float = 240.0,
                 contact_damping_ratio: float = 10.0):
        self._w = _b.World(gravity=(0.0, gravity), contact_hertz=contact_hertz,
                           contact_damping_ratio=contact_damping_ratio)
        self._w.sleeping_enabled = False
        self._keep: list = []   # python handles that must outlive the world's use

    # ---- building -------------------------------------------------------
    def add_ground(self, points_lr: np.ndarray, category: int, mask: int,
                   friction: float) -> None:
        """A static one-sided ground polyline, points given left to right (x rising)."""
        pts = np.asarray(points_lr, dtype=np.float64)
        ghost_l = pts[0] + (pts[0] - pts[1]) if len(pts) > 1 else pts[0] - (1.0, 0.0)
        ghost_r = pts[-1] + (pts[-1] - pts[-2])
        # Box2D chain: solid side is to the right of the direction of travel, so
        # ground (solid below) runs right to left.
        chain_pts = np.vstack([ghost_r, pts[::-1], ghost_l]).astype(np.float32)
        ground = self._w.create_static_body(position=(0.0, 0.0))
        cd = _b.chain_def(np.ascontiguousarray(chain_pts),
                          material=_b.surface_material(friction=friction))
        cd.filter = _filter(category, mask)   # chain_def(filter=...) is ignored
        self._keep.append(ground.create_chain(cd))
        self._keep.append(ground)

    def _dynamic(self, position: Tuple[float, float], angle: float):
        # b2MakeRot approximates cos/sin (about 1e-3 rad off): set them exactly.
        rot = _b.Rot()
        rot.c, rot.s = math.cos(angle), math.sin(angle)
        return self._w.create_dynamic_body(position=(float(position[0]), float(position[1])),
                                           rotation=rot)

    @staticmethod
    def _shape_def(density: float, friction: float, category: int, mask: int,
                   events: bool):
        sd = _b.shape_def(density=float(density), enable_contact_events=events)
        sd.material = _b.surface_material(friction=friction)
        sd.filter = _filter(category, mask)
        return sd

    def add_box_body(self, position, angle: float, half_x: float, half_z: float,
                     mass: float, friction: float, category: int, mask: int):
        """Dynamic box centred on its body origin. Returns (body, shape_id)."""
        body = self._dynamic(position, angle)
        density = mass / (4.0 * half_x * half_z)
        shape = body.create_shape(self._shape_def(density, friction, category, mask, True),
                                  _b.box(half_x, half_z))
        return body, shape.id

    def add_segment_body(self, position, angle: float, length: float, radius: float,
                         mass: float, friction: float, category: int, mask: int,
                         foot_radius: Optional[float] = None):
        """Dynamic capsule from the body origin to (length, 0) in its own frame, with
        an optional foot circle at (length, 0). Total mass = mass.
        Returns (body, capsule_shape_id, foot_shape_id or None)."""
        body = self._dynamic(position, angle)
        area = 2.0 * radius * length + np.pi * radius * radius
        if foot_radius is not None:
            area += np.pi * foot_radius * foot_radius
        sd = self._shape_def(mass / area, friction, category, mask, True)
        cap = body.create_shape(sd, _b.capsule((0.0, 0.0), (float(length), 0.0), float(radius)))
        foot_id = None
        if foot_radius is not None:
            foot = body.create_shape(sd, _b.circle(center=(float(length), 0.0),
                                                   radius=float(foot_radius)))
            foot_id = foot.id
        return body, cap.id, foot_id

    def add_servo_joint(self, body_a, body_b, anchor_a: Tuple[float, float],
                        lower: float, upper: float, max_torque: float):
        """Revolute joint at anchor_a (body_a frame) = origin of body_b, with limits and
        a velocity motor. reference_angle 0: angle = angle(b) - angle(a)."""
        jd = _b.revolute_joint_def(
            body_a=body_a, body_b=body_b,
            local_anchor_a=(float(anchor_a[0]), float(anchor_a[1])),
            local_anchor_b=(0.0, 0.0), reference_angle=0.0,
            enable_limit=True, lower_angle=float(lower), upper_angle=float(upper),
            enable_motor=True, max_motor_torque=float(max_torque), motor_speed=0.0,
            collide_connected=False)
        return self._w.create_revolute_joint(jd)

    # ---- stepping and sensing ------------------------------------------
    def step(self, dt: float, substeps: int) -> None:
        self._w.step(dt, substeps)

    def contact_events(self) -> Tuple[List[Tuple[int, int]], List[Tuple[int, int]]]:
        """(begin, end) touch events of the last step as (shape_a_id, shape_b_id)."""
        ev = self._w.get_contact_events()
        begin = [(e.shape_a.id, e.shape_b.id) for e in ev.begin_events()] if ev.begin_count else []
        end = [(e.shape_a.id, e.shape_b.id) for e in ev.end_events()] if ev.end_count else []
        return begin, end

    def make_query(self, category: int, mask: int):
        qf = _b.QueryFilter()
        qf.category_bits = category
        qf.mask_bits = mask
        return qf

    def ray_fraction(self, origin: Tuple[float, float], translation: Tuple[float, float],
                     query) -> Optional[float]:
        """Fraction along translation of the closest hit, or None."""
        r = self._w.cast_ray_closest((float(origin[0]), float(origin[1])),
                                     (float(translation[0]), float(translation[1])), query)
        return float(r.fraction) if r.hit else None

    def destroy(self) -> None:
        self._keep.clear()
        self._w.destroy()


class BodyBatch:
    """Batched state reads of a fixed list of bodies (one C call per quantity)."""

    def __init__(self, bodies: Sequence):
        self._batch = _b.Bodies()
        for body in bodies:
            self._batch.append(body.id)
        n = len(bodies)
        self._pos = np.zeros((n, 2), dtype=np.float32)
        self._rot = np.zeros((n, 2), dtype=np.float32)
        self._vel = np.zeros((n, 2), dtype=np.float32)
        self._wp = np.zeros((n, 2), dtype=np.float32)

    def positions(self) -> np.ndarray:
        return self._batch.get_positions(self._pos)

    def angles(self) -> np.ndarray:
        """Body angles (rad) from the rotations (cos, sin)."""
        # Bodies.get_transforms() corrupts memory in pyb2d3 0.11: use rotations.
        rot = self._batch.get_rotations(self._rot).astype(np.float64)
        return np.arctan2(rot[:, 1], rot[:, 0])

    def rotations(self) -> np.ndarray:
        """(cos, sin) of every body's angle, as float64."""
        return self._batch.get_rotations(self._rot).astype(np.float64)

    def linear_velocities(self) -> np.ndarray:
        return self._batch.get_linear_velocities(self._vel)

    def angular_velocities(self) -> np.ndarray:
        return self._batch.get_angular_velocities()

    def world_points(self, local_points: np.ndarray) -> np.ndarray:
        """One local point per body, to world coordinates."""
        return self._batch.get_world_points(np.ascontiguousarray(local_points, dtype=np.float32),
                                            self._wp)


def set_motor(joint, speed: float, max_torque: Optional[float] = None) -> None:
    joint.motor_speed = speed
    if max_torque is not None:
        joint.max_motor_torque = max_torque


def joint_angle(joint) -> float:
    return float(joint.angle)
