"""The Box2D plant: standing, servos, contact sensing, falls, determinism, a gait."""

import math
import subprocess
import sys

import numpy as np
import pytest

from walknet_sim.paths import ROOT
from walknet_sim.geometry import RobotGeometry, foot_position
from walknet_sim.plant import Plant
from walknet_sim.scripted_gait import leg_ik, tripod_targets

G = RobotGeometry()
REST = [leg.q_rest for leg in G.legs]
DT = 0.01   # the firmware's control period
STANCE = -foot_position(G.legs[0], G.legs[0].q_rest)[1]   # 0.110 m, hip to tibia tip


def run_tripod(seconds, plant=None):
    p = plant or Plant(q_init=tripod_targets(0.0, G))
    for _ in range(int(round(seconds / DT))):
        p.set_targets(tripod_targets(p.time, G))
        p.step(DT)
    return p


def test_sensors_follow_the_firmware_convention_at_start():
    with Plant(q_init=REST) as p:
        assert np.allclose(p.joint_angles(), REST, atol=1e-5)
        feet = p.foot_positions_body()
        for i, leg in enumerate(G.legs):
            assert feet[i] == pytest.approx(foot_position(leg, leg.q_rest), abs=1e-5)


def test_standing_in_rest_posture_holds_stance_height():
    # Stance height counts to the foot centre (the tibia tip): hip line = ground +
    # foot radius + 0.110 m. Joint softness lets it sag a little (documented).
    want = STANCE + G.foot_radius
    with Plant() as p:
        for k in range(200):
            p.set_targets(REST)
            p.step(DT)
            if p.time >= 0.2:
                x, z, pitch = p.body_pose()
                assert abs(z - want) < 0.004, (p.time, z)
                assert abs(pitch) < 0.01
                assert all(p.ground_contact()), p.time
        assert abs(p.body_pose()[0]) < 0.002   # no creeping
        assert p.falls == 0
        assert p.max_joint_separation < 0.004


def test_a_joint_tracks_a_step_in_its_target():
    # L1 femur up by 0.4 rad (lifts the foot). Servo: slew at 8 rad/s, then
    # exponential with 1/kp = 25 ms: within 0.02 rad after about 85 ms.
    with Plant() as p:
        for _ in range(20):
            p.step(DT)
        q = np.array(REST)
        q[0, 1] += 0.4
        p.set_targets(q)
        t0, reached = p.time, None
        for _ in range(50):
            p.step(DT)
            if reached is None and abs(p.joint_angles()[0, 1] - q[0, 1]) < 0.02:
                reached = p.time - t0
        assert reached is not None and 0.04 <= reached <= 0.12, reached
        assert abs(p.joint_angles()[0, 1] - q[0, 1]) < 0.005   # settles, no offset


def test_lifted_foot_reports_no_contact_and_contact_returns_on_touchdown():
    with Plant() as p:
        for _ in range(20):
            p.step(DT)
        lifted = np.array(REST)
        lifted[1] = leg_ik(G.legs[1], 0.0, -STANCE + 0.04)   # L2 foot 4 cm up
        p.set_targets(lifted)
        for _ in range(30):
            p.step(DT)
        c = p.ground_contact()
        assert not c[1] and all(c[[0, 2, 3, 4, 5]])
        assert p.foot_positions()[1, 1] - G.foot_radius > 0.03
        p.set_targets(REST)
        for _ in range(30):
            p.step(DT)
        assert all(p.ground_contact())


def test_limp_robot_is_reported_as_fallen():
    with Plant() as p:
        p.set_max_torque(0.0)
        for _ in range(200):
            p.step(DT)
        r = p.report()
        assert r["fallen"] and r["falls"] >= 1
        assert 0.0 < r["first_fall_time_s"] < 2.0


def test_targets_far_off_make_it_fall():
    # Every leg folded to its limits (foot 1.5 cm below the hip): the body sits down.
    with Plant() as p:
        p.set_targets([(-0.5, 2.8, -2.9)] * 6)
        for _ in range(100):
            p.step(DT)
        assert p.falls >= 1


def test_identical_runs_are_bit_identical():
    a, b = run_tripod(1.5), run_tripod(1.5)
    assert a.body_pose() == b.body_pose()
    assert np.array_equal(a.joint_angles(), b.joint_angles())
    assert np.array_equal(a.foot_positions(), b.foot_positions())


def test_identical_runs_are_bit_identical_across_processes():
    code = ("from tests.sim.test_plant import run_tripod; p = run_tripod(0.5); "
            "print(repr(p.body_pose()), repr(p.joint_angles().tolist()))")
    out = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, cwd=ROOT).stdout for _ in range(2)]
    assert out[0] == out[1] and out[0]
    here = run_tripod(0.5)
    assert out[0].strip() == f"{here.body_pose()!r} {here.joint_angles().tolist()!r}"


def test_open_loop_tripod_moves_forward_without_falling():
    p = run_tripod(4.0)
    x, z, pitch = p.body_pose()
    # 0.06 m per half period of 0.5 s: 0.12 m/s commanded, some slip allowed.
    assert 0.8 * 0.12 * 4.0 < x < 1.05 * 0.12 * 4.0, x
    assert p.falls == 0
    assert abs(pitch) < 0.05
    assert z > STANCE - 0.01
    assert p.max_joint_separation < 0.01
    p.close()


