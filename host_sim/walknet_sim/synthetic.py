"""Synthetic runs with a known answer, for testing the analysis, the can.log reader and the plots.

An ideal gait is built in whole ticks: leg j swings when ((k - offset_j) mod P) < S, so every
duration, step count and gait fraction is known exactly. The feet move backward at the body
speed in stance and forward from PEP to AEP in swing (a half-sine lift); joint angles come from
a simple planar inverse kinematics with the coxa held at a fixed angle. Units: s, m, rad.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .analysis import GaitSeries, TIME_DECIMALS
from .recorder import LEGS, TraceWriter

# (period ticks P, swing ticks S, lift-off offset in cycles per leg in LEGS order)
IDEAL_GAITS = {
    # {L1,R2,L3} then {R1,L2,R3}
    "tripod": (100, 50, (0.0, 0.5, 0.0, 0.5, 0.0, 0.5)),
    # pairs (L3,R1), (L2,R3), (L1,R2) a third of a cycle apart
    "tetrapod": (90, 30, (2 / 3, 1 / 3, 0.0, 0.0, 2 / 3, 1 / 3)),
    # back-to-front waves: R3 R2 R1 L3 L2 L1
    "wave": (60, 10, (5 / 6, 4 / 6, 3 / 6, 2 / 6, 1 / 6, 0.0)),
}

ROBOT = {
    "legs": {leg: {"hip_x": {"1": 0.15, "2": 0.0, "3": -0.15}[leg[1]], "hip_z": 0.0,
                   "seg_len": [0.04, 0.08, 0.10],
                   "pep_x": -0.04, "aep_x": 0.04, "stance_height": 0.11}
             for leg in LEGS},
    "body": {"length": 0.40, "height": 0.05},
    "control_period_s": 0.01,
}
COXA_ANGLE = -1.571  # rad, segment 1 against the body x axis, held fixed by the synthetic IK


def swing_matrix(kind: str, n: int, shift_ticks: int = 0) -> np.ndarray:
    P, S, offs = IDEAL_GAITS[kind]
    k = np.arange(n)
    out = np.zeros((6, n), dtype=bool)
    for i, o in enumerate(offs):
        out[i] = ((k + shift_ticks - int(round(o * P))) % P) < S
    return out


def inverse_kinematics(x, z, seg_len, coxa=COXA_ANGLE):
    """Joint angles (q0, q1, q2) that put the tarsus at (x, z) relative to the hip, knee up."""
    l1, l2, l3 = seg_len
    cx, cz = l1 * math.cos(coxa), l1 * math.sin(coxa)
    dx, dz = x - cx, z - cz
    d2 = dx * dx + dz * dz
    c = max(-1.0, min(1.0, (d2 - l2 * l2 - l3 * l3) / (2 * l2 * l3)))
    knee = -math.acos(c)  # tibia turns clockwise against the femur
    a_femur = math.atan2(dz, dx) - math.atan2(l3 * math.sin(knee), l2 + l3 * math.cos(knee))
    return coxa, a_femur - coxa, knee


def ideal_series(kind: str, duration_s: float = 10.0, dt: float = 0.01,
                 speed: float | None = None, robot: dict = ROBOT,
                 shift_ticks: int = 0) -> GaitSeries:
    """A complete GaitSeries (swing, contact, feet, body, joints) of an ideal gait.

    speed None: the speed at which one stance covers exactly AEP - PEP of the robot."""
    n = int(round(duration_s / dt))
    P, S, offs = IDEAL_GAITS[kind]
    swing = swing_matrix(kind, n, shift_ticks)
    t = np.round(dt * np.arange(n), TIME_DECIMALS)
    foot_x, foot_z = np.zeros((6, n)), np.zeros((6, n))
    pep, aep = np.zeros((6, n)), np.zeros((6, n))
    q = np.zeros((6, 3, n))
    k = np.arange(n)
    for i, leg in enumerate(LEGS):
        g = robot["legs"][leg]
        a, h = g["aep_x"], g["stance_height"]
        v = speed if speed is not None else (a - g["pep_x"]) / ((P - S) * dt)
        p = a - v * (P - S) * dt           # where the stance ends at this speed
        ph = (k + shift_ticks - int(round(offs[i] * P))) % P
        u = (ph + 1) / S                   # swing progress, 1 at touchdown
        in_sw = ph < S
        foot_x[i] = np.where(in_sw, p + (a - p) * np.minimum(u, 1.0), a - v * (ph - S) * dt)
        foot_z[i] = np.where(in_sw, -h + 0.03 * np.sin(np.pi * np.minimum(u, 1.0)), -h)
        pep[i], aep[i] = p, a
        for kk in range(n):
            q[i, :, kk] = inverse_kinematics(foot_x[i, kk], foot_z[i, kk], g["seg_len"])
    g0 = robot["legs"]["L1"]
    v_body = speed if speed is not None else (g0["aep_x"] - g0["pep_x"]) / ((P - S) * dt)
    return GaitSeries(t=t, swing=swing, contact=~swing, foot_x=foot_x, foot_z=foot_z,
                      pep=pep, aep=aep, body_x=v_body * t,
                      body_z=np.full(n, g0["stance_height"]),
                      pitch=np.zeros(n), q=q, q_target=q.copy())


def flat_terrain(x0: float = -1.0, x1: float = 5.0) -> dict:
    return {"tracks": {leg: {"x": [x0, x1], "z": [0.0, 0.0]} for leg in LEGS}}


def write_trace(path, s: GaitSeries) -> Path:
    with TraceWriter(path) as w:
        for k in range(s.n):
            for i, leg in enumerate(LEGS):
                w.write_row(t_s=s.t[k], leg=leg, swing=int(s.swing[i, k]),
                            ground_contact=int(s.contact[i, k]),
                            foot_x_m=s.foot_x[i, k], foot_z_m=s.foot_z[i, k],
                            pep_m=s.pep[i, k], aep_m=s.aep[i, k],
                            body_x_m=s.body_x[k], body_z_m=s.body_z[k], body_pitch_rad=s.pitch[k],
                            q0_rad=s.q[i, 0, k], q1_rad=s.q[i, 1, k], q2_rad=s.q[i, 2, k],
                            q0_target_rad=s.q_target[i, 0, k], q1_target_rad=s.q_target[i, 1, k],
                            q2_target_rad=s.q_target[i, 2, k])
    return Path(path)


def write_run(run_dir, s: GaitSeries, robot: dict = ROBOT, terrain: dict | None = None,
              can_log: bool = True, dbc_path=None, speed_command: float | None = None) -> Path:
    """A run directory like the simulator's: trace.csv, robot.json, terrain.json, can.log."""
    d = Path(run_dir)
    d.mkdir(parents=True, exist_ok=True)
    write_trace(d / "trace.csv", s)
    (d / "robot.json").write_text(json.dumps(robot, sort_keys=True, indent=2) + "\n")
    (d / "terrain.json").write_text(json.dumps(terrain or flat_terrain(), indent=2) + "\n")
    if speed_command is None:  # what an ideal body would have been commanded
        speed_command = float((s.body_x[-1] - s.body_x[0]) / (s.t[-1] - s.t[0]))
    if can_log:
        from .canlog import write_log_from_series
        write_log_from_series(d / "can.log", s, dbc_path=dbc_path, speed_command=speed_command)
    return d
