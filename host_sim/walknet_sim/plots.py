"""Pictures of a run: gait.png, positions.png, frames.png and walk.gif / walk.mp4.

- gait.png: footfall diagram as in Fig 7 of the paper: one row per leg, L1 L2 L3 R1 R2 R3 from
  the top, a black bar for every return stroke (swing flag = 1); under it a strip with the
  frame-wise gait class; the title gives the speed and the gait fractions and names a fault
  that acts over the whole run; a fault of part of the run is hatched where it acts, each kind
  (docs/faults.md) in its own colour and hatch, a reset is a marker; held legs hatched red.
- positions.png: foot x (relative to the hip, body frame) of every leg over time with the PEP
  and AEP the leg used, swing shaded.
- frames.png: side views as in Fig 8 as small multiples: up to FRAMES_MAX frames, each a whole
  robot (body and that side's legs, swing red and dashed, stance blue and solid, a dot where a
  foot touches the ground) on the ground it stood on, with its time; the robots stand side by
  side in time order, each about its own body centre, so that none overlaps another; a panel
  per side (left legs above, right legs below) for each row of FRAMES_PER_ROW frames.
- walk.gif / walk.mp4: side-view animation, 800 x 400 px, real-time playback, camera following
  the body, ground marks every 5 cm that move with the world, legs coloured by state (red
  swing, blue stance), a footfall strip swept in pages of 3 s with a state box per leg, the
  time. The GIF (GIF_FPS, about 1.4 MB for the default 20 s) is small; the MP4 (MP4_FPS,
  H.264 through imageio-ffmpeg's ffmpeg) is smooth.
make_all draws them all, reporting progress(done, total, what) if given a callable.
Every function takes a run directory (trace.csv, robot.json, terrain.json, summary.json,
scenario.json if there) or an already loaded RunData. Only the Agg canvas is used (no pyplot
state), and PNGs are written without a software tag, so the same data give the same bytes.
Units: s, m (mm on axes).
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
from matplotlib.patches import Patch, Polygon, Rectangle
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


# How gait.png draws each kind of [[fault]] (docs/faults.md): a fill colour, a hatch and what
# the kind does, so that the legend tells them apart. A reset is instantaneous: a marker.
FAULT_STYLE = {
    "loss": ("#8dd3c7", "....", "frames lost"),
    "burst": ("#fdb462", "xxx", "bus carries nothing"),
    "delay": ("#b3de69", "---", "frames late"),
    "silent": ("#bebada", "///", "transmitter dead"),
    "deaf": ("#ffffb3", "\\\\\\", "receiver dead"),
    "babble": ("#fb8072", "+++", "bus flooded"),
    "rogue": ("#d9d9d9", "ooo", "second board with its id"),
    "bus_off": ("#80b1d3", "|||", "bus-off"),
}
RESET_COLOUR = "#7b1fa2"
HELD_STYLE = ("#f4c7c3", "#c0392b", "///")


@dataclass
class FaultMarks:
    """What gait.png draws of a run's faults over a time window (fault_marks)."""
    whole_run: list[str]                                        # named in the title
    spans: list[tuple[str, str, list[str], float, float]]       # (kind, label, legs, t, d)
    resets: list[tuple[str, float]]                             # (leg, t)


def _fault_tables(run_dir) -> list[dict]:
    p = Path(run_dir) / "scenario.json" if run_dir is not None else None
    if p is None or not p.exists():
        return []
    return list(json.loads(p.read_text()).get("fault", []))


def fault_text(f: dict) -> str:
    """A fault table in words: 'loss p=0.1 to every node', 'silent L1', 'babble 5000 Hz'."""
    kind, leg = f["kind"], f.get("leg")
    parts = [kind.replace("_", "-")]
    if leg is not None and kind != "loss":
        parts.append(leg)
    if f.get("p") is not None:
        parts.append(f"p={f['p']:g}")
    if f.get("rate_hz") is not None:
        parts.append(f"{f['rate_hz']:g} Hz")
    if f.get("ticks") is not None:
        parts.append(f"{f['ticks']} ticks")
    if kind == "loss":
        parts.append(f"to {leg}" if leg is not None else "to every node")
    return " ".join(parts)


def _fault_legs(f: dict) -> list[str]:
    """The rows a fault marks: its leg's, or every leg for a bus-wide fault or one of the body
    node (which the legs all depend on for the speed command)."""
    leg = f.get("leg")
    return [leg] if leg in LEGS else list(LEGS)


