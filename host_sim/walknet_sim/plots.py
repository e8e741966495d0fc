"""Pictures of a run: gait.png, positions.png, frames.png and walk.gif (or walk.mp4).

- gait.png: footfall diagram as in Fig 7 of the paper: one row per leg, L1 L2 L3 R1 R2 R3 from
  the top, a black bar for every return stroke (swing flag = 1); under it a strip with the
  frame-wise gait class; the title gives the speed and the gait fractions.
- positions.png: foot x (relative to the hip, body frame) of every leg over time with the PEP
  and AEP the leg used, swing shaded.
- frames.png: superimposed side-view frames as in Fig 8, one panel per side (left legs above,
  right legs below): the body and that side's legs as stick figures every 0.1 s or more (the body
  every third of those), swing legs red and dashed, stance legs blue and solid, that side's ground
  profile beneath, over a chosen time window (default about two step cycles mid-run).
- walk.gif: side-view animation, 800 x 400 px, real-time playback, camera following the body, legs
  coloured by state (red swing, blue stance), a footfall strip of the last 3 s with a state box
  per leg, the time (mp4 through ffmpeg when asked for and available).
Every function takes a run directory (trace.csv, robot.json, terrain.json, summary.json if
there) or an already loaded RunData. Only the Agg canvas is used (no pyplot state), and PNGs are
written without a software tag, so the same data give the same bytes. Units: s, m (mm on axes).
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.collections import PolyCollection
from matplotlib.patches import Patch, Polygon
from matplotlib.transforms import Affine2D

from . import analysis
from .analysis import GAIT_CLASSES, GaitSeries
from .recorder import LEGS

LEFT_COLOUR = "#1f5fbf"
RIGHT_COLOUR = "#e07b00"
CLASS_COLOURS = {"tripod": "#2ca02c", "tetrapod": "#1f77b4", "wave": "#9467bd",
                 "all_down": "#bbbbbb", "other": "#d62728"}
PNG_META = {"Software": None}
DPI = 110


@dataclass
class RunData:
    series: GaitSeries
    robot: dict
    terrain: dict | None
    summary: dict | None
    run_dir: Path | None = None
    _metrics: dict | None = None

    @property
    def metrics(self) -> dict:
        if self._metrics is None:
            self._metrics = analysis.metrics_from_series(self.series)
        return self._metrics


def _default_robot() -> dict:
    try:  # the plant's geometry, if that module is there
        from .geometry import RobotGeometry
        g = RobotGeometry()
        return {"legs": {leg: {"hip_x": lg.hip_x, "hip_z": lg.hip_z, "seg_len": list(lg.seg_len)}
                         for leg, lg in zip(LEGS, g.legs)},
                "body": {"length": g.body.length, "height": g.body.height}}
    except Exception:
        from .synthetic import ROBOT
        return ROBOT


def load_run(run: str | Path | RunData) -> RunData:
    if isinstance(run, RunData):
        return run
    d = Path(run)

    def js(name):
        p = d / name
        return json.loads(p.read_text()) if p.exists() else None

    return RunData(series=analysis.as_series(d / "trace.csv"), robot=js("robot.json") or
                   _default_robot(), terrain=js("terrain.json"), summary=js("summary.json"),
                   run_dir=d)


def _out(run: RunData, path, name: str) -> Path:
    if path is not None:
        return Path(path)
    if run.run_dir is None:
        raise ValueError(f"no run dir: say where {name} goes")
    return run.run_dir / name


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI, metadata=PNG_META)
    return path


def swing_intervals(t: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    """(start, duration) of every run of flag = 1; a run lasts until the next tick's time."""
    if t.size == 0:
        return []
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.01
    f = np.concatenate([[0], np.asarray(flag, dtype=np.int8), [0]])
    d = np.diff(f)
    starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    t_end = np.append(t, t[-1] + dt)
    return [(float(t[a]), float(t_end[b] - t[a])) for a, b in zip(starts, ends)]


def _speed_text(run: RunData) -> str:
    m = run.metrics
    parts = []
    if run.summary and run.summary.get("speed_command_mps") is not None:
        parts.append(f"command {run.summary['speed_command_mps']:.3f} m/s")
    v = m.get("mean_body_speed_mps")
    if v is not None:
        parts.append(f"mean body speed {v:.3f} m/s")
    return ", ".join(parts)


