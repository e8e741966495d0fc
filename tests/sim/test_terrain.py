"""Terrain profiles h(x) and the Box2D ground built from them."""

import numpy as np
import pytest

from walknet_sim.geometry import RobotGeometry
from walknet_sim.plant import Plant
from walknet_sim.scripted_gait import leg_ik
from walknet_sim.terrain import (Flat, Irregular, Obstacle, Step, Terrain, Track,
                                 make_terrain)

XS = np.linspace(-1.0, 5.0, 6001)


def test_flat_is_zero_everywhere():
    assert np.all(Track(Flat()).height(XS) == 0.0)


def test_step_is_a_plateau_from_x():
    h = Track(Step(x=0.5, height=0.02)).height(XS)
    assert np.all(h[XS < 0.5] == 0.0)
    assert np.allclose(h[XS >= 0.5], 0.02)


def test_obstacle_is_a_block_of_given_height_and_length():
    tr = Track(Obstacle(x=0.4, height=0.03, length=0.1))
    h = tr.height(XS)
    on = (XS >= 0.4) & (XS < 0.5)
    assert np.allclose(h[on], 0.03)
    assert np.all(h[~on & ((XS < 0.4) | (XS > 0.5))] == 0.0)
    assert tr.max_height(0.0, 0.45) == pytest.approx(0.03)
    assert tr.max_height(0.6, 1.0) == 0.0


def test_irregular_is_seeded_bounded_and_flat_before_start():
    a = Track(Irregular(amplitude=0.012, seed=3, start=0.35))
    b = Track(Irregular(amplitude=0.012, seed=3, start=0.35))
    c = Track(Irregular(amplitude=0.012, seed=4, start=0.35))
    ha, hb, hc = a.height(XS), b.height(XS), c.height(XS)
    assert np.array_equal(ha, hb)
    assert not np.array_equal(ha, hc)
    assert a.vertices[:, 1].max() == pytest.approx(0.012, rel=1e-9)
    assert ha.max() <= 0.012 + 1e-12
    assert ha.min() >= 0.0
    assert np.all(ha[XS <= 0.35] == 0.0)
    assert np.std(ha[XS > 0.5]) > 0.001   # really bumpy


def test_scalar_and_vector_heights_agree():
    tr = Track(Irregular(amplitude=0.02, seed=1))
    xs = np.linspace(0.0, 3.0, 301)
    assert np.allclose([tr.height_at(float(x)) for x in xs], tr.height(xs), atol=1e-12)


def test_sides_differ_where_asked():
    t = make_terrain("obstacle-left", x=0.5, height=0.03, length=0.1)
    assert t.height(0, 0.55) == pytest.approx(0.03) and t.height(2, 0.55) == pytest.approx(0.03)
    assert t.height(3, 0.55) == 0.0 and t.height(5, 0.55) == 0.0
    irr = make_terrain("irregular", seed=7, amplitude=0.01)
    assert np.array_equal(irr.height(0, XS), irr.height(1, XS))      # one side, one ground
    assert not np.array_equal(irr.height(0, XS), irr.height(3, XS))  # the sides differ
    with pytest.raises(ValueError):
        make_terrain("lava")


def test_foot_on_an_obstacle_reports_contact_at_its_height():
    g = RobotGeometry()
    h_obs = 0.03
    specs = [Obstacle(x=0.10, height=h_obs, length=0.10)] + [Flat()] * 5
    # L1 foot (world x = 0.15) stands on the block: its leg is drawn up by the block height.
    q = [leg.q_rest for leg in g.legs]
    q[0] = leg_ik(g.legs[0], 0.0, -0.110 + h_obs)
    with Plant(terrain=Terrain(specs), q_init=q) as p:
        for _ in range(100):
            p.set_targets(q)
            p.step(0.01)
        assert all(p.ground_contact())
        feet = p.foot_positions()
        assert feet[0, 1] - g.foot_radius == pytest.approx(h_obs, abs=0.002)
        assert feet[1, 1] - g.foot_radius == pytest.approx(0.0, abs=0.002)
        assert not p.fallen


def test_placement_puts_the_feet_on_their_tracks():
    g = RobotGeometry()
    terrain = make_terrain("irregular", seed=2, amplitude=0.015, start=-1.0)
    q = [leg_ik(leg, dx, -0.110) for leg, dx in zip(g.legs, (0.02, -0.01, 0.0, -0.03, 0.01, 0.03))]
    with Plant(terrain=terrain, q_init=q, body_x=1.0) as p:
        feet = p.foot_positions()
        gap = np.array([feet[i, 1] - g.foot_radius - terrain.height(i, feet[i, 0])
                        for i in range(6)])
        assert gap.min() == pytest.approx(0.0, abs=1e-5)   # the highest need is met exactly
        assert gap.max() <= 0.015 + 1e-5                    # no foot higher than the bumps
        assert np.allclose(p.joint_angles(), q, atol=1e-5)


