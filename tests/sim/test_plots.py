"""Pictures of a run (walknet_sim.plots): every kind is written, is not blank, is reproducible,
and shows what it should (bars where the legs swing, terrain under the feet)."""

import json

import numpy as np
import pytest
from PIL import Image

from walknet_sim import plots, synthetic as sy
from walknet_sim.recorder import LEGS


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    sy.write_run(d, sy.ideal_series("tripod", 6.0), can_log=False)
    (d / "summary.json").write_text(json.dumps({"speed_command_mps": 0.16}))
    return d


def pixels(path):
    return np.asarray(Image.open(path).convert("L"), dtype=float)


def assert_nontrivial(path, min_w=300, min_h=150):
    img = Image.open(path)
    assert img.size[0] >= min_w and img.size[1] >= min_h
    px = pixels(path)
    assert px.std() > 10          # not a blank canvas
    assert (px < 80).mean() > 0.005  # some dark ink


@pytest.mark.parametrize("fn,name", [(plots.plot_gait, "gait.png"),
                                     (plots.plot_positions, "positions.png"),
                                     (plots.plot_frames, "frames.png")])
def test_png_written_nontrivial_and_reproducible(run_dir, fn, name, tmp_path):
    p = fn(run_dir)
    assert p == run_dir / name
    assert_nontrivial(p)
    again = fn(run_dir, path=tmp_path / name)
    assert again.read_bytes() == p.read_bytes()


def test_gait_diagram_has_more_ink_for_more_swing(tmp_path):
    # the same duration: wave (1/6 in swing) must ink far less than tripod (1/2)
    ink = {}
    for kind in ("tripod", "wave"):
        d = tmp_path / kind
        sy.write_run(d, sy.ideal_series(kind, 6.0), can_log=False)
        ink[kind] = (pixels(plots.plot_gait(d)) < 50).mean()
    assert ink["tripod"] > 2 * ink["wave"]


def test_gait_rows_follow_the_swing_flags(tmp_path):
    # only L1 swings (one block) vs only R3 swings (same block): L1's ink is in the top row,
    # R3's in the bottom row of the diagram
    img = {}
    for i, leg in ((0, "L1"), (5, "R3")):
        s = sy.ideal_series("tripod", 4.0)
        s.swing[:] = False
        s.swing[i, 100:200] = True
        d = tmp_path / leg
        sy.write_run(d, s, can_log=False)
        img[leg] = pixels(plots.plot_gait(d))
    h = img["L1"].shape[0]
    rows_l1 = np.nonzero(img["L1"] < img["R3"] - 100)[0]
    rows_r3 = np.nonzero(img["R3"] < img["L1"] - 100)[0]
    assert rows_l1.size > 1000 and rows_r3.size > 1000        # a bar of many pixels each
    assert rows_l1.max() < 0.35 * h < rows_r3.min()
    assert plots.swing_intervals(s.t, s.swing[5]) == [(1.0, pytest.approx(1.0))]


def test_frames_window_and_terrain(tmp_path):
    s = sy.ideal_series("tripod", 4.0)
    terrain = {"tracks": {leg: {"x": [-1.0, 0.3, 0.3, 0.5, 0.5, 5.0],
                                "z": [0.0, 0.0, 0.02, 0.02, 0.0, 0.0]} for leg in LEGS}}
    sy.write_run(tmp_path, s, terrain=terrain, can_log=False)
    a = plots.plot_frames(tmp_path, path=tmp_path / "a.png", t0=1.0, t1=2.0)
    b = plots.plot_frames(tmp_path, path=tmp_path / "b.png", t0=2.0, t1=3.0)
    assert_nontrivial(a)
    assert a.read_bytes() != b.read_bytes()
    with pytest.raises(ValueError):
        plots.plot_frames(tmp_path, path=tmp_path / "c.png", t0=50.0, t1=60.0)


def test_clip_polyline_keeps_steps():
    x = np.array([0.0, 1.0, 1.0, 2.0])
    z = np.array([0.0, 0.0, 0.1, 0.1])
    xs, zs = plots.clip_polyline(x, z, 0.5, 1.5)
    assert list(xs) == [0.5, 1.0, 1.0, 1.5] and list(zs) == [0.0, 0.0, 0.1, 0.1]


def test_leg_points_follow_the_angle_convention():
    g = {"hip_x": 0.1, "hip_z": 0.0, "seg_len": [0.04, 0.08, 0.10]}
    # coxa straight down, femur forward (ccw +90 deg from coxa), tibia down again
    pts = plots.leg_points_world(g, [-np.pi / 2, np.pi / 2, -np.pi / 2], None, 1.0, 0.2, 0.0)
    assert np.allclose(pts, [[1.1, 0.2], [1.1, 0.16], [1.18, 0.16], [1.18, 0.06]])
    # body pitched nose-up by 90 deg: the hip is above the body centre
    pts = plots.leg_points_world(g, [0.0, 0.0, 0.0], None, 0.0, 0.0, np.pi / 2)
    assert np.allclose(pts[0], [0.0, 0.1])


def test_synthetic_joint_angles_reach_the_feet():
    s = sy.ideal_series("wave", 1.0)
    for i, leg in enumerate(LEGS):
        g = sy.ROBOT["legs"][leg]
        for k in (0, 17, 55):
            foot = plots.leg_points_world(g, s.q[i, :, k], None, 0.0, 0.0, 0.0)[-1]
            assert np.allclose(foot, [g["hip_x"] + s.foot_x[i, k], s.foot_z[i, k]], atol=1e-9)


def test_animation_gif(run_dir, tmp_path):
    p = plots.make_animation(run_dir, path=tmp_path / "walk.gif", fps=20, max_frames=400)
    img = Image.open(p)
    assert img.n_frames == 120                     # 6 s at 20 frames per s of sim time
    assert img.info["duration"] == 50
    img.seek(0)
    f0 = np.asarray(img.convert("L"), dtype=float)
    img.seek(60)
    f1 = np.asarray(img.convert("L"), dtype=float)
    assert f0.std() > 10 and np.abs(f0 - f1).mean() > 0.5   # legs move between frames
    again = plots.make_animation(run_dir, path=tmp_path / "again.gif")
    assert again.read_bytes() == p.read_bytes()


def test_animation_frame_cap(run_dir, tmp_path):
    p = plots.make_animation(run_dir, path=tmp_path / "short.gif", fps=20, max_frames=50)
    img = Image.open(p)
    assert img.n_frames == 50
    assert img.info["duration"] == 120   # stride 12 ticks keeps real-time playback


def test_make_all(run_dir):
    paths = plots.make_all(run_dir, video=False)
    assert [p.name for p in paths] == ["gait.png", "positions.png", "frames.png"]
    assert all(p.stat().st_size > 5000 for p in paths)