def _fractions_text(m: dict) -> str:
    f = m["gait_fractions"]
    return "  ".join(f"{k.replace('_', '-')} {100 * f[k]:.0f}%" for k in GAIT_CLASSES)


# ---------------------------------------------------------------------------------------------
# gait.png
# ---------------------------------------------------------------------------------------------

def _perturbations(run: RunData) -> dict[str, list[tuple[float, float]]]:
    """(start, duration) of every held-leg perturbation of the run, by leg (scenario.json)."""
    out: dict[str, list[tuple[float, float]]] = {}
    p = run.run_dir / "scenario.json" if run.run_dir is not None else None
    if p is None or not p.exists():
        return out
    for item in json.loads(p.read_text()).get("perturbation", []):
        out.setdefault(item["leg"], []).append((float(item["t_s"]), float(item["duration_s"])))
    return out


def fault_windows(run: Any, end_s: float) -> dict[str, list[tuple[float, float]]]:
    """(start, duration) of every [[fault]] of the run (scenario.json, faults.py), by leg: a
    fault of one leg marks that leg, a bus-wide one (loss to all, burst, babble) or one of
    the body node marks every leg; a reset (instantaneous) is drawn one tick wide."""
    run_dir = run.run_dir if isinstance(run, RunData) else Path(run)
    p = run_dir / "scenario.json" if run_dir is not None else None
    out: dict[str, list[tuple[float, float]]] = {leg: [] for leg in LEGS}
    if p is None or not p.exists():
        return out
    for f in json.loads(p.read_text()).get("fault", []):
        t = float(f.get("t_s") or 0.0)
        d = f.get("duration_s")
        d = 0.01 if f["kind"] == "reset" else (float(d) if d is not None else max(end_s - t, 0.0))
        leg = f.get("leg")
        for name in ([leg] if leg in out else LEGS):
            out[name].append((t, d))
    return out


def plot_gait(run: Any, path=None, t0: float | None = None, t1: float | None = None) -> Path:
    """Footfall diagram (Fig 7): a black bar per return stroke, legs L1 L2 L3 R1 R2 R3."""
    run = load_run(run)
    s = run.series.window(t0, t1)
    m = run.metrics if (t0 is None and t1 is None) else analysis.metrics_from_series(s)
    span = float(s.t[-1] - s.t[0]) if s.n > 1 else 1.0
    fig = Figure(figsize=(min(16.0, max(8.0, 0.5 * span + 4)), 4.2))
    gs = fig.add_gridspec(2, 1, height_ratios=[6, 1], hspace=0.08)
    ax = fig.add_subplot(gs[0])
    axc = fig.add_subplot(gs[1], sharex=ax)
    held = _perturbations(run)
    faulted = fault_windows(run, float(s.t[-1]) + (s.dt if s.n > 1 else 0.0) if s.n else 0.0)
    for row, leg in enumerate(LEGS):
        y = len(LEGS) - 1 - row
        if faulted.get(leg):  # where a fault of the bus or of this leg's board acted (faults.py)
            ax.broken_barh(faulted[leg], (y - 0.45, 0.9), facecolors="#cfe0f5", edgecolors="#2c6fbb",
                           hatch="\\\\", lw=0.6)
        if held.get(leg):  # where the leg's servos were held (Fig 7a's interrupted leg)
            ax.broken_barh(held[leg], (y - 0.45, 0.9), facecolors="#f4c7c3", edgecolors="#c0392b",
                           hatch="///", lw=0.6)
        bars = swing_intervals(s.t, s.swing[row])
        ax.broken_barh(bars, (y - 0.32, 0.64), facecolors="black", edgecolors="none")
    ax.set_yticks(range(len(LEGS)))
    ax.set_yticklabels(list(reversed(LEGS)))
    ax.set_ylim(-0.6, len(LEGS) - 0.4)
    ax.axhline(2.5, color="0.6", lw=0.8)  # left legs above, right legs below
    ax.tick_params(labelbottom=False)
    ax.set_ylabel("leg (black = return stroke)")
    ax.grid(axis="x", color="0.85", lw=0.6)
    ax.set_axisbelow(True)
    tcs = m.get("tripod_coordination_strength")
    title = "Footfall pattern"
    sp = _speed_text(run)
    if sp:
        title += f" - {sp}"
    ax.set_title(f"{title}\n{_fractions_text(m)}"
                 + (f"   tripod coordination strength {tcs:.2f}" if tcs is not None else ""),
                 fontsize=10)
    # frame-wise gait class strip
    cls = analysis.gait_class_per_tick(s.swing)
    for ci, name in enumerate(GAIT_CLASSES):
        axc.broken_barh(swing_intervals(s.t, cls == ci), (0, 1),
                        facecolors=CLASS_COLOURS[name], edgecolors="none")
    axc.set_yticks([])
    axc.set_ylim(0, 1)
    axc.set_xlim(s.t[0], s.t[-1] + (s.dt if s.n > 1 else 0.0))
    axc.set_xlabel("time (s)")
    handles = [Patch(color=CLASS_COLOURS[n], label=n.replace("_", "-")) for n in GAIT_CLASSES]
    if any(faulted.values()):
        handles.append(Patch(facecolor="#cfe0f5", edgecolor="#2c6fbb", hatch="\\\\",
                             label="fault (docs/faults.md)"))
    if any(held.values()):
        handles.append(Patch(facecolor="#f4c7c3", edgecolor="#c0392b", hatch="///",
                             label="leg held (perturbation)"))
    axc.legend(handles=handles, ncol=len(handles), fontsize=7, loc="upper center",
               bbox_to_anchor=(0.5, -0.9), frameon=False)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.86, bottom=0.24)
    return _save(fig, _out(run, path, "gait.png"))


