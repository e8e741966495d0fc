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


def reddish(px):
    """Pixels in the swing colour's hue (red, as drawn or faded toward white)."""
    r, g, b = (px[..., c].astype(int) for c in range(3))
    return (r > g + 60) & (r > b + 60)


def bluish(px):
    r, g, b = (px[..., c].astype(int) for c in range(3))
    return (b > r + 40) & (b > g + 20)


def rgb(path_or_img):
    img = path_or_img if isinstance(path_or_img, Image.Image) else Image.open(path_or_img)
    return np.asarray(img.convert("RGB"))


def only_one_leg_swings(leg_index, ticks=slice(100, 200), duration=4.0):
    s = sy.ideal_series("tripod", duration)
    s.swing[:] = False
    s.swing[leg_index, ticks] = True
    return s


def test_frames_has_a_panel_per_side_and_a_legend_of_swing_and_stance(run_dir):
    fig = plots.frames_figure(run_dir, t0=2.0, t1=4.0)
    panels = [ax for ax in fig.axes if ax.get_title(loc="right")]
    assert [ax.get_title(loc="right") for ax in panels] == ["left legs L1 L2 L3",
                                                           "right legs R1 R2 R3"]
    labels = [t.get_text() for t in panels[0].get_legend().get_texts()]
    assert any(lab.startswith("swing") for lab in labels)
    assert any(lab.startswith("stance") for lab in labels)
    # each panel draws only its own side's legs: 3 legs per frame (+ a foot dot per stance leg)
    s = plots.load_run(run_dir).series.window(2.0, 4.0)
    n_frames = len(range(0, s.n, plots.frame_stride(s)))
    for ax in panels:
        legs = [ln for ln in ax.lines if len(ln.get_xdata()) == 4]   # hip, knee, ankle, foot
        assert len(legs) == 3 * n_frames
    # a readable interval: at least 0.1 s and at most 16 frames
    assert 10 <= plots.frame_stride(s) and n_frames <= 16


def test_frames_tell_swing_from_stance_on_the_right_side(tmp_path):
    # only L1 swings (1..2 s): red (swing) ink in the left (upper) panel, none in the right
    # (lower) one; both panels have the blue of the stance legs
    sy.write_run(tmp_path, only_one_leg_swings(0), can_log=False)
    px = rgb(plots.plot_frames(tmp_path, t0=1.0, t1=2.5))
    h = px.shape[0]
    top, bottom = px[: h // 2], px[h // 2:]
    assert reddish(top).sum() > 200
    assert reddish(bottom).sum() < 20
    assert bluish(top).sum() > 200 and bluish(bottom).sum() > 200
    # no leg swings in this window: no red anywhere (the legend's swing line aside, top rows)
    px = rgb(plots.plot_frames(tmp_path, path=tmp_path / "none.png", t0=2.5, t1=3.5))
    assert reddish(px[int(0.12 * px.shape[0]):]).sum() < 20


def test_frames_draws_each_sides_own_ground(tmp_path):
    # a block under the right legs only: the lower panel has more ground ink than the upper
    s = sy.ideal_series("tripod", 4.0)
    flat = {"x": [-1.0, 5.0], "z": [0.0, 0.0]}
    block = {"x": [-1.0, 0.1, 0.1, 0.3, 0.3, 5.0], "z": [0.0, 0.0, 0.03, 0.03, 0.0, 0.0]}
    terrain = {"tracks": {leg: (flat if leg[0] == "L" else block) for leg in LEGS}}
    sy.write_run(tmp_path, s, terrain=terrain, can_log=False)
    fig = plots.frames_figure(tmp_path, t0=0.0, t1=1.5)
    tops = [max(np.max(c.get_paths()[0].vertices[:, 1]) for c in ax.collections)
            for ax in fig.axes if ax.get_title(loc="right")]
    assert tops[0] == pytest.approx(0.0) and tops[1] == pytest.approx(0.03)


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


def test_animation_is_large_and_shows_each_legs_state(tmp_path):
    # only R1 swings, 1..2 s: at t = 1.5 s the state box of R1 (4th row of the strip, right
    # edge) is red and the others blue; at 0.5 s and 3.0 s no box is red
    sy.write_run(tmp_path, only_one_leg_swings(3), can_log=False)
    p = plots.make_animation(tmp_path, path=tmp_path / "walk.gif", fps=20)
    img = Image.open(p)
    assert img.size[0] >= 800 and img.size[1] >= 380
    frames = {}
    for t in (0.5, 1.5, 3.0):
        img.seek(int(round(t * 20)))
        frames[t] = rgb(img)
    h, w = frames[0.5].shape[:2]
    boxes = lambda px: px[int(0.70 * h):, int(0.92 * w):]   # noqa: E731  the state boxes
    rows_red = np.nonzero(reddish(boxes(frames[1.5])).any(axis=1))[0]
    rows_blue = np.nonzero(bluish(boxes(frames[1.5])).any(axis=1))[0]
    assert rows_red.size > 5 and rows_blue.size > 20
    # the red box lies below three blue boxes (L1 L2 L3) and above two (R2 R3)
    assert (rows_blue < rows_red.min()).sum() > 3 * 5 and (rows_blue > rows_red.max()).sum() > 2 * 5
    assert reddish(boxes(frames[0.5])).sum() == 0 and reddish(boxes(frames[3.0])).sum() == 0
    # the leg itself is drawn in the swing colour (the far side's lighter red) in the view
    view = lambda px: px[: int(0.65 * h)]   # noqa: E731
    assert reddish(view(frames[1.5])).sum() > 30 and reddish(view(frames[0.5])).sum() == 0


def test_animation_frame_cap(run_dir, tmp_path):
    p = plots.make_animation(run_dir, path=tmp_path / "short.gif", fps=20, max_frames=50)
    img = Image.open(p)
    assert img.n_frames == 50
    assert img.info["duration"] == 120   # stride 12 ticks keeps real-time playback


def test_make_all(run_dir):
    paths = plots.make_all(run_dir, video=False)
    assert [p.name for p in paths] == ["gait.png", "positions.png", "frames.png"]
    assert all(p.stat().st_size > 5000 for p in paths)
