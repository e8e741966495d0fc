"""Pictures of a run (walknet_sim.plots): every kind is written, is not blank, is reproducible,
and shows what it should (bars where the legs swing, terrain under the feet)."""

import json

import numpy as np
import pytest
from PIL import Image

from matplotlib.colors import to_rgb
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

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


def panels(fig):
    return [ax for ax in fig.axes if ax.get_title(loc="right")]


def robots(ax):
    """The drawn robots of a frames.png panel from the drawing's data: {gid: artists}."""
    out = {}
    for a in [*ax.lines, *ax.patches]:
        gid = a.get_gid() or ""
        if gid.startswith("robot "):
            out.setdefault(gid, []).append(a)
    return out


def x_extent(artists):
    xs = np.concatenate([np.asarray(a.get_xdata(), float) if hasattr(a, "get_xdata")
                         else np.asarray(a.get_xy(), float)[:, 0] for a in artists])
    return float(xs.min()), float(xs.max())


def test_frames_has_panels_per_side_and_a_legend_of_swing_and_stance(run_dir):
    fig = plots.frames_figure(run_dir, t0=2.0, t1=4.0)
    s = plots.load_run(run_dir).series.window(2.0, 4.0)
    ticks = plots.frame_ticks(s)
    assert len(ticks) == plots.FRAMES_MAX == 8          # 2 s: a frame every 0.25 s
    # two rows of four frames, each row a panel per side: left legs above, right legs below
    assert [ax.get_title(loc="right") for ax in panels(fig)] == ["left legs L1 L2 L3",
                                                                "right legs R1 R2 R3"] * 2
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(lab.startswith("swing") for lab in labels)
    assert any(lab.startswith("stance") for lab in labels)
    # each panel draws its four robots, each with its body and only its own side's 3 legs
    for ax in panels(fig):
        rs = robots(ax)
        assert len(rs) == 4
        for artists in rs.values():
            legs = [a for a in artists if isinstance(a, Line2D) and len(a.get_xdata()) == 4]
            bodies = [a for a in artists if isinstance(a, Polygon)]
            assert len(legs) == 3 and len(bodies) == 1
    # every frame says its time (the window's ticks, in order)
    times = [t.get_text() for t in panels(fig)[0].texts + panels(fig)[2].texts
             if t.get_text().startswith("t = ")]
    assert times == [f"t = {s.t[k]:.2f} s" for k in ticks]


@pytest.mark.parametrize("window", [(2.0, 4.0), (1.0, 2.5), (0.0, 6.0)])
def test_no_two_drawn_robots_overlap_and_each_leg_is_on_its_body(run_dir, tmp_path, window):
    """frames.png draws every frame as a whole robot apart from the others: the x extents
    of the robots (body and legs, from the drawing's data) are disjoint and in time order,
    and every leg starts at its own body (the hip on the body outline's span)."""
    fig = plots.frames_figure(run_dir, *window)
    for ax in panels(fig):
        rs = robots(ax)
        ext = [x_extent(rs[g]) for g in sorted(rs, key=lambda g: int(g.split()[1]))]
        for (lo_a, hi_a), (lo_b, hi_b) in zip(ext, ext[1:]):
            assert hi_a < lo_b, (ext, ax.get_title(loc="right"))
        for artists in rs.values():
            body = next(a for a in artists if isinstance(a, Polygon))
            bx = np.asarray(body.get_xy(), float)[:, 0]
            for leg in (a for a in artists if isinstance(a, Line2D) and len(a.get_xdata()) == 4):
                assert bx.min() <= leg.get_xdata()[0] <= bx.max()
        # the drawn robots are at least a body length apart: the centres of the outlines
        centres = [float(np.mean(np.asarray(next(a for a in rs[g] if isinstance(a, Polygon))
                                            .get_xy(), float)[:-1, 0])) for g in sorted(rs)]
        assert all(np.diff(sorted(centres)) >= 0.40)


def test_frames_on_a_real_walk_do_not_overlap(tmp_path):
    """The same check on a real run's data (0.12 m/s, 3 s): robots apart, 8 frames."""
    from walknet_sim import scenario, simulation

    d = tmp_path / "walk"
    simulation.run_scenario(scenario.from_dict({"duration_s": 3.0, "output": {"video": False}}),
                            d, pictures=False)
    fig = plots.frames_figure(d)
    assert len(panels(fig)) == 4
    for ax in panels(fig):
        ext = sorted(x_extent(a) for a in robots(ax).values())
        assert len(ext) == 4 and all(hi < lo for (_, hi), (lo, _) in zip(ext, ext[1:]))