# ---------------------------------------------------------------------------------------------
# positions.png
# ---------------------------------------------------------------------------------------------

def plot_positions(run: Any, path=None, t0: float | None = None, t1: float | None = None) -> Path:
    """Foot x of every leg over time with its PEP and AEP; return strokes shaded."""
    run = load_run(run)
    s = run.series.window(t0, t1)
    if s.foot_x is None:
        raise ValueError("trace has no foot_x_m")
    span = float(s.t[-1] - s.t[0]) if s.n > 1 else 1.0
    fig = Figure(figsize=(min(16.0, max(8.0, 0.5 * span + 4)), 9.0))
    axes = fig.subplots(len(LEGS), 1, sharex=True, sharey=True)
    for row, (leg, ax) in enumerate(zip(LEGS, axes)):
        colour = LEFT_COLOUR if leg[0] == "L" else RIGHT_COLOUR
        for a, w in swing_intervals(s.t, s.swing[row]):
            ax.axvspan(a, a + w, color="0.88", lw=0)
        ax.plot(s.t, 1e3 * s.foot_x[row], color=colour, lw=1.2, label="foot x")
        if s.pep is not None:
            ax.plot(s.t, 1e3 * s.pep[row], color="#c0392b", lw=0.9, ls="--", label="PEP")
        if s.aep is not None:
            ax.plot(s.t, 1e3 * s.aep[row], color="#27ae60", lw=0.9, ls="--", label="AEP")
        ax.set_ylabel("x (mm)", fontsize=8)
        ax.text(-0.1, 0.5, leg, transform=ax.transAxes, fontsize=11, fontweight="bold",
                va="center", ha="center", color=colour)
        ax.margins(y=0.1)
        ax.grid(color="0.9", lw=0.5)
    axes[0].legend(loc="upper right", ncol=4, fontsize=8, framealpha=0.9,
                   handles=[*axes[0].get_lines(), Patch(color="0.88", label="return stroke")])
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(s.t[0], s.t[-1])
    title = "Foot position relative to the hip (body frame)"
    sp = _speed_text(run)
    axes[0].set_title(title + (f" - {sp}" if sp else ""), fontsize=10)
    fig.subplots_adjust(left=0.13, right=0.98, top=0.95, bottom=0.06, hspace=0.12)
    return _save(fig, _out(run, path, "positions.png"))


# ---------------------------------------------------------------------------------------------
# Side view geometry
# ---------------------------------------------------------------------------------------------

def _rot(pitch: float, x: float, z: float) -> tuple[float, float]:
    c, s = math.cos(pitch), math.sin(pitch)
    return c * x - s * z, s * x + c * z


def leg_points_world(leg_geom: dict, q: Sequence[float] | None, foot: tuple[float, float] | None,
                     body_x: float, body_z: float, pitch: float) -> np.ndarray:
    """World points hip, knee, ankle, foot (joint angles) or hip, foot (no angles), shape (k, 2)."""
    hx, hz = _rot(pitch, leg_geom["hip_x"], leg_geom.get("hip_z", 0.0))
    x, z = body_x + hx, body_z + hz
    pts = [(x, z)]
    if q is not None and np.all(np.isfinite(q)):
        a = pitch
        for length, qi in zip(leg_geom["seg_len"], q):
            a += qi
            x += length * math.cos(a)
            z += length * math.sin(a)
            pts.append((x, z))
    elif foot is not None:
        fx, fz = _rot(pitch, *foot)
        pts.append((x + fx, z + fz))
    return np.array(pts)


