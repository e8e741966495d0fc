"""Gait measures of a run, from per-leg swing/contact series (trace.csv or can.log).

Definitions (see ../shared/reference/walknet-parameters.md, "Gait classes and coordination
measures", and docs/simulator.md section 9):
- A leg's return stroke (swing) is the firmware's swing flag. Lift-off = the first tick with
  swing = 1 after a tick with swing = 0; touchdown = the first tick with swing = 0 after swing = 1.
  Event times are the times of those ticks, so durations are whole numbers of ticks.
- steps_per_leg = number of lift-offs seen. swing_duration_s = mean(td - lo) over complete
  swings, stance_duration_s = mean(next lo - td) over complete stances, period_s = mean of
  lift-off to lift-off, duty_factor = 1 - swing/period.
- Phase of leg j relative to leg i: for every lift-off of j, (lo_j - lo_i[k]) / (lo_i[k+1] -
  lo_i[k]) in the cycle k of i that contains it; circular mean and vector strength R.
- gait_fractions: share of ticks whose set of swinging legs is a tripod group ({L1,R2,L3} or
  {R1,L2,R3}), a tetrapod pair (exactly 2 legs, opposite sides, different segments), a wave
  (exactly 1), all_down (0) or other.
- tripod_coordination_strength (Wosnitza et al. 2013): for every swing of a group's middle leg
  (R2 resp. L2) the nearest swing (by mid time) of the group's other two legs; the time all three
  swing together divided by the time from the first lift-off to the last touchdown; mean over
  all such group steps. 1 for a perfect tripod.
- coupling strength (Duerr 2005): P(receiver in swing at delay tau after a sender event) minus
  the receiver's overall swing fraction.
Units: s, m, m/s; phases in cycles (0..1).
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .recorder import LEGS

GAIT_CLASSES = ("tripod", "tetrapod", "wave", "all_down", "other")
TRIPOD_GROUPS = (("L1", "R2", "L3"), ("R1", "L2", "R3"))
# Middle leg of each group: its swings anchor the group's steps.
TRIPOD_ANCHOR = {("L1", "R2", "L3"): "R2", ("R1", "L2", "R3"): "L2"}
IPSI_PAIRS = (("L2", "L3"), ("L1", "L2"), ("R2", "R3"), ("R1", "R2"))  # (anterior, posterior)
CONTRA_PAIRS = (("R1", "L1"), ("R2", "L2"), ("R3", "L3"))              # (right, left)
# Rule 1 acts posterior -> anterior: (sender, receiver)
RULE1_PAIRS = (("L2", "L1"), ("L3", "L2"), ("R2", "R1"), ("R3", "R2"))
LEG_INDEX = {leg: i for i, leg in enumerate(LEGS)}
TIME_DECIMALS = 6  # rows of one tick share t_s to 1 us


def side(leg: str) -> str:
    return leg[0]


def segment(leg: str) -> int:
    return int(leg[1])


@dataclass
class GaitSeries:
    """Per-tick series of the six legs. Leg arrays have shape (6, n) in LEGS order."""

    t: np.ndarray
    swing: np.ndarray
    contact: np.ndarray | None = None
    foot_x: np.ndarray | None = None
    foot_z: np.ndarray | None = None
    pep: np.ndarray | None = None
    aep: np.ndarray | None = None
    body_x: np.ndarray | None = None
    body_z: np.ndarray | None = None
    pitch: np.ndarray | None = None
    q: np.ndarray | None = None          # (6, 3, n) measured joint angles, rad
    q_target: np.ndarray | None = None   # (6, 3, n)
    missing: dict = field(default_factory=dict)  # leg -> ticks filled from the previous tick

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def dt(self) -> float:
        if self.t.size < 2:
            return float("nan")
        return float(np.median(np.diff(self.t)))

    def window(self, t0: float | None = None, t1: float | None = None) -> "GaitSeries":
        """The ticks with t0 <= t <= t1 (either may be None)."""
        m = np.ones(self.n, dtype=bool)
        if t0 is not None:
            m &= self.t >= t0 - 1e-9
        if t1 is not None:
            m &= self.t <= t1 + 1e-9

        def cut(a):
            return None if a is None else a[..., m]

        return GaitSeries(t=self.t[m], swing=self.swing[:, m], contact=cut(self.contact),
                          foot_x=cut(self.foot_x), foot_z=cut(self.foot_z), pep=cut(self.pep),
                          aep=cut(self.aep), body_x=cut(self.body_x), body_z=cut(self.body_z),
                          pitch=cut(self.pitch), q=cut(self.q), q_target=cut(self.q_target),
                          missing=dict(self.missing))


# ---------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------

def load_trace(path: str | Path) -> dict[str, np.ndarray]:
    """trace.csv -> {column: array}; 'leg' is a str array, every other column float."""
    with open(path, newline="", encoding="ascii") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ValueError(f"{path}: empty trace")
    header, body = rows[0], rows[1:]
    out: dict[str, np.ndarray] = {}
    cols = list(zip(*body)) if body else [() for _ in header]
    for name, values in zip(header, cols):
        if name == "leg":
            out[name] = np.array(values, dtype=str)
        else:
            out[name] = np.array(values, dtype=float)
    return out


def _grid(times: np.ndarray, legs: np.ndarray):
    """Tick index and leg index of every row; ticks are the distinct times (rounded to 1 us)."""
    key = np.round(np.asarray(times, dtype=float), TIME_DECIMALS)
    tick_t, tick_idx = np.unique(key, return_inverse=True)
    leg_idx = np.array([LEG_INDEX.get(str(leg), -1) for leg in legs], dtype=int)
    return tick_t, tick_idx, leg_idx


def _ffill(a: np.ndarray) -> np.ndarray:
    """Forward-fill NaN along the last axis (a missing row repeats the previous tick)."""
    a = a.copy()
    flat = a.reshape(-1, a.shape[-1])
    for row in flat:
        bad = np.isnan(row)
        if bad.any():
            idx = np.where(~bad, np.arange(row.size), 0)
            np.maximum.accumulate(idx, out=idx)
            filled = row[idx]
            filled[np.cumsum(~bad) == 0] = np.nan  # nothing before the first value
            row[:] = filled
    return a


def leg_matrix(tick_idx, leg_idx, n, values) -> np.ndarray:
    """Scatter per-row values into a (6, n) array, NaN where a leg has no row in a tick."""
    m = np.full((len(LEGS), n), np.nan)
    ok = leg_idx >= 0
    m[leg_idx[ok], tick_idx[ok]] = np.asarray(values, dtype=float)[ok]
    return m


def series_from_columns(cols: Mapping[str, Any]) -> GaitSeries:
    """GaitSeries from trace columns (the dict of load_trace, or any mapping of arrays)."""
    t = np.asarray(cols["t_s"], dtype=float)
    tick_t, tick_idx, leg_idx = _grid(t, np.asarray(cols["leg"]))
    n = tick_t.size

    def mat(name):
        if name not in cols:
            return None
        return _ffill(leg_matrix(tick_idx, leg_idx, n, cols[name]))

    swing_raw = leg_matrix(tick_idx, leg_idx, n, cols["swing"])
    missing = {leg: int(np.isnan(swing_raw[i]).sum()) for i, leg in enumerate(LEGS)}
    swing = np.nan_to_num(_ffill(swing_raw)) > 0.5
    contact = mat("ground_contact")
    if contact is not None:
        contact = np.nan_to_num(contact) > 0.5

    def body(name):
        if name not in cols:
            return None
        return np.nanmean(mat(name), axis=0)  # the same value on every leg's row

    def joints(prefix, suffix):
        names = [f"{prefix}{j}{suffix}" for j in range(3)]
        if not all(nm in cols for nm in names):
            return None
        return np.stack([mat(nm) for nm in names], axis=1)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN ticks stay NaN
        bx, bz, bp = body("body_x_m"), body("body_z_m"), body("body_pitch_rad")
    return GaitSeries(t=tick_t, swing=swing, contact=contact, foot_x=mat("foot_x_m"),
                      foot_z=mat("foot_z_m"), pep=mat("pep_m"), aep=mat("aep_m"),
                      body_x=bx, body_z=bz, pitch=bp,
                      q=joints("q", "_rad"), q_target=joints("q", "_target_rad"), missing=missing)


def as_series(data: Any) -> GaitSeries:
    """Accept a GaitSeries, a path to trace.csv or a run dir, or a mapping of trace columns."""
    if isinstance(data, GaitSeries):
        return data
    if isinstance(data, (str, Path)):
        p = Path(data)
        if p.is_dir():
            p = p / "trace.csv"
        return series_from_columns(load_trace(p))
    if isinstance(data, Mapping):
        return series_from_columns(data)
    raise TypeError(f"cannot make gait series from {type(data).__name__}")


def series_from_swing(swing: np.ndarray, dt: float, t0: float = 0.0, **extra) -> GaitSeries:
    """A GaitSeries from a (6, n) swing matrix (synthetic data, tests)."""
    swing = np.asarray(swing).astype(bool)
    t = np.round(t0 + dt * np.arange(swing.shape[1]), TIME_DECIMALS)
    return GaitSeries(t=t, swing=swing, **extra)


# ---------------------------------------------------------------------------------------------
# Events and durations
# ---------------------------------------------------------------------------------------------

@dataclass
class LegEvents:
    lo: np.ndarray  # tick indices of lift-offs
    td: np.ndarray  # tick indices of touchdowns


def leg_events(flag: np.ndarray) -> LegEvents:
    d = np.diff(np.asarray(flag).astype(np.int8))
    return LegEvents(lo=np.nonzero(d == 1)[0] + 1, td=np.nonzero(d == -1)[0] + 1)


def complete_swings(ev: LegEvents) -> tuple[np.ndarray, np.ndarray]:
    """(lo, td) tick index pairs of swings whose start and end are both seen."""
    k = np.searchsorted(ev.td, ev.lo, side="right")
    ok = k < ev.td.size
    return ev.lo[ok], ev.td[k[ok]]


def complete_stances(ev: LegEvents) -> tuple[np.ndarray, np.ndarray]:
    """(td, next lo) tick index pairs of stances whose start and end are both seen."""
    k = np.searchsorted(ev.lo, ev.td, side="right")
    ok = k < ev.lo.size
    return ev.td[ok], ev.lo[k[ok]]


def _mean_or_none(x: np.ndarray) -> float | None:
    return float(np.mean(x)) if np.size(x) else None


def circular_mean(phases: Sequence[float]) -> tuple[float | None, float | None]:
    """(mean phase in [0, 1), vector strength R) of phases in cycles."""
    p = np.asarray(phases, dtype=float)
    if p.size == 0:
        return None, None
    z = np.mean(np.exp(2j * np.pi * p))
    mean = (math.atan2(z.imag, z.real) / (2 * math.pi)) % 1.0
    if abs(mean - 1.0) < 1e-12:
        mean = 0.0
    return float(mean), float(abs(z))


def relative_phases(t: np.ndarray, lo_ref: np.ndarray, lo_other: np.ndarray) -> np.ndarray:
    """Phase of every lift-off of `other` within the lift-off cycle of `ref` containing it."""
    tr, to = t[lo_ref], t[lo_other]
    k = np.searchsorted(tr, to, side="right") - 1
    ok = (k >= 0) & (k + 1 < tr.size)
    k = k[ok]
    return (to[ok] - tr[k]) / (tr[k + 1] - tr[k])


def _phase_entry(t, events, a: str, b: str) -> dict:
    """Phase of leg a relative to leg b."""
    ph = relative_phases(t, events[b].lo, events[a].lo)
    mean, r = circular_mean(ph)
    return {"phase": mean, "vector_strength": r, "n": int(ph.size)}


# ---------------------------------------------------------------------------------------------
# Frame-wise gait class
# ---------------------------------------------------------------------------------------------

def _class_of_set(legs: frozenset) -> str:
    k = len(legs)
    if k == 0:
        return "all_down"
    if k == 1:
        return "wave"
    if k == 2:
        a, b = sorted(legs)
        if side(a) != side(b) and segment(a) != segment(b):
            return "tetrapod"
        return "other"
    if k == 3 and any(legs == frozenset(g) for g in TRIPOD_GROUPS):
        return "tripod"
    return "other"


# class index of each of the 64 swing patterns (bit i = LEGS[i] in swing)
_CLASS_TABLE = np.array([
    GAIT_CLASSES.index(_class_of_set(frozenset(LEGS[i] for i in range(6) if code >> i & 1)))
    for code in range(64)], dtype=np.int8)


def gait_class_per_tick(swing: np.ndarray) -> np.ndarray:
    """Index into GAIT_CLASSES for every tick of a (6, n) swing matrix."""
    code = np.zeros(swing.shape[1], dtype=np.int64)
    for i in range(6):
        code |= swing[i].astype(np.int64) << i
    return _CLASS_TABLE[code]


def gait_fractions(swing: np.ndarray) -> dict[str, float]:
    cls = gait_class_per_tick(swing)
    n = max(cls.size, 1)
    counts = np.bincount(cls, minlength=len(GAIT_CLASSES))
    return {name: float(counts[i]) / n for i, name in enumerate(GAIT_CLASSES)}


# ---------------------------------------------------------------------------------------------
# Coordination measures
# ---------------------------------------------------------------------------------------------

def tripod_steps(t: np.ndarray, events: Mapping[str, LegEvents],
                 group: Sequence[str]) -> list[float]:
    """Tripod coordination strength of every step of one group (see module docstring)."""
    anchor = TRIPOD_ANCHOR[tuple(group)]
    others = [g for g in group if g != anchor]
    a_lo, a_td = complete_swings(events[anchor])
    lo_anchor_t = t[events[anchor].lo]
    half_period = 0.5 * float(np.median(np.diff(lo_anchor_t))) if lo_anchor_t.size >= 2 else math.inf
    sw = {g: complete_swings(events[g]) for g in others}
    out = []
    for lo, td in zip(a_lo, a_td):
        mid = 0.5 * (t[lo] + t[td])
        los, tds = [t[lo]], [t[td]]
        for g in others:
            glo, gtd = sw[g]
            if glo.size == 0:
                break
            gmid = 0.5 * (t[glo] + t[gtd])
            j = int(np.argmin(np.abs(gmid - mid)))
            if abs(gmid[j] - mid) > half_period:
                break
            los.append(t[glo[j]])
            tds.append(t[gtd[j]])
        else:
            span = max(tds) - min(los)
            overlap = max(0.0, min(tds) - max(los))
            out.append(overlap / span if span > 0 else 0.0)
    return out


def coupling_strength(series: GaitSeries, sender: str, receiver: str,
                      delays_s: Sequence[float], event: str = "liftoff") -> np.ndarray:
    """Duerr (2005): P(receiver swings at event + tau) - P(receiver swings), per delay tau."""
    ev = leg_events(series.swing[LEG_INDEX[sender]])
    idx = ev.lo if event == "liftoff" else ev.td
    rx = series.swing[LEG_INDEX[receiver]]
    base = float(rx.mean()) if rx.size else float("nan")
    dt = series.dt
    out = []
    for tau in delays_s:
        k = idx + int(round(tau / dt))
        k = k[(k >= 0) & (k < rx.size)]
        out.append(float(rx[k].mean()) - base if k.size else float("nan"))
    return np.array(out)


def rule1_coupling(series: GaitSeries) -> dict[str, float | None]:
    """P(receiver swings | sender swings) - P(receiver swings) for the rule-1 pairs.

    Rule 1 inhibits the anterior leg's lift-off while its posterior neighbour swings, so a
    working rule 1 shows as a value near -P(receiver swings)."""
    out = {}
    for s, r in RULE1_PAIRS:
        sx, rx = series.swing[LEG_INDEX[s]], series.swing[LEG_INDEX[r]]
        out[f"{s}->{r}"] = (float(rx[sx].mean() - rx.mean()) if sx.any() else None)
    return out


def stance_foot_speed(series: GaitSeries) -> float | None:
    """Mean backward speed of the feet relative to the body over ticks in stance with contact
    (the firmware's foot point, the tibia tip), the one speed that can be had from can.log
    alone. It is not the body speed: in the plant the foot is a circle that rolls as the tibia
    turns in stance, so its centre moves by radius x tibia rate less than the body (about 9 %
    at robot scale) even without slip."""
    if series.foot_x is None or series.n < 2:
        return None
    stance = ~series.swing
    if series.contact is not None:
        stance = stance & series.contact
    both = stance[:, 1:] & stance[:, :-1]
    dx = np.diff(series.foot_x, axis=1)
    dt = np.diff(series.t)
    v = -dx / dt
    sel = both & np.isfinite(v)
    return float(v[sel].mean()) if sel.any() else None


# ---------------------------------------------------------------------------------------------
# All metrics
# ---------------------------------------------------------------------------------------------

def metrics_from_series(series: GaitSeries) -> dict[str, Any]:
    t = series.t
    events = {leg: leg_events(series.swing[i]) for i, leg in enumerate(LEGS)}
    m: dict[str, Any] = {"ticks": series.n,
                         "t_span_s": float(t[-1] - t[0]) if series.n else 0.0,
                         "control_period_s": series.dt if series.n > 1 else None}
    steps, sw_d, st_d, per, duty = {}, {}, {}, {}, {}
    for leg in LEGS:
        ev = events[leg]
        steps[leg] = int(ev.lo.size)
        lo, td = complete_swings(ev)
        sw_d[leg] = _mean_or_none(t[td] - t[lo])
        s0, s1 = complete_stances(ev)
        st_d[leg] = _mean_or_none(t[s1] - t[s0])
        per[leg] = _mean_or_none(np.diff(t[ev.lo]))
        duty[leg] = (1.0 - sw_d[leg] / per[leg]) if (sw_d[leg] is not None and per[leg]) else None
    m["steps_per_leg"] = steps
    m["swing_duration_s"] = sw_d
    m["stance_duration_s"] = st_d
    m["period_s"] = per
    m["duty_factor"] = duty
    for name, d in (("swing_duration_s", sw_d), ("stance_duration_s", st_d),
                    ("period_s", per), ("duty_factor", duty)):
        vals = [v for v in d.values() if v is not None]
        m[f"mean_{name}"] = float(np.mean(vals)) if vals else None

    m["phase_vs_L1"] = {leg: _phase_entry(t, events, leg, "L1") for leg in LEGS}
    m["phase_ipsilateral"] = {f"{a}/{b}": _phase_entry(t, events, a, b) for a, b in IPSI_PAIRS}
    m["phase_contralateral"] = {f"{a}/{b}": _phase_entry(t, events, a, b) for a, b in CONTRA_PAIRS}
    m["gait_fractions"] = gait_fractions(series.swing)

    by_group, all_steps = {}, []
    for g in TRIPOD_GROUPS:
        s = tripod_steps(t, events, g)
        by_group["-".join(g)] = _mean_or_none(np.array(s))
        all_steps += s
    m["tripod_coordination_strength"] = _mean_or_none(np.array(all_steps))
    m["tripod_coordination_strength_by_group"] = by_group
    m["tripod_group_steps"] = len(all_steps)
    m["rule1_coupling"] = rule1_coupling(series)
    m["swing_fraction"] = {leg: float(series.swing[i].mean()) if series.n else None
                           for i, leg in enumerate(LEGS)}
    m["stance_foot_speed_mps"] = stance_foot_speed(series)

    if series.body_x is not None and series.n >= 2 and np.isfinite(series.body_x[[0, -1]]).all():
        dist = float(series.body_x[-1] - series.body_x[0])
        m["body_distance_m"] = dist
        m["mean_body_speed_mps"] = dist / m["t_span_s"] if m["t_span_s"] > 0 else None
    return m


def metrics_from_trace(data: Any, skip_s: float = 0.0) -> dict[str, Any]:
    """All gait metrics of a trace (GaitSeries, path, run dir, or mapping of columns).

    skip_s drops the first seconds (the start-up transient) before measuring."""
    s = as_series(data)
    if skip_s > 0 and s.n:
        s = s.window(float(s.t[0]) + skip_s, None)
    return metrics_from_series(s)