def test_step_rejects_a_period_that_is_not_whole_physics_steps():
    with Plant() as p:
        with pytest.raises(ValueError):
            p.step(0.0033)
        assert math.isclose(p.time, 0.0)


# ---- what counts as a fall (plant.judge_fall, docs/simulator.md "Falls") ----------------------

from walknet_sim.plant import PhysicsParams, body_lower_edge, judge_fall   # noqa: E402
from walknet_sim.terrain import Flat, Obstacle, Terrain   # noqa: E402

PH = PhysicsParams()
HALF_H = G.body.height / 2


def block_under_body(height):
    """A block under the body between the rear and the middle legs (x -0.06..-0.015), clear
    of every leg segment in the rest posture, on both sides."""
    ob = Obstacle(x=-0.06, height=height, length=0.045)
    return Terrain.sides(ob, ob)


def test_a_body_that_clears_a_high_block_is_not_fallen_and_one_resting_on_it_is():
    # Standing in the rest posture the underside is at about 0.090 m. Over a 0.080 m block it
    # clears by 1 cm: standing, not fallen (the old rule, hip line within 0.05 m of the
    # highest ground under the body, called it a fall). A 0.095 m block lifts the body onto it.
    for height, fallen in ((0.080, False), (0.095, True)):
        with Plant(terrain=block_under_body(height)) as p:
            for _ in range(100):
                p.set_targets(REST)
                p.step(DT)
            x, z, pitch = p.body_pose()
            under = z - HALF_H - height
            assert p.fallen is fallen, (height, under, p.first_fall_cause)
            if fallen:
                assert p.first_fall_cause == "body" and under < PH.body_margin
            else:
                assert p.falls == 0 and under > 0.005
                assert z - height < 0.05   # what the old rule would have called a fall


def test_body_judged_by_its_underside_over_the_ground_beneath_it():
    t = block_under_body(0.080)   # top at 0.080 m over x -0.06..-0.015, flat elsewhere
    above = 0.080 + HALF_H        # body centre height at which the underside meets the top
    # level body: 1 mm over the margin stands, 1 mm inside it or into the block is down
    assert judge_fall(G, t, (0.0, above + PH.body_margin + 0.001, 0.0), PH) is None
    assert judge_fall(G, t, (0.0, above + PH.body_margin - 0.001, 0.0), PH) == "body"
    assert judge_fall(G, t, (0.0, above - 0.005, 0.0), PH) == "body"
    # the same height with the block no longer under the body (body 0.4 m on): standing
    assert judge_fall(G, t, (0.4, above - 0.005, 0.0), PH) is None
    # a corner: nose down by 0.4 rad, the front lower corner is the lowest point, 0.10 m
    # below the centre; the front hip then is still 0.043 m up, so only the body decides
    pitch = -0.4
    xs, zs = body_lower_edge(G, (0.0, 0.1, pitch))
    assert xs == sorted(xs) and min(zs) == pytest.approx(
        0.1 - HALF_H * math.cos(pitch) + G.body.length / 2 * math.sin(pitch))
    flat = Terrain.flat()
    z_touch = 0.1 - min(zs)       # centre height at which that corner is at the ground
    assert judge_fall(G, flat, (0.0, z_touch + 0.003, pitch), PH) is None
    assert judge_fall(G, flat, (0.0, z_touch + 0.001, pitch), PH) == "body"
    # Box2D's own touch report counts whatever the geometry says
    assert judge_fall(G, flat, (0.0, 0.2, 0.0), PH, body_touch=True) == "body"


def test_a_hip_below_its_clearance_over_its_own_ground_is_a_fall():
    # Flat ground, body level: hips at the centre height. The underside (0.025 m lower) is
    # still clear at these heights, so the hip rule alone decides.
    c = PH.hip_clearance
    assert c - HALF_H > PH.body_margin
    flat = Terrain.flat()
    assert judge_fall(G, flat, (0.0, c + 0.001, 0.0), PH) is None
    assert judge_fall(G, flat, (0.0, c - 0.001, 0.0), PH) == "hip L1"
    # per hip, over that leg's own track: a 0.03 m step under the right side only, from
    # x = 0.1 on: the right front hip (x = +0.15) is the first below its clearance
    t = Terrain.sides(Flat(), Obstacle(x=0.1, height=0.03, length=0.1))
    z = 0.03 + c - 0.001
    assert judge_fall(G, t, (0.0, z, 0.0), PH) == "hip R1"
    assert judge_fall(G, t, (0.0, z + 0.002, 0.0), PH) is None
    # nose up: the rear hips come down first
    pitch = 0.05
    z_rear = c + 0.15 * math.sin(pitch)   # centre height with the rear hips at the clearance
    assert judge_fall(G, flat, (0.0, z_rear + 0.001, pitch), PH) is None
    assert judge_fall(G, flat, (0.0, z_rear - 0.001, pitch), PH) == "hip L3"