def fault_marks(run: Any, t_lo: float, t_hi: float) -> FaultMarks:
    """The run's faults (scenario.json) over [t_lo, t_hi]: a fault acting over the whole window
    is named (whole_run; a leg's own is also a span on its row, one row is no clutter), a fault
    of part of it is a span on the rows it concerns, a reset a marker on its leg's row."""
    run_dir = run.run_dir if isinstance(run, RunData) else Path(run)
    marks = FaultMarks([], [], [])
    for f in _fault_tables(run_dir):
        t = float(f.get("t_s") or 0.0)
        if f["kind"] == "reset":
            if t_lo - 1e-9 <= t <= t_hi + 1e-9:
                marks.resets.append((f["leg"], t))
            continue
        d = f.get("duration_s")
        end = t + float(d) if d is not None else math.inf
        if end <= t_lo or t >= t_hi:
            continue
        legs = _fault_legs(f)
        whole = t <= t_lo + 1e-9 and end >= t_hi - 1e-9
        if whole:
            marks.whole_run.append(fault_text(f))
        if not whole or len(legs) == 1:
            a, b = max(t, t_lo), min(end, t_hi)
            marks.spans.append((f["kind"], fault_text(f), legs, a, b - a))
    return marks


def fault_windows(run: Any, end_s: float) -> dict[str, list[tuple[float, float]]]:
    """(start, duration) of every [[fault]] of the run (scenario.json, faults.py), by leg: a
    fault of one leg marks that leg, a bus-wide one (loss to all, burst, babble) or one of
    the body node marks every leg; a reset (instantaneous) is drawn one tick wide."""
    run_dir = run.run_dir if isinstance(run, RunData) else Path(run)
    out: dict[str, list[tuple[float, float]]] = {leg: [] for leg in LEGS}
    for f in _fault_tables(run_dir):
        t = float(f.get("t_s") or 0.0)
        d = f.get("duration_s")
        d = 0.01 if f["kind"] == "reset" else (float(d) if d is not None else max(end_s - t, 0.0))
        for name in _fault_legs(f):
            out[name].append((t, d))
    return out


def plot_gait(run: Any, path=None, t0: float | None = None, t1: float | None = None) -> Path:
    """gait.png: the footfall diagram (Fig 7), see gait_figure."""
    run = load_run(run)
    return _save(gait_figure(run, t0, t1), _out(run, path, "gait.png"))