def test_frames_tell_swing_from_stance_on_the_right_side(tmp_path):
    # only L1 swings (1..2 s): red (swing) ink in the left (upper) panel, none in the right
    # (lower) one; both panels have the blue of the stance legs
    sy.write_run(tmp_path, only_one_leg_swings(0), can_log=False)
    px = rgb(plots.plot_frames(tmp_path, t0=1.0, t1=2.5, per_row=8))
    h = px.shape[0]
    top, bottom = px[: h // 2], px[h // 2:]
    assert reddish(top).sum() > 200
    assert reddish(bottom).sum() < 20
    assert bluish(top).sum() > 200 and bluish(bottom).sum() > 200
    # the same from the drawing's data, in the default layout (two rows of four)
    fig = plots.frames_figure(tmp_path, t0=1.0, t1=2.5)
    for ax in panels(fig):
        red = [ln for ln in ax.lines if ln.get_color() == plots.SWING_COLOUR]
        assert bool(red) == ax.get_title(loc="right").startswith("left")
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
            for ax in panels(fig)]
    assert tops == pytest.approx([0.0, 0.03] * (len(tops) // 2)) and len(tops) >= 2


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
    img.seek(25)
    f1 = np.asarray(img.convert("L"), dtype=float)
    assert f0.std() > 10 and np.abs(f0 - f1).mean() > 0.5   # legs move between frames
    again = plots.make_animation(run_dir, path=tmp_path / "again.gif", fps=20)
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


def ground_band_ticks(frame):
    """Columns of the ground marks in a frame: dark pixels in the ground band of the view
    (a few rows under the ground line, which the flat ground puts at one row)."""
    g = np.asarray(frame.convert("L"), dtype=float)
    view = g[: int(0.69 * g.shape[0])]
    long_rows = np.nonzero((view < 100).sum(axis=1) > 0.9 * view.shape[1])[0]
    ground_row = max(r for r in long_rows if 20 < r < view.shape[0] - 20)  # not the frame
    band = view[ground_row + 3: ground_row + 7]
    return (band < 120).any(axis=0)


def test_animation_ground_marks_move_with_the_world(run_dir, tmp_path):
    """On flat ground the marks every 5 cm slide back under the body as it walks: between
    two frames the mark pattern shifts by the body's advance (camera following the body)."""
    p = plots.make_animation(run_dir, path=tmp_path / "walk.gif", fps=20)
    s = plots.load_run(run_dir).series
    img = Image.open(p)
    cols = []
    for j in (40, 41):
        img.seek(j)
        cols.append(ground_band_ticks(img))
    a, b = (np.nonzero(c)[0] for c in cols)
    assert a.size > 10 and b.size > 10
    spacing = float(np.median(np.diff(a[np.r_[True, np.diff(a) > 2]])))   # px per 5 cm
    expect = (s.body_x[41 * 5] - s.body_x[40 * 5]) / plots.GROUND_TICK_M * spacing
    assert expect > 3                                    # the body moved several pixels
    shifts = [sh for sh in range(1, int(spacing))
              if (np.roll(cols[0], -sh) & cols[1]).sum() > 0.8 * cols[1].sum()]
    assert shifts and abs(np.mean(shifts) - expect) <= 2.0, (shifts, expect)


def test_gif_of_the_default_run_is_small(tmp_path):
    """walk.gif of the default scenario (20 s, 0.12 m/s, flat): 800 px wide, real time,
    under 1.5 MB."""
    from walknet_sim import scenario, simulation

    d = tmp_path / "default"
    simulation.run_scenario(scenario.from_dict({"output": {"video": False}}), d, pictures=False)
    p = plots.make_animation(d)
    img = Image.open(p)
    assert img.size == (800, 400)
    assert img.n_frames == 200 and img.info["duration"] == 100    # 10 frames per s, 20 s
    assert p.stat().st_size < 1.5e6, p.stat().st_size


def test_mp4_is_readable(run_dir, tmp_path):
    """walk.mp4 through the ffmpeg of imageio-ffmpeg: H.264 that ffmpeg reads back with every
    frame, the size and the rate asked for, and the same pictures as the GIF."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    p = plots.make_animation(run_dir, path=tmp_path / "walk.mp4", fmt="mp4")
    reader = imageio_ffmpeg.read_frames(str(p))
    meta = next(reader)
    assert meta["size"] == (800, 400) and meta["fps"] == pytest.approx(plots.MP4_FPS)
    assert meta["codec"].startswith("h264")
    frames = [np.frombuffer(f, np.uint8).reshape(400, 800, 3) for f in reader]
    assert len(frames) == int(6.0 * plots.MP4_FPS)
    assert frames[0].std() > 10 and np.abs(frames[0].astype(int) - frames[25]).mean() > 0.5
    # the state boxes: at 1.5 s (only R1 swings in only_one_leg_swings) is for the GIF test;
    # here: the picture is the GIF's (grey levels within the codec's error)
    g = plots.make_animation(run_dir, path=tmp_path / "walk.gif", fps=plots.MP4_FPS)
    gif = Image.open(g)
    gif.seek(30)
    diff = np.abs(np.asarray(gif.convert("L"), float) -
                  np.asarray(Image.fromarray(frames[30]).convert("L"), float))
    assert np.median(diff) < 3 and diff.mean() < 12


def test_video_formats_of_the_scenario_key():
    assert plots.video_formats(True) == ("gif",)       # older scenarios: video = true
    assert plots.video_formats(False) == ()
    assert plots.video_formats("mp4") == ("mp4",) and plots.video_formats("both") == ("gif", "mp4")
    with pytest.raises(ValueError):
        plots.video_formats("avi")


def test_make_all_reports_progress_to_the_end(run_dir):
    calls = []
    paths = plots.make_all(run_dir, video="both", progress=lambda *a: calls.append(a))
    assert [p.name for p in paths] == ["gait.png", "positions.png", "frames.png", "walk.gif",
                                       "walk.mp4"]
    done = [c[0] for c in calls]
    total = {c[1] for c in calls}
    assert len(total) == 1 and done == sorted(done) and done[0] == 0
    assert calls[-1] == (total.pop(), calls[-1][1], "done") and done[-1] == calls[-1][1]
    whats = [c[2] for c in calls]
    for name in ("gait.png", "positions.png", "frames.png", "walk.gif", "walk.mp4"):
        assert name in whats
    assert whats.count("walk.gif") >= 60                     # a call per animation frame


def test_tqdm_progress_carries_the_runs_bar_to_the_end(run_dir):
    import io

    from tqdm import tqdm

    bar = tqdm(total=500, file=io.StringIO())
    bar.update(500)                                           # the loop's ticks
    seen = []
    hook = plots.tqdm_progress(bar)
    plots.make_all(run_dir, video=False, progress=lambda *a: (hook(*a), seen.append(bar.n)))
    assert bar.total == 500 + 3 * plots.PNG_COST and bar.n == bar.total
    assert seen == sorted(seen) and seen[0] == 500
    bar.close()


def test_animation_frame_cap(run_dir, tmp_path):
    p = plots.make_animation(run_dir, path=tmp_path / "short.gif", fps=20, max_frames=50)
    img = Image.open(p)
    assert img.n_frames == 50
    assert img.info["duration"] == 120   # stride 12 ticks keeps real-time playback


def test_make_all(run_dir):
    paths = plots.make_all(run_dir, video=False)
    assert [p.name for p in paths] == ["gait.png", "positions.png", "frames.png"]
    assert all(p.stat().st_size > 5000 for p in paths)


def fault_run(tmp_path, faults, duration=6.0):
    d = tmp_path / "faults"
    sy.write_run(d, sy.ideal_series("tripod", duration), can_log=False)
    full = [dict({"p": None, "leg": None, "t_s": 0.0, "duration_s": None, "ticks": None,
                  "rate_hz": None}, **f) for f in faults]     # as scenario.json writes them
    (d / "scenario.json").write_text(json.dumps({"fault": full}))
    return d


def hatched_rows(ax):
    """{(kind colour, y of the row)} of the fault spans drawn in the footfall axes."""
    out = set()
    for c in ax.collections:
        if c.get_hatch():
            for path in c.get_paths():
                y = float(np.mean(path.vertices[:, 1]))
                out.add((tuple(np.round(c.get_facecolor()[0][:3], 3)), round(y)))
    return out


def test_gait_names_a_whole_run_fault_in_the_title_instead_of_hatching(tmp_path):
    d = fault_run(tmp_path, [{"kind": "loss", "p": 0.1}])
    fig = plots.gait_figure(d)
    ax = fig.axes[0]
    assert "fault over the whole run: loss p=0.1 to every node" in ax.get_title()
    assert not hatched_rows(ax)                         # no row hatched for it
    # a fault of part of the run on every leg (burst) is hatched on every row
    d = fault_run(tmp_path, [{"kind": "burst", "t_s": 2.0, "duration_s": 0.5}])
    ax = plots.gait_figure(d).axes[0]
    assert "whole run" not in ax.get_title()
    assert {y for _, y in hatched_rows(ax)} == set(range(6))


def test_gait_marks_a_reset_and_tells_the_fault_kinds_apart(tmp_path):
    d = fault_run(tmp_path, [{"kind": "reset", "leg": "R2", "t_s": 2.0},
                             {"kind": "silent", "leg": "L1", "t_s": 3.0, "duration_s": 1.0},
                             {"kind": "deaf", "leg": "R3", "t_s": 1.0, "duration_s": 1.0}])
    fig = plots.gait_figure(d)
    ax = fig.axes[0]
    rows = hatched_rows(ax)
    colour = lambda kind: tuple(np.round(to_rgb(plots.FAULT_STYLE[kind][0]), 3))  # noqa: E731
    assert rows == {(colour("silent"), 5), (colour("deaf"), 0)}   # L1 top row, R3 bottom row
    # the reset: a vertical mark on R2's row (y = 1) at t = 2 s, with a marker
    marks = [ln for ln in ax.lines if ln.get_color() == plots.RESET_COLOUR]
    assert any(list(ln.get_xdata()) == [2.0, 2.0] and 0.5 < np.mean(ln.get_ydata()) < 1.5
               for ln in marks)
    assert any(ln.get_marker() == "v" for ln in marks)
    # one legend entry per kind, each in words, the reset with its own marker
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "silent L1: transmitter dead" in labels and "deaf R3: receiver dead" in labels
    assert "reset R2: MCU restarts" in labels
    assert len({plots.FAULT_STYLE[k][:2] for k in plots.FAULT_STYLE}) == len(plots.FAULT_STYLE)
    assert plots.plot_gait(d).stat().st_size > 10_000
