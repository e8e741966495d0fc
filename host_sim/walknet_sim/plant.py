"""The plant: a Box2D body with six planar three-segment servo legs on six tracks.

Model (docs/simulator.md has every number and why):
- one rigid box body; per leg three capsule segments (coxa, femur, tibia) joined by
  revolute joints about the lateral axis, the foot a high-friction circle centred on
  the tibia tip (the firmware's foot point);
- leg i collides only with track i; legs never collide with each other or the body;
  the body collides with every track (that is how a fall is seen);
- joints are servos: motor_speed = clip(kp * (target - angle), +-max_speed) with a
  torque cap, recomputed at every physics step (a servo's own loop is fast);
- physics at a fixed rate with sub-steps; step(dt_control) runs the physics steps of
  one control tick, so the control loop drives it in lockstep;
- sensors: joint angles in the firmware convention, ground contact per foot (Box2D
  touch events, i.e. within its 2 mm contact margin, or a short downward ray finding
  ground within contact_threshold of the foot's surface), body pose and velocities;
- a fall (judge_fall) is what touches the ground: the body's box, or a hip folded down
  to less than hip_clearance above its own ground.
One thread, and the only randomness (the joint sensors' noise) from a seeded generator:
identical inputs and seed give bit-identical outputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from . import b2d
from .geometry import LEG_NAMES, RobotGeometry, joint_points, segment_angles
from .terrain import Terrain

N_LEGS = len(LEG_NAMES)
N_JOINTS = 3
NOISE_BLOCK = 512
"""Leg reads of an asynchronous run draw their sensor noise this many at a time."""


@dataclass(frozen=True)
class ServoParams:
    kp: float = 40.0          # 1/s: motor speed per rad of error (time constant 25 ms)
    max_speed: float = 8.0    # rad/s: a fast hobby servo (0.13 s per 60 degrees)
    max_torque: float = 2.0   # N m: a 20 kg cm class servo, on every joint


@dataclass(frozen=True)
class PhysicsParams:
    rate_hz: int = 500                 # physics steps per second
    substeps: int = 8                  # Box2D sub-steps per physics step (4 kHz solver)
    gravity: float = -9.81             # m/s^2
    contact_hertz: float = 240.0       # contact stiffness (Box2D default 30 lets feet sink)
    contact_damping_ratio: float = 10.0
    foot_friction: float = 1.2         # rubber foot on the ground (Coulomb coefficient)
    segment_friction: float = 0.6
    body_friction: float = 0.5
    contact_threshold: float = 0.002   # m: ray clearance below which a foot is in contact
    # Which segments (coxa, femur, tibia + foot) collide with their own track.
    segment_collides: tuple = (True, True, True)
    # A fall is what touches the ground (judge_fall): the body's box within body_margin of
    # the ground beneath it, or a hip less than hip_clearance above its own leg's ground.
    body_margin: float = 0.002         # m: Box2D's contact margin (b2d.py), as for the feet
    hip_clearance: float = 0.040       # m: one coxa length; lower, a vertical coxa's knee
                                       #    joint would be at the ground (the robot kneels)


def body_lower_edge(geometry: RobotGeometry, pose) -> tuple[list, list]:
    """The underside of the body's box at pose (x, z, pitch): its lower hull, from the
    rearmost to the foremost corner, as (xs ascending, zs) in world m."""
    x, z, pitch = pose
    c, s = math.cos(pitch), math.sin(pitch)
    hl, hh = geometry.body.length / 2, geometry.body.height / 2
    pts = sorted((x + c * px - s * pz, z + s * px + c * pz)
                 for px, pz in ((-hl, -hh), (hl, -hh), (hl, hh), (-hl, hh)))
    hull: list = []
    for p in pts:   # monotone chain, lower half: keep only left turns
        while len(hull) >= 2 and ((hull[-1][0] - hull[-2][0]) * (p[1] - hull[-2][1])
                                  - (hull[-1][1] - hull[-2][1]) * (p[0] - hull[-2][0])) <= 0:
            hull.pop()
        hull.append(p)
    return [p[0] for p in hull], [p[1] for p in hull]


class FallJudge:
    """judge_fall for one robot in one world, with what does not change precomputed (it
    runs at every control tick)."""

    def __init__(self, geometry: RobotGeometry, terrain: Terrain, physics: PhysicsParams):
        self.geometry = geometry
        self.hl, self.hh = geometry.body.length / 2, geometry.body.height / 2
        self.hips = [(leg.hip_x, leg.hip_z) for leg in geometry.legs]
        self.leg_tracks = list(terrain.tracks)
        self.tracks = []
        for t in terrain.tracks:
            if all(t is not u for u in self.tracks):
                self.tracks.append(t)
        self.margin, self.clearance = physics.body_margin, physics.hip_clearance

    def __call__(self, pose, body_touch: bool = False) -> Optional[str]:
        if body_touch:
            return "body"
        x, z, pitch = pose
        c, s = math.cos(pitch), math.sin(pitch)
        hl, hh = self.hl, self.hh
        # Cheap bounds first: the box's lowest corner and the lowest hip against the highest
        # ground under the box's x range; the exact tests only when a bound fails.
        reach = hl * abs(c) + hh * abs(s)
        top = max(t.max_height(x - reach, x + reach) for t in self.tracks)
        if z - hh * abs(c) - hl * abs(s) - top < self.margin:
            xs, zs = body_lower_edge(self.geometry, pose)
            for t in self.tracks:
                if t.clearance(xs, zs) < self.margin:
                    return "body"
        hz = [z + s * px + c * pz for px, pz in self.hips]
        if min(hz) - top < self.clearance:
            for name, (px, pz), h, track in zip(LEG_NAMES, self.hips, hz, self.leg_tracks):
                if h - track.height_at(x + c * px - s * pz) < self.clearance:
                    return f"hip {name}"
        return None


def judge_fall(geometry: RobotGeometry, terrain: Terrain, pose, physics: PhysicsParams,
               body_touch: bool = False) -> Optional[str]:
    """Why the robot at pose (x, z, pitch) counts as fallen, or None if it stands.

    - "body": Box2D reports the body's box touching a ground (body_touch), or the box's
      underside is within physics.body_margin of the ground beneath it on any track (the
      body collides with every track, so the highest of a side's grounds counts where it
      is, not elsewhere under the body);
    - "hip <leg>": that leg's hip less than physics.hip_clearance above its own track at
      the hip's x (the legs have folded under the body, even where the body is clear).
    A body that stands on its legs over a block it clears is not fallen."""
    return FallJudge(geometry, terrain, physics)(pose, body_touch)


class Plant:
    """The robot in its world. Legs in LEG_NAMES order, joints q0 q1 q2."""

    def __init__(self, geometry: Optional[RobotGeometry] = None,
                 terrain: Optional[Terrain] = None,
                 servo: Optional[ServoParams] = None,
                 physics: Optional[PhysicsParams] = None,
                 q_init: Optional[Sequence[Sequence[float]]] = None,
                 body_x: float = 0.0, joint_noise_rad: float = 0.0, noise_seed: int = 0):
        self.geometry = geometry or RobotGeometry()
        self.terrain = terrain or Terrain.flat()
        self.servo = servo or ServoParams()
        self.physics = physics or PhysicsParams()
        g, ph = self.geometry, self.physics
        q0 = np.array(q_init if q_init is not None else [leg.q_rest for leg in g.legs],
                      dtype=np.float64).reshape(N_LEGS, N_JOINTS)
        self._dt = 1.0 / ph.rate_hz
        self.time = 0.0
        self._steps = 0

        self._world = b2d.World(gravity=ph.gravity, contact_hertz=ph.contact_hertz,
                                contact_damping_ratio=ph.contact_damping_ratio)
        body_cat = 1
        leg_cat = [1 << (1 + i) for i in range(N_LEGS)]
        # Legs that share a profile (one side of the ground) share one Box2D chain:
        # Box2D's step cost grows with the number of static segments, and legs never
        # collide with each other anyway, so each leg still meets only its own ground.
        unique = []
        for track in self.terrain.tracks:
            if all(track is not u for u in unique):
                unique.append(track)
        self._unique_tracks = unique
        track_bit = [1 << (1 + N_LEGS + next(k for k, u in enumerate(unique) if u is t))
                     for t in self.terrain.tracks]
        all_tracks = sum({b: 0 for b in track_bit})

        # Fixed creation order: grounds, body, then leg by leg coxa, femur, tibia.
        for k, track in enumerate(unique):
            bit = 1 << (1 + N_LEGS + k)
            legs_mask = sum(leg_cat[i] for i in range(N_LEGS) if track_bit[i] == bit)
            self._world.add_ground(track.vertices, bit, legs_mask | body_cat, ph.foot_friction)
        body_z, pitch = self._placement(q0, body_x)
        self._body, self._body_shape = self._world.add_box_body(
            (body_x, body_z), pitch, g.body.length / 2, g.body.height / 2, g.body.mass,
            ph.body_friction, body_cat, all_tracks)
        c, s = math.cos(pitch), math.sin(pitch)

        self._joints = []          # 18, leg-major
        self._segments = []        # 18 bodies, leg-major
        self._foot_shapes = []
        self._queries = []
        parents, anchors = [], []
        for i, leg in enumerate(g.legs):
            pts = joint_points(leg, q0[i])
            angles = segment_angles(q0[i])
            parent, anchor = self._body, (leg.hip_x, leg.hip_z)
            for j in range(N_JOINTS):
                px, pz = leg.hip_x + pts[j][0], leg.hip_z + pts[j][1]
                wx, wz = body_x + c * px - s * pz, body_z + s * px + c * pz
                foot_r = g.foot_radius if j == N_JOINTS - 1 else None
                fric = ph.foot_friction if foot_r else ph.segment_friction
                seg, _, foot = self._world.add_segment_body(
                    (wx, wz), pitch + angles[j], leg.seg_len[j], g.seg_radius,
                    leg.seg_mass[j], fric, leg_cat[i],
                    track_bit[i] if ph.segment_collides[j] else 0, foot_r)
                joint = self._world.add_servo_joint(parent, seg, anchor, leg.joint_min[j],
                                                    leg.joint_max[j], self.servo.max_torque)
                self._joints.append(joint)
                self._segments.append(seg)
                parents.append(parent)
                anchors.append(anchor)
                if foot is not None:
                    self._foot_shapes.append(foot)
                parent, anchor = seg, (leg.seg_len[j], 0.0)
            self._queries.append(self._world.make_query(leg_cat[i], track_bit[i]))

        self._all = b2d.BodyBatch([self._body] + self._segments)
        self._parents = b2d.BodyBatch(parents)
        self._anchors = np.array(anchors, dtype=np.float32)
        # Index of each joint's child and parent in the batch (0 = the body).
        self._child = np.arange(1, 1 + N_LEGS * N_JOINTS)
        self._parent = np.where(np.arange(N_LEGS * N_JOINTS) % N_JOINTS == 0, 0, self._child - 1)
        self._tips = b2d.BodyBatch([self._segments[3 * i + 2] for i in range(N_LEGS)])
        self._tip_local = np.array([[g.legs[i].seg_len[2], 0.0] for i in range(N_LEGS)],
                                   dtype=np.float32)
        self._lo = np.array([leg.joint_min for leg in g.legs], dtype=np.float64)
        self._hi = np.array([leg.joint_max for leg in g.legs], dtype=np.float64)
        self._targets = q0.copy()
        self._max_torque = self.servo.max_torque

        self._judge_fall = FallJudge(self.geometry, self.terrain, self.physics)
        self._foot_index = {sid: i for i, sid in enumerate(self._foot_shapes)}
        self._foot_touch = np.zeros(N_LEGS, dtype=np.int64)
        self._body_touch = 0
        self.falls = 0
        self.first_fall_time: Optional[float] = None
        self.first_fall_cause: Optional[str] = None
        self.fallen = False
        # What the feet met: the highest ground under a foot centre at a touchdown (contact
        # after a lift-off: every foot counts as standing at the start, where placement put
        # it on its ground), m; None before the first touchdown.
        self.touchdown_ground_max: Optional[float] = None
        self._contact_prev = np.ones(N_LEGS, dtype=bool)
        self.max_joint_separation = 0.0
        self._contact = np.zeros(N_LEGS, dtype=bool)
        # The joint sensors that the controller reads (not the servos' own loop) carry
        # seeded Gaussian noise: a real encoder never reads two legs exactly alike, and
        # without it a left/right symmetric start stays symmetric in this symmetric world.
        self._noise = float(joint_noise_rad)
        self._rng = np.random.default_rng(noise_seed)
        self._exact_at = -1
        self._tips_at = -1
        self._noise_block = np.zeros((0, 3))
        self._noise_at = 0
        self._lo_list, self._hi_list = self._lo.tolist(), self._hi.tolist()
        self._update_sensors()

    # ---- placement ---------------------------------------------------------
    def _placement(self, q: np.ndarray, body_x: float):
        """Body height so that every foot stands on its track: the body is level
        (pitch 0) and as high as the highest foot needs, so no foot starts inside
        the ground; the others are at most the terrain's unevenness above it."""
        g = self.geometry
        need = []
        for i, leg in enumerate(g.legs):
            fx, fz = joint_points(leg, q[i])[-1]
            x = body_x + leg.hip_x + fx
            need.append(self.terrain.height(i, x) + g.foot_radius - (leg.hip_z + fz))
        return max(need), 0.0

    # ---- control interface -------------------------------------------------
    def set_targets(self, q_targets) -> None:
        """Joint targets (6 x 3, rad, firmware convention), held until the next call.
        Clipped to the joint limits so a servo never pushes against a stop."""
        q = np.asarray(q_targets, dtype=np.float64).reshape(N_LEGS, N_JOINTS)
        self._targets = np.clip(q, self._lo, self._hi)

    def set_max_torque(self, torque: float) -> None:
        """Torque cap of every servo (N m); 0 makes the robot limp."""
        self._max_torque = float(torque)
        for joint in self._joints:
            b2d.set_motor(joint, 0.0, self._max_torque)

    def _read_angles(self) -> np.ndarray:
        """18 joint angles (leg-major) from the body rotations in one batched read:
        q = angle(child) - angle(parent) as atan2 of the relative rotation, in double
        (Box2D's own joint angle uses a fast atan2 approximation, about 2e-5 rad off)."""
        r = self._all.rotations()
        c, s = r[:, 0], r[:, 1]
        cc, sc, cp, sp = c[self._child], s[self._child], c[self._parent], s[self._parent]
        return np.arctan2(sc * cp - cc * sp, cc * cp + sc * sp)

    def step(self, dt_control: float) -> None:
        """Run the physics steps of one control tick (dt_control a multiple of 1/rate)."""
        n = int(round(dt_control * self.physics.rate_hz))
        if n < 1 or abs(n * self._dt - dt_control) > 1e-9:
            raise ValueError(f"dt_control {dt_control} s is not a multiple of the physics "
                             f"step {self._dt} s")
        targets = self._targets.ravel()
        for _ in range(n):
            self._physics_step(targets, self._read_angles())
        self.time = self._steps * self._dt
        self._update_sensors()

    def _physics_step(self, targets: np.ndarray, q: np.ndarray) -> None:
        """One physics step: the servos' own loop on the exact angles q, Box2D, the touch
        events of the feet and the body."""
        kp, vmax = self.servo.kp, self.servo.max_speed
        # np.minimum/maximum: np.clip costs several us on 18 values
        speeds = np.minimum(np.maximum(kp * (targets - q), -vmax), vmax).tolist()
        for joint, v in zip(self._joints, speeds):
            joint.motor_speed = v
        self._world.step(self._dt, self.physics.substeps)
        begin, end = self._world.contact_events()
        foot_index, body_shape = self._foot_index, self._body_shape
        for events, sign in ((begin, 1), (end, -1)):
            for a, b in events:
                for sid in (a, b):
                    leg = foot_index.get(sid)
                    if leg is not None:
                        self._foot_touch[leg] += sign
                    elif sid == body_shape:
                        self._body_touch += sign
        self._steps += 1

    # ---- the asynchronous loop's interface (timing.py) ---------------------
    # Nodes tick at their own times: the physics runs one step at a time, each step with
    # the targets in force at its start, and a node reads its own leg's sensors of the
    # step at or just before its tick. The whole-robot update (fall, joint separation,
    # what the feet met) runs on the run's 10 ms grid, as in lockstep (sense()).
    @property
    def step_us(self) -> int:
        return int(round(self._dt * 1_000_000))

    @property
    def steps(self) -> int:
        return self._steps

    def _exact_angles(self) -> np.ndarray:
        """The exact 18 joint angles of the present state, computed once per state (the
        servos of the next step and every node reading this state share them)."""
        if self._exact_at != self._steps:
            self._exact = self._read_angles()
            self._exact_at = self._steps
            self._tips_at = -1
        return self._exact

    def step_one(self, targets: np.ndarray) -> None:
        """One physics step with these 18 targets (leg-major, already clipped)."""
        self._physics_step(targets, self._exact_angles())
        self.time = self._steps * self._dt

    @property
    def targets(self) -> np.ndarray:
        """The joint targets set last (6 x 3, clipped), rad."""
        return self._targets.copy()

    def exact_leg_angles(self, leg: int) -> np.ndarray:
        """leg's 3 joint angles in the present state, without sensor noise."""
        return self._exact_angles()[3 * leg:3 * leg + 3].copy()

    def clip_targets(self, leg: int, q) -> list[float]:
        """3 joint targets of leg clipped to its joint limits (a servo never pushes
        against a stop)."""
        lo, hi = self._lo_list[leg], self._hi_list[leg]
        return [min(max(q[0], lo[0]), hi[0]), min(max(q[1], lo[1]), hi[1]), min(max(q[2], lo[2]), hi[2])]

    def read_leg(self, leg: int) -> tuple[np.ndarray, bool]:
        """What leg's sensors read in the present state: its 3 joint angles (with the
        seeded noise, a new draw at every read, drawn in blocks from the plant's
        generator) and its ground contact."""
        q = self._exact_angles()[3 * leg:3 * leg + 3]
        if self._noise > 0.0:
            if self._noise_at >= len(self._noise_block):
                self._noise_block = self._rng.normal(0.0, self._noise, (NOISE_BLOCK, 3))
                self._noise_at = 0
            q = q + self._noise_block[self._noise_at]
            self._noise_at += 1
        if self._foot_touch[leg] > 0:
            return q, True
        if self._tips_at != self._steps:
            self._tip_pos = self._tips.world_points(self._tip_local).astype(np.float64)
            self._tips_at = self._steps
        tip = self._tip_pos[leg]
        reach = self.geometry.foot_radius + self.physics.contact_threshold
        hit = self._world.ray_fraction((tip[0], tip[1]), (0.0, -reach), self._queries[leg])
        return q, hit is not None

    def leg_contact(self, leg: int) -> bool:
        """leg's ground contact in the present state (read_leg's contact, without drawing
        joint noise): a foot switch that a board samples every ms."""
        if self._foot_touch[leg] > 0:
            return True
        if self._tips_at != self._steps:
            self._tip_pos = self._tips.world_points(self._tip_local).astype(np.float64)
            self._tips_at = self._steps
        tip = self._tip_pos[leg]
        reach = self.geometry.foot_radius + self.physics.contact_threshold
        return self._world.ray_fraction((tip[0], tip[1]), (0.0, -reach), self._queries[leg]) is not None

    def sense(self) -> None:
        """The whole-robot update of the present state (what step() does after its steps)."""
        self._update_sensors()

    # ---- sensing -----------------------------------------------------------
    def _update_sensors(self) -> None:
        pos = self._all.positions().astype(np.float64)
        r0 = self._all.rotations()[0]
        self._q = self._read_angles().reshape(N_LEGS, N_JOINTS)
        if self._noise > 0.0:
            self._q = self._q + self._rng.normal(0.0, self._noise, self._q.shape)
        self._pose = (float(pos[0, 0]), float(pos[0, 1]), math.atan2(r0[1], r0[0]))
        tips = self._tips.world_points(self._tip_local).astype(np.float64)
        self._feet = tips
        reach = self.geometry.foot_radius + self.physics.contact_threshold
        ray = self._world.ray_fraction
        down = (0.0, -reach)
        touch = self._foot_touch
        self._contact = np.array(
            [touch[i] > 0 or ray((tips[i, 0], tips[i, 1]), down, self._queries[i]) is not None
             for i in range(N_LEGS)], dtype=bool)
        # Joint separation: the parent's anchor in the world against the child's origin.
        wa = self._parents.world_points(self._anchors).astype(np.float64)
        sep = float(np.max(np.hypot(*(wa - pos[1:]).T)))
        self.max_joint_separation = max(self.max_joint_separation, sep)
        self._last_separation = sep
        for i in np.nonzero(self._contact & ~self._contact_prev)[0]:
            h = self.terrain.tracks[i].height_at(float(tips[i, 0]))
            if self.touchdown_ground_max is None or h > self.touchdown_ground_max:
                self.touchdown_ground_max = h
        self._contact_prev = self._contact
        cause = self._judge_fall(self._pose, self._body_touch > 0)
        down = cause is not None
        if down and not self.fallen:
            self.falls += 1
            if self.first_fall_time is None:
                self.first_fall_time = self.time
                self.first_fall_cause = cause
        self.fallen = down

    def joint_angles(self) -> np.ndarray:
        """6 x 3 joint angles as the sensors read them (with their noise), rad, firmware
        convention."""
        return self._q.copy()

    def ground_contact(self) -> np.ndarray:
        """6 booleans: foot i touches its track."""
        return self._contact.copy()

    def body_pose(self):
        """(x, z, pitch) of the body frame origin (centre, hip line): m, m, rad."""
        return self._pose

    def body_velocity(self):
        """(vx, vz, pitch rate): m/s, m/s, rad/s."""
        v = self._all.linear_velocities()
        w = self._all.angular_velocities()
        return (float(v[0, 0]), float(v[0, 1]), float(w[0]))

    def foot_positions(self) -> np.ndarray:
        """6 x 2 world (x, z) of each tibia tip (the foot circle centre), m."""
        return self._feet.copy()

    def foot_positions_body(self) -> np.ndarray:
        """6 x 2 tibia tips relative to each leg's hip in the body frame (the firmware's
        foot_x, foot_z), m."""
        x, z, p = self._pose
        c, s = math.cos(p), math.sin(p)
        d = self._feet - np.array([x, z])
        bx, bz = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
        hips = np.array([[leg.hip_x, leg.hip_z] for leg in self.geometry.legs])
        return np.stack([bx, bz], axis=1) - hips

    def leg_points(self) -> np.ndarray:
        """6 x 4 x 2 world points hip, knee, ankle, foot of every leg (for drawing)."""
        pos = self._all.positions().astype(np.float64)[1:].reshape(N_LEGS, N_JOINTS, 2)
        return np.concatenate([pos, self._feet[:, None, :]], axis=1)

    def joint_separation(self) -> float:
        """Largest joint anchor separation at the last control tick, m."""
        return self._last_separation

    def report(self) -> dict:
        return {
            "sim_time_s": self.time,
            "falls": self.falls,
            "first_fall_time_s": self.first_fall_time,
            "first_fall_cause": self.first_fall_cause,
            "fallen": self.fallen,
            "touchdown_ground_max_m": self.touchdown_ground_max,
            "max_joint_separation_m": self.max_joint_separation,
        }

    def close(self) -> None:
        if self._world is not None:
            self._world.destroy()
            self._world = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