def gait_figure(run: Any, t0: float | None = None, t1: float | None = None) -> Figure:
    """Footfall diagram (Fig 7): a black bar per return stroke, legs L1 L2 L3 R1 R2 R3; the
    faults of the run (docs/faults.md) hatched by kind where they act, a reset as a marker, a
    fault of the whole run named in the title; held legs (perturbations) hatched red."""
    run = load_run(run)
    s = run.series.window(t0, t1)
    m = run.metrics if (t0 is None and t1 is None) else analysis.metrics_from_series(s)
    span = float(s.t[-1] - s.t[0]) if s.n > 1 else 1.0
    t_lo = float(s.t[0]) if s.n else 0.0
    t_hi = float(s.t[-1]) + (s.dt if s.n > 1 else 0.0) if s.n else 0.0
    fig = Figure(figsize=(min(16.0, max(8.0, 0.5 * span + 4)), 4.4))
    gs = fig.add_gridspec(2, 1, height_ratios=[6, 1], hspace=0.08)
    ax = fig.add_subplot(gs[0])
    axc = fig.add_subplot(gs[1], sharex=ax)
    held = _perturbations(run)
    marks = fault_marks(run, t_lo, t_hi)
    row_y = {leg: len(LEGS) - 1 - row for row, leg in enumerate(LEGS)}
    kinds_drawn: dict[str, list[str]] = {}
    for kind, label, legs, a, d in marks.spans:  # where a fault of the bus or a board acted
        fc, hatch, _what = FAULT_STYLE[kind]
        for leg in legs:
            ax.broken_barh([(a, d)], (row_y[leg] - 0.45, 0.9), facecolors=fc, edgecolors="0.35",
                           hatch=hatch, lw=0.5, zorder=1)
        kinds_drawn.setdefault(kind, [])
        if label not in kinds_drawn[kind]:
            kinds_drawn[kind].append(label)
    for leg, (a, d) in ((leg, w) for leg, ws in held.items() for w in ws):
        fc, ec, hatch = HELD_STYLE  # where the leg's servos were held (Fig 7a's interrupted leg)
        ax.broken_barh([(a, d)], (row_y[leg] - 0.45, 0.9), facecolors=fc, edgecolors=ec,
                       hatch=hatch, lw=0.6, zorder=1)
    for row, leg in enumerate(LEGS):
        y = row_y[leg]
        bars = swing_intervals(s.t, s.swing[row])
        ax.broken_barh(bars, (y - 0.32, 0.64), facecolors="black", edgecolors="none", zorder=2)
    for leg, t in marks.resets:  # a reset: the MCU restarts at one instant
        y = row_y[leg]
        ax.plot([t, t], [y - 0.48, y + 0.48], color=RESET_COLOUR, lw=2.0, zorder=3)
        ax.plot([t], [y + 0.48], marker="v", ms=8, color=RESET_COLOUR, mec="white", mew=0.6,
                zorder=4, clip_on=False)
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
    title += f"\n{_fractions_text(m)}" + (f"   tripod coordination strength {tcs:.2f}"
                                           if tcs is not None else "")
    if marks.whole_run:
        title += "\nfault over the whole run: " + "; ".join(marks.whole_run)
    ax.set_title(title, fontsize=10)
    # frame-wise gait class strip
    cls = analysis.gait_class_per_tick(s.swing)
    for ci, name in enumerate(GAIT_CLASSES):
        axc.broken_barh(swing_intervals(s.t, cls == ci), (0, 1),
                        facecolors=CLASS_COLOURS[name], edgecolors="none")
    axc.set_yticks([])
    axc.set_ylim(0, 1)
    axc.set_xlim(s.t[0], t_hi)
    axc.set_xlabel("time (s)")
    handles = [Patch(color=CLASS_COLOURS[n], label=n.replace("_", "-")) for n in GAIT_CLASSES]
    extra = []
    for kind, labels in kinds_drawn.items():
        fc, hatch, what = FAULT_STYLE[kind]
        extra.append(Patch(facecolor=fc, edgecolor="0.35", hatch=hatch, lw=0.5,
                           label=f"{', '.join(labels)}: {what}"))
    if marks.resets:
        legs = sorted({leg for leg, _ in marks.resets}, key=LEGS.index)
        extra.append(Line2D([], [], color=RESET_COLOUR, lw=2.0, marker="v", ms=7,
                            label=f"reset {' '.join(legs)}: MCU restarts"))
    if any(held.values()):
        fc, ec, hatch = HELD_STYLE
        extra.append(Patch(facecolor=fc, edgecolor=ec, hatch=hatch, label="leg held (perturbation)"))
    # legends in inches from the bottom: the gait classes, then a row per 3 fault entries
    rows = math.ceil(len(extra) / 3)
    fig.set_figheight(4.4 + 0.28 * rows + (0.2 if marks.whole_run else 0.0))
    h = fig.get_figheight()
    fig.legend(handles=handles, ncol=len(handles), fontsize=7, loc="lower center",
               bbox_to_anchor=(0.5, (0.05 + 0.28 * rows) / h), frameon=False)
    if extra:  # what the hatching and the markers are (docs/faults.md)
        fig.legend(handles=extra, ncol=min(len(extra), 3), fontsize=7, loc="lower center",
                   bbox_to_anchor=(0.5, 0.04 / h), frameon=False, handlelength=2.4, handleheight=1.2)
    fig.subplots_adjust(left=0.08, right=0.98, top=1 - (0.62 + (0.2 if marks.whole_run else 0.0)) / h,
                        bottom=(0.95 + 0.28 * rows) / h)
    return fig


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


FRAMES_MAX = 8        # robots drawn in frames.png
FRAMES_PER_ROW = 4    # robots side by side in one panel


def frame_stride(s: GaitSeries, min_interval_s: float = 0.1, max_frames: int = FRAMES_MAX) -> int:
    """Ticks between two drawn frames: at least min_interval_s, at most max_frames frames in
    the window (Fig 8 of the paper draws the legs every 5th video frame)."""
    dt = s.dt if s.n > 1 else 0.01
    return max(1, int(round(min_interval_s / dt)), int(math.ceil(s.n / max_frames)))