def body_outline(robot: dict, body_x: float, body_z: float, pitch: float) -> np.ndarray:
    L = robot.get("body", {}).get("length", 0.4)
    H = robot.get("body", {}).get("height", 0.05)
    corners = [(-L / 2, -H / 2), (L / 2, -H / 2), (L / 2, H / 2), (-L / 2, H / 2)]
    return np.array([(body_x + px, body_z + pz) for px, pz in
                     (_rot(pitch, cx, cz) for cx, cz in corners)])


def _legs_at(run: RunData, s: GaitSeries, k: int) -> list[tuple[str, np.ndarray]]:
    out = []
    bx = float(s.body_x[k]) if s.body_x is not None else 0.0
    bz = float(s.body_z[k]) if s.body_z is not None else 0.0
    bp = float(s.pitch[k]) if s.pitch is not None else 0.0
    for i, leg in enumerate(LEGS):
        q = s.q[i, :, k] if s.q is not None else None
        foot = ((float(s.foot_x[i, k]), float(s.foot_z[i, k]))
                if s.foot_x is not None and s.foot_z is not None else None)
        out.append((leg, leg_points_world(run.robot["legs"][leg], q, foot, bx, bz, bp)))
    return out


def _terrain_lines(terrain: dict | None) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Distinct terrain tracks as (label, x, z); identical tracks are drawn once."""
    if not terrain or "tracks" not in terrain:
        return []
    seen: dict[tuple, list[str]] = {}
    data = {}
    for leg in LEGS:
        tr = terrain["tracks"].get(leg)
        if tr is None:
            continue
        key = (tuple(np.round(tr["x"], 6)), tuple(np.round(tr["z"], 6)))
        seen.setdefault(key, []).append(leg)
        data[key] = (np.asarray(tr["x"], float), np.asarray(tr["z"], float))
    return [(" ".join(legs), *data[key]) for key, legs in seen.items()]


def _track_colour(label: str) -> str:
    legs = label.split()
    if all(leg[0] == "L" for leg in legs):
        return "#0b3d91"
    if all(leg[0] == "R" for leg in legs):
        return "#a04f00"
    return "0.35"


def clip_polyline(x: np.ndarray, z: np.ndarray, lo: float, hi: float):
    """The part of a ground polyline over [lo, hi], its ends interpolated (vertical edges kept)."""
    inside = (x > lo) & (x < hi)
    xs = np.concatenate([[lo], x[inside], [hi]])
    zs = np.concatenate([[np.interp(lo, x, z)], z[inside], [np.interp(hi, x, z)]])
    return xs, zs


def _draw_terrain(ax, terrain, x_lo: float, x_hi: float) -> None:
    lines = _terrain_lines(terrain)
    for label, x, z in lines:
        xs, zs = clip_polyline(x, z, x_lo, x_hi)
        if len(lines) == 1:
            ax.plot(xs, zs, color="0.25", lw=1.6, label="ground", zorder=6)
            ax.fill_between(xs, zs, float(np.min(zs)) - 1.0, color="0.92", zorder=0)
        else:
            # on top of the legs: where the ground is matters more than a foot behind it
            ax.plot(xs, zs, color=_track_colour(label), lw=1.8, label=f"ground {label}",
                    zorder=6, alpha=0.85)


# ---------------------------------------------------------------------------------------------
# frames.png
# ---------------------------------------------------------------------------------------------

STANCE_COLOUR = "#1f3f8f"   # power stroke: dark blue, solid
SWING_COLOUR = "#d62728"    # return stroke: red, dashed
BODY_COLOUR = "0.25"
SIDES = (("left", ("L1", "L2", "L3")), ("right", ("R1", "R2", "R3")))


def default_window(s: GaitSeries, length_s: float | None = None) -> tuple[float, float]:
    """About two step cycles (1..3 s) in the middle of the run (past the start-up transient)."""
    if length_s is None:
        per = analysis.metrics_from_series(s).get("mean_period_s")
        length_s = min(3.0, max(1.0, 2.0 * per)) if per else 1.5
    t_a, t_b = float(s.t[0]), float(s.t[-1])
    if t_b - t_a <= length_s:
        return t_a, t_b
    mid = 0.5 * (t_a + t_b)
    return mid - length_s / 2, mid + length_s / 2


def frame_stride(s: GaitSeries, min_interval_s: float = 0.1, min_advance_m: float = 0.025,
                 max_frames: int = 16) -> int:
    """Ticks between two drawn frames, so that successive stick figures stand apart: at
    least min_interval_s, the body at least min_advance_m further on average, at most
    max_frames in the window (Fig 8 draws the legs every 5th video frame, the body every
    15th)."""
    dt = s.dt if s.n > 1 else 0.01
    stride = max(1, int(round(min_interval_s / dt)), int(math.ceil(s.n / max_frames)))
    if s.body_x is not None and s.n > 1:
        speed = abs(float(s.body_x[-1] - s.body_x[0])) / (s.n * dt)
        if speed > 0:
            stride = max(stride, min(int(math.ceil(min_advance_m / speed / dt)),
                                     max(1, s.n // 4)))
    return stride


def _side_tracks(terrain: dict | None, legs: Sequence[str]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The distinct ground profiles (x, z) under the given legs (terrain.json)."""
    out, seen = [], set()
    for leg in legs:
        tr = (terrain or {}).get("tracks", {}).get(leg)
        if tr is None:
            continue
        key = (tuple(np.round(tr["x"], 6)), tuple(np.round(tr["z"], 6)))
        if key not in seen:
            seen.add(key)
            out.append((np.asarray(tr["x"], float), np.asarray(tr["z"], float)))
    return out