def test_the_simulator_gives_each_side_its_own_bumps():
    """build_terrain (what a run uses): seeded, the right side's bumps differ from the left's,
    the same seed gives the same ground, and one-sided features stay on their side."""
    import numpy as np

    from walknet_sim import scenario
    from walknet_sim.simulation import build_terrain

    xs = np.linspace(0.4, 5.0, 400)
    t = build_terrain(scenario.from_dict({"terrain": {"kind": "irregular", "seed": 3}}))
    left, right = t.height(0, xs), t.height(3, xs)
    assert left.max() > 0.005 and right.max() > 0.005
    assert not np.allclose(left, right)
    assert np.array_equal(t.height(1, xs), left) and np.array_equal(t.height(5, xs), right)
    again = build_terrain(scenario.from_dict({"terrain": {"kind": "irregular", "seed": 3}}))
    assert np.array_equal(again.height(3, xs), right)
    one = build_terrain(scenario.from_dict({"terrain": {"kind": "obstacle", "side": "left"}}))
    assert one.height(0, np.array([0.55]))[0] > 0.02 and one.height(3, np.array([0.55]))[0] == 0.0


def test_touchdown_ground_is_what_the_feet_met():
    """Plant.touchdown_ground_max (summary.json touchdown_ground_max_m): the highest ground
    under a foot at a touchdown. The start stand is no touchdown; a foot set down on a block
    counts the block; a later touchdown on lower ground does not lower it."""
    g = RobotGeometry()
    h_obs = 0.03
    specs = [Obstacle(x=0.10, height=h_obs, length=0.10)] + [Flat()] * 5
    q = [leg.q_rest for leg in g.legs]
    q[0] = leg_ik(g.legs[0], 0.0, -0.110 + h_obs)   # every foot on its ground at the start
    with Plant(terrain=Terrain(specs), q_init=q) as p:
        def hold(targets, ticks):
            for _ in range(ticks):
                p.set_targets(targets)
                p.step(0.01)
        hold(q, 30)
        assert p.touchdown_ground_max is None          # standing from the start: no touchdown
        up = list(q)
        up[0] = leg_ik(g.legs[0], 0.0, -0.110 + h_obs + 0.03)   # L1 lifted over the block
        hold(up, 40)
        assert not p.ground_contact()[0] and p.touchdown_ground_max is None
        on = list(q)
        on[0] = leg_ik(g.legs[0], 0.0, -0.110 + h_obs)          # L1 set down on the block
        hold(on, 60)
        assert p.ground_contact()[0]
        assert p.touchdown_ground_max == pytest.approx(h_obs, abs=1e-9)
        up2 = list(on)
        up2[1] = leg_ik(g.legs[1], 0.0, -0.110 + 0.03)          # L2 up and down on flat ground
        hold(up2, 40)
        hold(on, 60)
        assert p.ground_contact()[1]
        assert p.touchdown_ground_max == pytest.approx(h_obs, abs=1e-9)
        assert p.report()["touchdown_ground_max_m"] == p.touchdown_ground_max


def test_irregular_amplitude_is_the_tracks_top_and_the_feet_meet_less():
    """amplitude_m is the highest point of the whole 32 m profile (scenario.py, docs); a run
    reports what its feet met, which over a few metres is lower: 8 s at 0.2 m/s."""
    from walknet_sim import scenario
    from walknet_sim.simulation import build_terrain, run_scenario

    sc = scenario.from_dict({"speed_mps": 0.2, "duration_s": 8.0,
                             "terrain": {"kind": "irregular", "seed": 2, "amplitude_m": 0.02},
                             "output": {"video": False}})
    t = build_terrain(sc)
    assert max(float(tr.vertices[:, 1].max()) for tr in t.tracks) == pytest.approx(0.02)
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        s = run_scenario(sc, d, pictures=False)
    met = s["touchdown_ground_max_m"]
    assert s["falls"] == 0 and s["body_distance_m"] > 1.0
    assert met is not None and 0.002 < met <= 0.02 + 1e-9
    # the highest ground within the stretch walked over bounds what the feet met
    x_end = s["body_distance_m"] + 0.4
    walked = max(tr.max_height(0.0, x_end) for tr in t.tracks)
    assert met <= walked + 1e-9