def frame_ticks(s: GaitSeries, min_interval_s: float = 0.1, max_frames: int = FRAMES_MAX) -> list[int]:
    """The ticks (indices into s) that frames.png draws."""
    return list(range(0, s.n, frame_stride(s, min_interval_s, max_frames)))[:max_frames]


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
                  min_interval_s: float = 0.1, max_frames: int = FRAMES_MAX,
                  per_row: int = FRAMES_PER_ROW) -> Figure:
    """The figure of frames.png (Fig 8's side view) as small multiples: at most max_frames
    frames at least min_interval_s apart, each a whole robot (its body outline and that side's
    three legs) standing on the ground it stood on, labelled with its time and body x; the
    frames stand side by side in time order, each drawn about its own body centre one slot
    further right, so no two overlap (lengths and heights to scale, the gaps between the
    robots are not the distance walked). Two panels per row of frames: the left legs L1 L2 L3
    above, the right legs R1 R2 R3 below. A leg in its return stroke (swing flag 1) red and
    dashed, in its power stroke dark blue and solid; a black dot where the foot touches the
    ground (the contact sensor). Every artist of frame j has the gid 'robot j' (its ground 'ground j'), for tests."""
    run = load_run(run)
    if run.series.body_x is None:
        raise ValueError("trace has no body pose")
    if t0 is None and t1 is None:  # one step cycle: max_frames frames show a whole step
        per = run.metrics.get("mean_period_s")
        t0, t1 = default_window(run.series, min(2.0, max(0.8, per)) if per else 1.0)
    s = run.series.window(t0, t1)
    if s.n == 0:
        raise ValueError(f"no ticks in the window {t0}..{t1}")
    ticks = frame_ticks(s, min_interval_s, max_frames)
    body = run.robot.get("body", {})
    L, H = body.get("length", 0.4), body.get("height", 0.05)
    pitch = s.pitch if s.pitch is not None else np.zeros(s.n)
    poses = {k: _legs_at(run, s, k) for k in ticks}
    outlines = {k: body_outline(run.robot, float(s.body_x[k]), float(s.body_z[k]), float(pitch[k]))
                for k in ticks}
    # the slot: the widest robot (about its body centre) and a gap of a fifth of the body
    half = max(max(float(np.nanmax(np.abs(p[:, 0] - s.body_x[k]))) for _, p in poses[k])
               for k in ticks)
    half = max(half, max(float(np.max(np.abs(outlines[k][:, 0] - s.body_x[k]))) for k in ticks))
    gap = 0.2 * L
    slot = 2 * half + gap
    z_feet = [float(np.nanmin(p[:, 1])) for k in ticks for _, p in poses[k]]
    z_bot = min(min(z_feet), 0.0) - 0.03
    z_top = max(float(np.max(outlines[k][:, 1])) for k in ticks) + 0.045
    n_rows = int(math.ceil(len(ticks) / per_row))
    cols = min(per_row, len(ticks))
    x_lo, x_hi = -slot / 2, (cols - 0.5) * slot
    width = 16.0 if cols >= 3 else 9.0
    scale = 0.93 * width / (x_hi - x_lo)                 # inches per metre
    panel_h = scale * (z_top - z_bot)
    fig = Figure(figsize=(width, 2 * n_rows * (panel_h + 0.35) + 1.0))
    axes = fig.subplots(2 * n_rows, 1, squeeze=False)[:, 0]
    for row in range(n_rows):
        chunk = list(enumerate(ticks))[row * per_row:(row + 1) * per_row]
        for ax, (side, legs) in zip(axes[2 * row: 2 * row + 2], SIDES):
            tracks = _side_tracks(run.terrain, legs)
            for slot_i, (j, k) in enumerate(chunk):
                bx = float(s.body_x[k])
                off = slot_i * slot - bx                     # world x -> panel x of this slot
                for x, z in tracks:                          # the ground it stood on
                    xs, zs = clip_polyline(x, z, bx - slot / 2 + gap / 4, bx + slot / 2 - gap / 4)
                    f = ax.fill_between(xs + off, zs, z_bot - 1.0, color="0.88", lw=0, zorder=0)
                    f.set_gid(f"ground {j}")
                    ax.plot(xs + off, zs, color="0.2", lw=1.5, zorder=1, gid=f"ground {j}")
                poly = outlines[k].copy()
                poly[:, 0] += off
                ax.add_patch(Polygon(poly, closed=True, fill=False, ec=BODY_COLOUR, lw=1.2,
                                     zorder=2, gid=f"robot {j}"))
                for leg, pts in poses[k]:
                    if leg not in legs:
                        continue
                    swing = bool(s.swing[LEGS.index(leg), k])
                    ax.plot(pts[:, 0] + off, pts[:, 1], color=SWING_COLOUR if swing else STANCE_COLOUR,
                            ls="--" if swing else "-", lw=1.4 if swing else 1.6,
                            zorder=4 if swing else 3, solid_capstyle="round", gid=f"robot {j}")
                    down = (bool(s.contact[LEGS.index(leg), k]) if s.contact is not None
                            else not swing)
                    if down:  # the foot's contact sensor (a leg in stance may be in the air)
                        ax.plot(pts[-1, 0] + off, pts[-1, 1], "o", color="black", ms=3.5,
                                zorder=5, gid=f"robot {j}")
                ax.text(slot_i * slot, z_top - 0.008, f"t = {s.t[k]:.2f} s", ha="center", va="top",
                        fontsize=9, fontweight="bold", gid=f"label {j}")
                ax.text(slot_i * slot, z_bot + 0.006, f"body x = {bx:.3f} m", ha="center",
                        va="bottom", fontsize=7.5, color="0.3", gid=f"label {j}")
            ax.set_aspect("equal")
            ax.set_xlim(x_lo, x_hi)
            ax.set_ylim(z_bot, z_top)
            ax.set_xticks([])
            ax.set_ylabel("z (m)")
            ax.set_title(f"{side} legs {' '.join(legs)}", fontsize=10, loc="right")
    handles = [Line2D([], [], color=STANCE_COLOUR, lw=1.6, label="stance (power stroke)"),
               Line2D([], [], color=SWING_COLOUR, lw=1.4, ls="--", label="swing (return stroke)"),
               Line2D([], [], color="black", ls="", marker="o", ms=3.5,
                      label="foot on the ground (contact sensor)"),
               Patch(fill=False, ec=BODY_COLOUR, label="body"),
               Patch(color="0.88", label="ground under it (that side's track)")]
    h = fig.get_figheight()
    fig.legend(handles=handles, loc="upper left", ncol=5, fontsize=8, frameon=False,
               bbox_to_anchor=(0.01, 1 - 0.3 / h))
    dt = s.dt if s.n > 1 else 0.01
    step = (ticks[1] - ticks[0]) * dt if len(ticks) > 1 else 0.0
    fig.suptitle(f"Side view (Fig 8): {len(ticks)} frames from t = {s.t[ticks[0]]:.2f} to "
                 f"{s.t[ticks[-1]]:.2f} s, every {step:.2f} s, walking to the right; each robot "
                 f"drawn about its body centre, {100 * slot:.0f} cm apart (not the distance "
                 "walked), to scale", fontsize=10, x=0.01, ha="left", y=1 - 0.08 / h)
    fig.subplots_adjust(left=0.05, right=0.99, top=1 - 0.75 / h, bottom=0.1 / h,
                        hspace=0.35 / (panel_h + 0.35) * 2)
    return fig


