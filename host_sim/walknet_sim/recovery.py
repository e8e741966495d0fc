"""Is the walk coordinated, since when, and how fast does it come back? (issue 10 measures)

The paper claims that "the normal coordination is regained immediately at the end of the
perturbation" (Fig 7a) and "after a very few steps" from a same-x start (Fig 7b). These are
the measures with which the experiments test that; they are defined here once and written
to summary.json by every run.

Definitions (docs/experiments.md repeats them):
- Neighbours: ipsilateral adjacent legs (L1-L2, L2-L3, R1-R2, R2-R3) and the contralateral
  legs of a segment (L1-R1, L2-R2, L3-R3). In every regular insect gait (wave, tetrapod,
  tripod) neighbours do not swing together: that is what rules 1-3 are for.
- A neighbour overlap is a stretch in which both legs of a neighbour pair swing for longer
  than OVERLAP_TOLERANCE_S (one touchdown and the next lift-off may share a tick or two).
- The walk is regular from `regular_from_s`: the end of the last neighbour overlap of the run
  (the start of the run if there is none), provided at least MARGIN_STEPS steps of every leg
  follow; otherwise it never became regular in the run (None).
- steps_to_regular: the most lift-offs that any one leg made before regular_from_s. "Regular
  within 5 steps" means steps_to_regular <= 5.
- A hanging leg: a return stroke with ground contact (the foot is down but the leg still
  swings). hanging_swing_s is the longest such stretch of any leg.
- Recovery from a perturbation (a held leg, Fig 7a): the reference is the held leg's
  contralateral phase (phase of its lift-offs in its contralateral neighbour's cycle) in the
  steady walk, its circular mean over the run's last third (after the release; at least 2
  steps, else over its last PRE_STEPS (4) steps before the hold). Not the phase just before
  the hold: at slow speed a walk from a random start is still drifting towards its steady
  phase seconds later, and that drift is not the hold's doing. The phase before the hold is
  reported beside it (pre_hold_phase). Coordination is back at
  the first lift-off of the held leg after the release from which every later step has that
  phase within PHASE_TOLERANCE cycles and no neighbour overlap starts (at least 2 such steps
  seen). recovery_steps counts the held leg's lift-offs after the release up to and including
  that one (1: its first step after the release is already coordinated), None if it is
  never back within the run.
Units: s, cycles.
"""
from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np

from .analysis import GaitSeries, circular_mean, leg_events, relative_phases
from .recorder import LEGS

OVERLAP_TOLERANCE_S = 0.03
PHASE_TOLERANCE = 0.1
MARGIN_STEPS = 3
PRE_STEPS = 4
NEIGHBOUR_PAIRS = (("L1", "L2"), ("L2", "L3"), ("R1", "R2"), ("R2", "R3"),
                   ("L1", "R1"), ("L2", "R2"), ("L3", "R3"))
IDX = {leg: i for i, leg in enumerate(LEGS)}


def contralateral(leg: str) -> str:
    return ("R" if leg[0] == "L" else "L") + leg[1]


def neighbour_overlaps(series: GaitSeries) -> list[tuple[float, float, str]]:
    """(start s, end s, "A-B") of every neighbour overlap longer than the tolerance."""
    out = []
    dt = series.dt if series.n > 1 else 0.01
    for a, b in NEIGHBOUR_PAIRS:
        both = series.swing[IDX[a]] & series.swing[IDX[b]]
        if not both.any():
            continue
        d = np.diff(np.concatenate(([0], both.astype(np.int8), [0])))
        starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
        for s, e in zip(starts, ends):
            if (e - s) * dt > OVERLAP_TOLERANCE_S + 1e-9:
                t_end = series.t[e] if e < series.n else series.t[-1] + dt
                out.append((float(series.t[s]), float(t_end), f"{a}-{b}"))
    return sorted(out)