def frames_figure(run: Any, t0: float | None = None, t1: float | None = None,
                  min_interval_s: float = 0.1, body_every: int = 3) -> Figure:
    """The figure of frames.png (Fig 8's side view), one panel per side of the robot: the
    body outline and that side's three legs as stick figures every `frame_stride` ticks
    (at least min_interval_s apart), the body every body_every-th of those; a leg in its
    return stroke (swing flag 1) red and dashed, in its power stroke dark blue and solid,
    its foot a dot when on the ground; the ground profile of that side's tracks beneath.
    Later frames are drawn darker (the direction of time)."""
    run = load_run(run)
    if run.series.body_x is None:
        raise ValueError("trace has no body pose")
    if t0 is None and t1 is None:
        t0, t1 = default_window(run.series)
    s = run.series.window(t0, t1)
    if s.n == 0:
        raise ValueError(f"no ticks in the window {t0}..{t1}")
    stride = frame_stride(s, min_interval_s)
    ticks = list(range(0, s.n, stride))
    body = run.robot.get("body", {})
    L, H = body.get("length", 0.4), body.get("height", 0.05)
    x_lo = float(np.nanmin(s.body_x)) - 0.6 * L
    x_hi = float(np.nanmax(s.body_x)) + 0.6 * L
    poses = {k: _legs_at(run, s, k) for k in ticks}
    z_feet = [float(np.nanmin(p[:, 1])) for k in ticks for _, p in poses[k]]
    z_bot = min(min(z_feet), 0.0) - 0.02
    z_top = float(np.nanmax(s.body_z)) + H + 0.02
    width = min(18.0, max(9.0, 15.0 * (x_hi - x_lo)))
    panel_h = width * 0.86 * (z_top - z_bot) / (x_hi - x_lo)
    fig = Figure(figsize=(width, 2 * panel_h + 1.6))
    axes = fig.subplots(2, 1, sharex=True)
    n = len(ticks)
    for ax, (side, legs) in zip(axes, SIDES):
        for x, z in _side_tracks(run.terrain, legs):
            xs, zs = clip_polyline(x, z, x_lo, x_hi)
            ax.fill_between(xs, zs, z_bot - 1.0, color="0.88", lw=0, zorder=0)
            ax.plot(xs, zs, color="0.2", lw=1.5, zorder=1)
        for j, k in enumerate(ticks):
            fade = 0.35 + 0.65 * j / max(n - 1, 1)
            if j % body_every == 0:
                poly = body_outline(run.robot, float(s.body_x[k]), float(s.body_z[k]),
                                    float(s.pitch[k]) if s.pitch is not None else 0.0)
                ax.add_patch(Polygon(poly, closed=True, fill=False, ec=BODY_COLOUR, lw=1.0,
                                     alpha=fade, zorder=2))
            for leg, pts in poses[k]:
                if leg not in legs:
                    continue
                swing = bool(s.swing[LEGS.index(leg), k])
                ax.plot(pts[:, 0], pts[:, 1], color=SWING_COLOUR if swing else STANCE_COLOUR,
                        ls="--" if swing else "-", lw=1.3 if swing else 1.5, alpha=fade,
                        zorder=4 if swing else 3, solid_capstyle="round")
                if not swing:
                    ax.plot(pts[-1, 0], pts[-1, 1], "o", color=STANCE_COLOUR, ms=3, alpha=fade,
                            zorder=3)
        ax.set_aspect("equal")
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(z_bot, z_top)
        ax.set_ylabel("z (m)")
        ax.set_title(f"{side} legs {' '.join(legs)}", fontsize=10, loc="right")
    axes[-1].set_xlabel("x (m)")
    handles = [Line2D([], [], color=STANCE_COLOUR, lw=1.5, marker="o", ms=3,
                      label="stance (power stroke, foot down)"),
               Line2D([], [], color=SWING_COLOUR, lw=1.3, ls="--", label="swing (return stroke)"),
               Patch(fill=False, ec=BODY_COLOUR, label="body"),
               Patch(color="0.88", label="ground (that side's track)")]
    axes[0].legend(handles=handles, loc="lower left", ncol=4, fontsize=8, frameon=False,
                   bbox_to_anchor=(0.0, 1.08), borderaxespad=0.0)
    dt = s.dt if s.n > 1 else 0.01
    fig.suptitle(f"Side view (Fig 8), t = {s.t[0]:.2f} to {s.t[-1]:.2f} s: legs every "
                 f"{stride * dt:.2f} s, body every {body_every * stride * dt:.2f} s, "
                 "later = darker", fontsize=10, x=0.01, ha="left", y=0.995)
    fig.subplots_adjust(left=0.06, right=0.99, top=1 - 0.75 / fig.get_figheight(),
                        bottom=0.5 / fig.get_figheight(), hspace=0.3)
    return fig