def plot_frames(run: Any, path=None, t0: float | None = None, t1: float | None = None,
                min_interval_s: float = 0.1, max_frames: int = FRAMES_MAX,
                per_row: int = FRAMES_PER_ROW) -> Path:
    """frames.png: a robot per frame, side by side (Fig 8), see frames_figure."""
    run = load_run(run)
    fig = frames_figure(run, t0, t1, min_interval_s, max_frames, per_row)
    return _save(fig, _out(run, path, "frames.png"))


# ---------------------------------------------------------------------------------------------
# walk.gif / walk.mp4
# ---------------------------------------------------------------------------------------------

def _frame_ticks(s: GaitSeries, fps: float, max_frames: int | None) -> tuple[np.ndarray, float]:
    """Tick indices of the animation frames and the frame duration in s (real time)."""
    dt = s.dt if s.n > 1 else 0.01
    stride = max(1, int(round(1.0 / (fps * dt))))
    if max_frames:
        stride = max(stride, int(math.ceil(s.n / max_frames)))
    return np.arange(0, s.n, stride), stride * dt


ANIM_HISTORY_S = 3.0   # the footfall strip under the animation shows this much of the past
FAR_SWING_COLOUR = "#f19a9b"    # the far (right) side's legs: the same hues, lighter
FAR_STANCE_COLOUR = "#8fa3d6"
GROUND_TICK_M = 0.05   # ground marks every 5 cm (longer and numbered every GROUND_LABEL_M)
GROUND_LABEL_M = 0.5
GIF_FPS = 10.0         # walk.gif: 100 ms a frame, real-time playback, 200 frames for 20 s
MP4_FPS = 20.0         # walk.mp4: 50 ms a frame
VIDEO_FORMATS = ("gif", "mp4")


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