def regularity(series: GaitSeries) -> dict[str, Any]:
    """regular_from_s, steps_to_regular, neighbour_overlap_s (see the module docstring)."""
    ov = neighbour_overlaps(series)
    t0 = float(series.t[0]) if series.n else 0.0
    start = max((e for _, e, _ in ov), default=t0)
    lo_times = {leg: series.t[leg_events(series.swing[i]).lo] for i, leg in enumerate(LEGS)}
    after = min(int(np.sum(lo_times[leg] >= start)) for leg in LEGS)
    before = max(int(np.sum(lo_times[leg] < start)) for leg in LEGS)
    ok = after >= MARGIN_STEPS
    return {"regular_from_s": start if ok else None,
            "steps_to_regular": before if ok else None,
            "neighbour_overlap_s": float(sum(e - s for s, e, _ in ov)),
            "neighbour_overlaps": len(ov)}


def hanging_swing_s(series: GaitSeries) -> Optional[float]:
    """Longest stretch of any leg in its return stroke with ground contact, s."""
    if series.contact is None or series.n < 2:
        return None
    dt = series.dt
    longest = 0
    for i in range(6):
        hang = series.swing[i] & series.contact[i]
        if hang.any():
            d = np.diff(np.concatenate(([0], hang.astype(np.int8), [0])))
            runs = np.nonzero(d == -1)[0] - np.nonzero(d == 1)[0]
            longest = max(longest, int(runs.max()))
    return round(longest * dt, 6)


def _circ_dist(a: np.ndarray, b: float) -> np.ndarray:
    d = np.abs((a - b) % 1.0)
    return np.minimum(d, 1.0 - d)


def recovery_steps(series: GaitSeries, leg: str, t_hold: float, t_release: float) -> dict[str, Any]:
    """Steps of the held leg until its coordination is back (module docstring)."""
    t = series.t
    lo_leg = leg_events(series.swing[IDX[leg]]).lo
    lo_con = leg_events(series.swing[IDX[contralateral(leg)]]).lo
    phases = relative_phases(t, lo_con, lo_leg)  # one per lift-off of `leg` inside a cycle of the other
    # the lift-off time of each phase value (relative_phases keeps those inside a full cycle)
    tr, to = t[lo_con], t[lo_leg]
    k = np.searchsorted(tr, to, side="right") - 1
    inside = (k >= 0) & (k + 1 < tr.size)
    times = to[inside]
    pre = phases[times < t_hold][-PRE_STEPS:]  # the walk just before the hold
    late = phases[times >= max(t_release, t[0] + (t[-1] - t[0]) * 2 / 3)]
    pre_phase, _ = circular_mean(pre)
    if late.size >= 2:
        ref, _ = circular_mean(late)
        source = "last third of the run"
    else:
        ref, source = pre_phase, "before the hold"
    out: dict[str, Any] = {"leg": leg, "reference_phase": ref, "reference": source,
                           "pre_hold_phase": pre_phase, "recovery_steps": None}
    if ref is None:
        return out
    ov_starts = np.array([s for s, _, _ in neighbour_overlaps(series) if s >= t_release])
    post = times >= t_release
    p_times, p_ph = times[post], phases[post]
    good = _circ_dist(p_ph, ref) <= PHASE_TOLERANCE
    for j in range(p_times.size):
        if good[j:].all() and not (ov_starts >= p_times[j]).any() and p_times.size - j >= 2:
            # lift-offs of the held leg from the release up to this one (inside-cycle or not)
            out["recovery_steps"] = int(np.sum((to >= t_release) & (to <= p_times[j])))
            break
    return out


def recovery_of_perturbations(series: GaitSeries, perturbations: Sequence[Any]) -> list[dict[str, Any]]:
    return [dict(recovery_steps(series, p.leg, p.t_s, p.t_s + p.duration_s), t_s=p.t_s,
                 duration_s=p.duration_s) for p in perturbations]


def summary_measures(series: GaitSeries, perturbations: Sequence[Any] = ()) -> dict[str, Any]:
    """What simulation.py writes into summary.json."""
    m = regularity(series)
    m["hanging_swing_s"] = hanging_swing_s(series)
    rec = recovery_of_perturbations(series, perturbations)
    m["recovery"] = rec
    steps = [r["recovery_steps"] for r in rec]
    m["max_recovery_steps"] = (None if not steps or any(s is None for s in steps) else max(steps))
    return m