def plot_frames(run: Any, path=None, t0: float | None = None, t1: float | None = None,
                min_interval_s: float = 0.1, body_every: int = 3) -> Path:
    """frames.png: superimposed side views of each side (Fig 8), see frames_figure."""
    run = load_run(run)
    fig = frames_figure(run, t0, t1, min_interval_s, body_every)
    return _save(fig, _out(run, path, "frames.png"))


# ---------------------------------------------------------------------------------------------
# walk.gif / walk.mp4
# ---------------------------------------------------------------------------------------------

def _frame_ticks(s: GaitSeries, fps: float, max_frames: int) -> tuple[np.ndarray, float]:
    """Tick indices of the animation frames and the frame duration in s (real time)."""
    dt = s.dt if s.n > 1 else 0.01
    stride = max(1, int(round(1.0 / (fps * dt))))
    stride = max(stride, int(math.ceil(s.n / max_frames)))
    return np.arange(0, s.n, stride), stride * dt


ANIM_HISTORY_S = 3.0   # the footfall strip under the animation shows this much of the past
FAR_SWING_COLOUR = "#f19a9b"    # the far (right) side's legs: the same hues, lighter
FAR_STANCE_COLOUR = "#8fa3d6"


def _gif_palette():
    """One fixed palette for every frame (stable colours, the same bytes): greys, and each
    colour drawn blended toward the white background and the grey ground (antialiasing),
    so that a state colour is never mapped to a neighbour's hue."""
    from PIL import Image
    from matplotlib.colors import to_rgb

    bases = [SWING_COLOUR, STANCE_COLOUR, FAR_SWING_COLOUR, FAR_STANCE_COLOUR,
             _track_colour("L1"), _track_colour("R1")]
    cols = [(v, v, v) for v in np.linspace(0.0, 1.0, 40)]
    for c in bases:
        rgb = np.array(to_rgb(c))
        for bg in (1.0, 0.92):
            cols += [tuple(a * rgb + (1 - a) * bg) for a in np.linspace(0.2, 1.0, 9)]
    flat = [int(round(255 * v)) for c in cols for v in c]
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat + flat[:3] * (256 - len(cols)))
    return pal