def ffmpeg_exe() -> str | None:
    """The ffmpeg to write walk.mp4 with: the one bundled by imageio-ffmpeg (requirements.txt),
    else one on PATH, else None."""
    try:
        import imageio_ffmpeg
        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # not installed, or no binary for this platform
        return shutil.which("ffmpeg")


def video_formats(video: Any) -> tuple[str, ...]:
    """The formats of the scenario key output.video: true = gif (older scenarios), false =
    none, "gif", "mp4" or "both"."""
    if video is True:
        return ("gif",)
    if video is False or video is None:
        return ()
    if video == "both":
        return VIDEO_FORMATS
    if video in VIDEO_FORMATS:
        return (video,)
    raise ValueError(f"video: true, false, 'gif', 'mp4' or 'both', got {video!r}")


class _Mp4Writer:
    """RGB frames into an H.264 MP4 through ffmpeg's stdin (yuv420p: every player reads it)."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float):
        import subprocess

        exe = ffmpeg_exe()
        if exe is None:
            raise RuntimeError("walk.mp4 needs ffmpeg: pip install imageio-ffmpeg (requirements.txt) "
                               "or install ffmpeg; or use video = \"gif\"")
        w, h = size
        self.proc = subprocess.Popen(
            [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
             "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an", "-c:v", "libx264",
             "-preset", "veryfast", "-crf", "26", "-pix_fmt", "yuv420p",
             "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-movflags", "+faststart",
             "-threads", "1", str(path)],
            stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def write(self, rgb: bytes) -> None:
        self.proc.stdin.write(rgb)

    def close(self) -> None:
        self.proc.stdin.close()
        err = self.proc.stderr.read().decode(errors="replace")
        if self.proc.wait() != 0:
            raise RuntimeError(f"ffmpeg failed: {err.strip()}")


def make_animation(run: Any, path=None, fps: float | None = None, max_frames: int | None = None,
                   fmt: str = "gif", size=(10.0, 5.0), dpi: int = 80, progress=None) -> Path:
    """Side-view animation following the body, 800 x 400 px by default, into walk.gif or
    walk.mp4: the ground carries a mark every 5 cm (numbered every 0.5 m) that moves with the
    world, so the walk shows on flat ground too; the near (left) legs thick, the far (right)
    legs thin and lighter, each red while in its return stroke and blue in its power stroke;
    under it a strip with the return strokes per leg as in gait.png, swept page by page of
    ANIM_HISTORY_S s up to now, and a box per leg with its state now; the time and body x.

    fmt 'gif', 'mp4' (ffmpeg: imageio-ffmpeg's or one on PATH) or 'auto' (mp4 where ffmpeg
    is there, else gif). Real-time playback at fps frames per simulated s: GIF_FPS for a GIF,
    MP4_FPS for an MP4 by default; max_frames caps the frames (a longer run is sampled more
    sparsely, still in real time). Drawn by blitting: the static parts (axes, labels) once,
    each frame only what moves. The GIF: one fixed palette, the moving parts drawn without
    antialiasing, each frame only the pixels that changed (about 1.4 MB for the default 20 s);
    the MP4: H.264, yuv420p, antialiased. progress(done, total) after each frame."""
    import matplotlib
    from matplotlib.collections import LineCollection
    from PIL import Image, ImageDraw, ImageFont

    run = load_run(run)
    s = run.series
    if s.body_x is None:
        raise ValueError("trace has no body pose")
    if fmt == "auto":
        fmt = "mp4" if ffmpeg_exe() else "gif"
    if fmt not in VIDEO_FORMATS:
        raise ValueError(f"fmt: 'gif', 'mp4' or 'auto', got {fmt!r}")
    out = _out(run, path, f"walk.{fmt}")
    ticks, frame_s = _frame_ticks(s, fps or (GIF_FPS if fmt == "gif" else MP4_FPS), max_frames)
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
    labels: list[tuple[float, float, str]] = []   # (x, z, text) of the numbered marks
    if grounds:  # marks fixed to the world under the first track: the walk shows on flat ground
        _, gx, gz = grounds[0]
        k0, k1 = math.ceil(x_all_lo / GROUND_TICK_M), math.floor(x_all_hi / GROUND_TICK_M)
        xt = np.arange(k0, k1 + 1) * GROUND_TICK_M
        zt = np.interp(xt, gx, gz)
        major = np.isclose(np.mod(xt + 1e-9, GROUND_LABEL_M), 0.0, atol=1e-6)
        depth = np.where(major, 0.016, 0.007)
        marks = LineCollection([[(x, z), (x, z - d)] for x, z, d in zip(xt, zt, depth)],
                               colors="0.3", linewidths=np.where(major, 1.6, 1.0), zorder=5)
        ax.add_collection(marks)
        moving.append(marks)
        labels = [(x, z - 0.018, f"{x:.1f} m") for x, z, m in zip(xt, zt, major) if m]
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
    # leg-state strip: pages of ANIM_HISTORY_S s swept like a monitor's trace (gait.png's bars
    # drawn up to now, the rest of the page blank): only the stretch since the last frame
    # changes, so the GIF stores little of it
    dt = s.dt if s.n > 1 else 0.01
    page_s = ANIM_HISTORY_S
    box_x, box_w = page_s + 0.12, 0.3   # the state boxes right of the page, s
    rects = []
    for row, leg in enumerate(LEGS):
        y = len(LEGS) - 1 - row
        rects += [[(a, y - 0.35), (a + w, y - 0.35), (a + w, y + 0.35), (a, y + 0.35)]
                  for a, w in swing_intervals(s.t, s.swing[row])]
    bars = PolyCollection(rects, facecolors="black", edgecolors="none", zorder=2)
    axs.add_collection(bars)
    strip_end = box_x + box_w + 0.02
    future = Rectangle((0.0, -0.6), strip_end, len(LEGS) + 0.2, fc="white", ec="none", zorder=3)
    axs.add_patch(future)
    cursor = axs.axvline(0.0, color="0.35", lw=1.0, zorder=4)
    sep = axs.axhline(2.5, xmax=page_s / strip_end, color="0.6", lw=0.8, zorder=4)
    axs.set_yticks(range(len(LEGS)))
    axs.set_yticklabels(list(reversed(LEGS)), fontsize=8)
    axs.set_ylim(-0.6, len(LEGS) - 0.4)
    axs.set_xlim(0.0, strip_end)
    page_ticks = np.arange(0.0, page_s + 1e-9, 1.0)
    axs.set_xticks(page_ticks)
    axs.set_xticklabels([""] * len(page_ticks))      # the page's times: PIL, per frame
    axs.tick_params(axis="x", pad=1)
    axs.set_title("footfall: black = return stroke (swing); box = state now; "
                  f"ground marks every {100 * GROUND_TICK_M:.0f} cm", fontsize=8, pad=2, loc="left")
    boxes = PolyCollection([[(box_x, y - 0.4), (box_x + box_w, y - 0.4), (box_x + box_w, y + 0.4),
                             (box_x, y + 0.4)] for y in range(len(LEGS) - 1, -1, -1)],
                           lw=0.8, edgecolors="black", zorder=5)
    axs.add_collection(boxes)
    moving += [body, *lines.values(), bars, future, cursor, sep, boxes]
    # text is drawn by PIL on the finished frame: a matplotlib text costs ~8 ms a frame
    fonts = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    font = ImageFont.truetype(str(fonts / "DejaVuSansMono.ttf"), 15)
    small = ImageFont.truetype(str(fonts / "DejaVuSans.ttf"), 10)
    text_xy = (int(0.02 * dpi * size[0]), int(0.03 * dpi * size[1]))
    for a in moving:
        a.set_animated(True)
        if fmt == "gif":  # hard edges change fewer pixels from frame to frame: half the size
            a.set_antialiased(False)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    w_px, h_px = canvas.get_width_height()
    ax_box = ax.get_window_extent()   # display pixels, origin bottom left
    tick_px = [(float(x), h_px - float(y) + 3) for x, y in
               axs.transData.transform([(v, -0.6) for v in page_ticks])]
    shown_page = None
    images = []
    mp4 = _Mp4Writer(out, (w_px, h_px), 1.0 / frame_s) if fmt == "mp4" else None
    palette_img = _gif_palette() if fmt == "gif" else None
    try:
        for j, k in enumerate(ticks):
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
            page = math.floor(t / page_s + 1e-9) * page_s
            if page != shown_page:
                bars.set_transform(Affine2D().translate(-page, 0.0) + axs.transData)
                shown_page = page
            now = t - page + dt
            future.set_x(now)
            future.set_width(strip_end - now)
            cursor.set_xdata([now, now])
            canvas.restore_region(background)
            for a in sorted(moving, key=lambda a: a.get_zorder()):
                fig.draw_artist(a)
            img = Image.frombuffer("RGBA", (w_px, h_px), canvas.buffer_rgba(),
                                   "raw", "RGBA", 0, 1).convert("RGB")
            draw = ImageDraw.Draw(img)
            draw.text(text_xy, f"t = {t:6.2f} s   x = {bx:5.2f} m", fill=(0, 0, 0), font=font)
            for v, (px, py) in zip(page_ticks, tick_px):   # the strip page's times
                draw.text((px, py + 3), f"{page + v:.0f} s", fill=(0, 0, 0), font=small, anchor="mt")
            for x, z, text in labels:  # the numbered ground marks in view
                if bx - half < x < bx + half:
                    px = ax_box.x0 + (x - bx + half) / (2 * half) * ax_box.width
                    py = h_px - (ax_box.y0 + (z - z_bot) / (z_top - z_bot) * ax_box.height)
                    if ax_box.x0 + 20 < px < ax_box.x1 - 20 and py < h_px - ax_box.y0 - 12:
                        draw.text((px, py), text, fill=(60, 60, 60), font=small, anchor="mt")
            if mp4 is not None:
                mp4.write(img.tobytes())
            if palette_img is not None:
                images.append(img.quantize(palette=palette_img, dither=Image.Dither.NONE))
            if progress is not None:
                progress(j + 1, len(ticks))
    finally:
        if mp4 is not None:
            mp4.close()
    if fmt == "gif":
        # optimize: each frame stores only the box that changed, the unchanged pixels in it
        # transparent (Pillow); duration in ms (GIF counts in 10 ms)
        images[0].save(out, save_all=True, append_images=images[1:], loop=0,
                       duration=int(round(1000 * frame_s)), optimize=True)
    return out


def video_frame_count(run: Any, fmt: str, fps: float | None = None,
                      max_frames: int | None = None) -> int:
    """How many frames make_animation draws for fmt (for a progress bar)."""
    s = load_run(run).series
    return len(_frame_ticks(s, fps or (GIF_FPS if fmt == "gif" else MP4_FPS), max_frames)[0])


def make_all(run: Any, video: Any = True, frames_window: tuple[float, float] | None = None,
             video_fmt: str | None = None, progress=None) -> list[Path]:
    """Every picture of a run into its run dir; returns the paths written.

    video: as the scenario key output.video: true or "gif" (walk.gif), "mp4" (walk.mp4, needs
    ffmpeg: imageio-ffmpeg), "both", false (no animation); video_fmt (older callers) sets the
    format of video = true. progress: None or a callable progress(done, total, what), called
    before each picture, after each animation frame and once at the end with done = total;
    done rises from 0, total is fixed for the call (units: about one animation frame's
    drawing time, a PNG counts PNG_COST), what names the file being drawn ("done" at the
    end). plots.tqdm_progress(bar) makes one that carries a tqdm bar (the run's) on to the
    end of the pictures."""
    run = load_run(run)
    fmts = video_formats(video_fmt if (video is True and video_fmt) else video)
    frames = {f: video_frame_count(run, f) for f in fmts}
    total = 3 * PNG_COST + sum(frames.values())
    done = 0

    def tell(what: str, at: int) -> None:
        if progress is not None:
            progress(at, total, what)

    w = frames_window or (None, None)
    out = []
    for name, draw in (("gait.png", lambda: plot_gait(run)),
                       ("positions.png", lambda: plot_positions(run)),
                       ("frames.png", lambda: plot_frames(run, t0=w[0], t1=w[1]))):
        tell(name, done)
        out.append(draw())
        done += PNG_COST
    for fmt in fmts:
        name, base = f"walk.{fmt}", done
        tell(name, base)
        out.append(make_animation(run, fmt=fmt, progress=lambda j, n, name=name, base=base:
                                  tell(name, base + j)))
        done += frames[fmt]
    tell("done", total)
    return out


PNG_COST = 40   # a PNG's drawing time in animation frames, for make_all's progress


def tqdm_progress(bar):
    """A progress callable for make_all that extends a tqdm bar: its total grows by the
    pictures' units once, its count follows them, its postfix names the file being drawn.

        bar = tqdm(total=n_ticks)           # the run's bar, updated by the loop
        ...
        plots.make_all(out_dir, video=sc.output.video, progress=plots.tqdm_progress(bar))
        bar.close()
    """
    base: dict[str, int] = {}

    def progress(done: int, total: int, what: str) -> None:
        if "n" not in base:
            base["n"] = bar.n
            bar.total = (bar.total or bar.n) + total
        bar.n = base["n"] + done
        bar.set_postfix_str(what, refresh=False)
        bar.refresh()

    return progress