def make_animation(run: Any, path=None, fps: float = 20.0, max_frames: int = 400,
                   fmt: str = "gif", size=(10.0, 5.0), dpi: int = 80) -> Path:
    """Side-view animation following the body (800 x 400 px by default): the near (left)
    legs thick, the far (right) legs thin and lighter, each red while in its return stroke
    and blue in its power stroke; under it a strip with the last ANIM_HISTORY_S s of return
    strokes per leg as in gait.png and a box per leg with its state now; the time.
    fmt 'gif' (pillow), 'mp4' (ffmpeg), or 'auto'. The GIF is drawn by blitting: the static
    parts (axes, labels) are drawn once, each frame redraws only what moves."""
    import matplotlib
    from PIL import Image, ImageDraw, ImageFont

    run = load_run(run)
    s = run.series
    if s.body_x is None:
        raise ValueError("trace has no body pose")
    if fmt == "auto":
        fmt = "mp4" if shutil.which("ffmpeg") else "gif"
    if fmt == "mp4" and not shutil.which("ffmpeg"):
        raise RuntimeError("mp4 needs ffmpeg, which is not installed; use fmt='gif'")
    blit = fmt == "gif"
    out = _out(run, path, f"walk.{fmt}")
    ticks, frame_s = _frame_ticks(s, fps, max_frames)
    L = run.robot.get("body", {}).get("length", 0.4)
    fig = Figure(figsize=size, dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    strip_h = 0.30            # share of the height for the leg-state strip
    ax = fig.add_axes((0.01, strip_h + 0.01, 0.98, 0.98 - strip_h))
    axs = fig.add_axes((0.05, 0.08, 0.93, strip_h - 0.11))
    ax_w, ax_h = 0.98 * size[0], (0.98 - strip_h) * size[1]
    z_top = float(np.nanmax(s.body_z)) + 0.05
    z_bot = min(-0.02, float(np.nanmin(s.body_z)) - 0.14)
    half = max(0.75 * L, 0.5 * (z_top - z_bot) * ax_w / ax_h)
    z_bot = z_top - 2 * half * ax_h / ax_w
    x_all_lo, x_all_hi = float(np.nanmin(s.body_x)) - 2 * half, float(np.nanmax(s.body_x)) + 2 * half
    # the ground: each distinct track's line, and under the first a filled patch of the
    # visible stretch only (a fill of the whole run costs more to draw at every frame)
    grounds = _terrain_lines(run.terrain)
    ground_fill = Polygon([[0, 0]], closed=True, fc="0.92", ec="none", zorder=0)
    ax.add_patch(ground_fill)
    for name, x, z in grounds:
        xs, zs = clip_polyline(x, z, x_all_lo, x_all_hi)
        ax.plot(xs, zs, lw=1.6, zorder=6, alpha=0.85,
                color="0.25" if len(grounds) == 1 else _track_colour(name))
    moving = [ground_fill, *ax.lines]   # the ground moves with the camera
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_ylim(z_bot, z_top)
    # every frame's view is 2 * half wide: lay the axes out for the first one (blitting
    # draws the artists only, so the box must be right before the background is taken)
    ax.set_xlim(float(s.body_x[0]) - half, float(s.body_x[0]) + half)
    body = Polygon(body_outline(run.robot, 0, 0, 0), closed=True, fc="0.35", ec="black", zorder=4)
    ax.add_patch(body)
    # right legs (far side) drawn first, thinner and lighter; left legs (near side) on top
    lines = {leg: ax.plot([], [], lw=3.0 if leg[0] == "L" else 1.8, marker="o",
                          ms=3.5 if leg[0] == "L" else 2.5, zorder=5 if leg[0] == "L" else 3,
                          solid_capstyle="round")[0] for leg in LEGS}
    colours = {leg: (SWING_COLOUR, STANCE_COLOUR) if leg[0] == "L" else
               (FAR_SWING_COLOUR, FAR_STANCE_COLOUR) for leg in LEGS}
    ax.text(0.99, 0.97, "near side L thick, far side R thin\nred = swing, blue = stance",
            transform=ax.transAxes, fontsize=9, va="top", ha="right")
    # leg-state strip in time relative to now: gait.png's bars slide left under fixed ticks
    dt = s.dt if s.n > 1 else 0.01
    box_w = 0.3   # s, width of the state box right of "now"
    rects = []
    for row, leg in enumerate(LEGS):
        y = len(LEGS) - 1 - row
        rects += [[(a, y - 0.35), (a + w, y - 0.35), (a + w, y + 0.35), (a, y + 0.35)]
                  for a, w in swing_intervals(s.t, s.swing[row])]
    bars = PolyCollection(rects, facecolors="black", edgecolors="none")
    axs.add_collection(bars)
    axs.set_yticks(range(len(LEGS)))
    axs.set_yticklabels(list(reversed(LEGS)), fontsize=8)
    axs.set_ylim(-0.6, len(LEGS) - 0.4)
    axs.set_xlim(-ANIM_HISTORY_S, 0.05 + box_w + dt)
    axs.set_xticks(np.arange(-math.floor(ANIM_HISTORY_S), 0.5, 1.0))
    axs.set_xticklabels([f"{v:.0f} s" if v else "now" for v in axs.get_xticks()], fontsize=8)
    axs.tick_params(axis="x", pad=1)
    axs.axhline(2.5, color="0.6", lw=0.8)
    axs.axvline(0.0, color="0.4", lw=1.0)
    axs.set_title("black = return stroke (swing); box = state now", fontsize=8, pad=2, loc="left")
    boxes = PolyCollection([[(0.05, y - 0.4), (0.05 + box_w, y - 0.4), (0.05 + box_w, y + 0.4),
                             (0.05, y + 0.4)] for y in range(len(LEGS) - 1, -1, -1)],
                           lw=0.8, edgecolors="black", zorder=5)
    axs.add_collection(boxes)
    moving += [body, *lines.values(), bars, boxes]
    # the time is drawn by PIL on the finished frame: a matplotlib text costs ~8 ms a frame
    font = ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" /
                                  "DejaVuSansMono.ttf"), 15)
    text_xy = (int(0.02 * dpi * size[0]), int(0.03 * dpi * size[1]))
    background = None
    if blit:
        for a in moving:
            a.set_animated(True)
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
    images = []
    mp4_writer = None
    if fmt == "mp4":
        from matplotlib.animation import FFMpegWriter
        mp4_writer = FFMpegWriter(fps=1.0 / frame_s)
        mp4_writer.setup(fig, str(out), dpi=dpi)
    palette_img = None
    for k in ticks:
        t = float(s.t[k])
        bx, bz = float(s.body_x[k]), float(s.body_z[k])
        bp = float(s.pitch[k]) if s.pitch is not None else 0.0
        body.set_xy(body_outline(run.robot, bx, bz, bp))
        for i, (leg, pts) in enumerate(_legs_at(run, s, int(k))):
            lines[leg].set_data(pts[:, 0], pts[:, 1])
            lines[leg].set_color(colours[leg][0 if s.swing[i, k] else 1])
        boxes.set_facecolors([SWING_COLOUR if sw else STANCE_COLOUR for sw in s.swing[:, k]])
        ax.set_xlim(bx - half, bx + half)
        if grounds:
            xs, zs = clip_polyline(grounds[0][1], grounds[0][2], bx - half, bx + half)
            ground_fill.set_xy(np.column_stack([np.r_[xs, xs[-1], xs[0]],
                                                np.r_[zs, z_bot - 1.0, z_bot - 1.0]]))
        bars.set_transform(Affine2D().translate(-t, 0.0) + axs.transData)
        stamp = f"t = {t:6.2f} s   x = {bx:5.2f} m"
        if mp4_writer is not None:
            ax.set_title(stamp, fontsize=10, loc="left", y=0.9)
            mp4_writer.grab_frame()
            continue
        canvas.restore_region(background)
        for a in sorted(moving, key=lambda a: a.get_zorder()):
            fig.draw_artist(a)
        img = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(),
                               "raw", "RGBA", 0, 1).convert("RGB")
        ImageDraw.Draw(img).text(text_xy, stamp, fill=(0, 0, 0), font=font)
        if palette_img is None:
            palette_img = _gif_palette()
        images.append(img.quantize(palette=palette_img, dither=Image.Dither.NONE))
    if mp4_writer is not None:
        mp4_writer.finish()
        return out
    images[0].save(out, save_all=True, append_images=images[1:], loop=0,
                   duration=int(round(1000 * frame_s)), optimize=False)
    return out


def make_all(run: Any, video: bool = True, frames_window: tuple[float, float] | None = None,
             video_fmt: str = "gif") -> list[Path]:
    """Every picture of a run into its run dir; returns the paths written."""
    run = load_run(run)
    out = [plot_gait(run), plot_positions(run)]
    w = frames_window or (None, None)
    out.append(plot_frames(run, t0=w[0], t1=w[1]))
    if video:
        out.append(make_animation(run, fmt=video_fmt))
    return out
