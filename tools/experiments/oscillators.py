#!/usr/bin/env python3
"""Experiment 1: the paper's state-net analysis (section 2, Figs 2, 3a, Table 1, the noise test).

    .venv/bin/python tools/experiments/oscillators.py [--out out/experiments/oscillators] [--quick]
    .venv/bin/python tools/experiments/oscillators.py --factorial [--out DIR]   # minutes of CPU

Writes DIR/results.json, DIR/table.md, DIR/training.png and DIR/noise.png (docs/experiments.md
section 1 shows them); --factorial instead runs every combination of the noise-test readings
into DIR/factorial.{json,md}.

Part 1, training. The Delta rule of tools/train_state_net.py (walknet_sim.reference.state_net
.train: per-pattern updates, learning rate 0.1, start weights uniform in [-1, 1]) on the paper's
four patterns, for several start-weight seeds: the excitatory net (0/1 coding, Fig 3a; paper:
summed squared error < 0.01 after 180 epochs) and the mixed net (+-0.5 coding, Table 1; paper:
the error "could not be made smaller than 4.2"), plus the readings of the training that the
paper leaves open (batch instead of per-pattern updates, the sensory units trained too, the
start-weight range), and Table 1's printed weights against the learned ones.

Part 2, the noise test. The paper adds noise "of increasing amplitude range ... to all four
feedback lines" and reports the amplitude at which the oscillation vanishes: inhibitory (Fig 2)
+-0.25, mixed (Table 1) +-0.50, excitatory (Fig 3a) +-0.76. The paper does not say which noise,
which activation function, how the sensory units are gated, what the leg model is nor how it
judged "vanished"; this script runs the net with the integrator leg of Fig 2a (position +=
RS - PS per iteration, PEP reached at 0, AEP at the stroke length) for each of those readings,
vectorised over amplitudes and runs in numpy, and reports for each reading the amplitude at which
at least half of a group of runs is disrupted, over several groups of seeds (mean, spread).
The baseline reading is that of `tools/train_state_net.py --noise` (linear units clipped to the
coding range, uniform noise, sensors = the leg's thresholds, 10-iteration stroke, disrupted = no
complete step for 4 noise-free periods).

The nets are the ones the firmware holds (firmware/core/state_net.c, as floats), the printed
Table 1 where asked. Pure numpy, seeded: the same command gives the same numbers.
"""
from __future__ import annotations

import argparse
import json
import random
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host_sim"))

from walknet_sim.reference import state_net as sn  # noqa: E402

NAME = "oscillators"
KINDS = ("inhibitory", "mixed", "excitatory")          # the paper's order, most sensitive first
PAPER_NOISE = {"inhibitory": 0.25, "mixed": 0.50, "excitatory": 0.76}
PAPER_EPOCHS_EXC = 180      # "smaller than 0.01 after 180 epochs"
PAPER_MIXED_ERROR = 4.2     # "could not be made smaller than 4.2"
# Table 1 (rows there are senders, columns receivers), as w[receiver][sender] RS PS PEP AEP.
TABLE1 = [[0.5, -1.5, 0.5, -0.5], [-1.5, 0.5, -0.5, 0.5], [0, 0, 0, 0], [0, 0, 0, 0]]
# Fig 3a as the text describes it.
FIG3A = [[1, 0, 1, -1], [0, 1, -1, 1], [0, 0, 0, 0], [0, 0, 0, 0]]
RS, PS, PEP, AEP = sn.RS, sn.PS, sn.PEP, sn.AEP


# --------------------------------------------------------------------------- training

def patterns(coding):
    """Input and target matrices (4 patterns x 4 units, unit order RS PS PEP AEP) in a coding."""
    x = np.array([sn.code(p, coding) for p, _ in sn.PATTERNS], dtype=float)
    t = np.array([sn.code(q, coding) for _, q in sn.PATTERNS], dtype=float)
    return x, t


def train_batch(coding, seed, epochs, lr=sn.LEARNING_RATE, train_sensory=False, start_range=1.0):
    """Batch Delta rule (one update per epoch from the summed gradient), the reading of
    "Delta rule" that is not per-pattern. Same start weights as sn.train for a seed."""
    rng = random.Random(seed)
    units = [RS, PS, PEP, AEP] if train_sensory else [RS, PS]
    w = np.zeros((4, 4))
    for i in units:
        for j in range(4):
            w[i, j] = rng.uniform(-start_range, start_range)
    x, t = patterns(coding)
    hist = []
    for _ in range(epochs):
        y = x @ w.T
        e = (t - y)[:, units]
        hist.append(float((e ** 2).sum()))
        w[units] += lr * e.T @ x
    return np.array(hist), w


def epochs_to(hist, goal=sn.ERROR_GOAL):
    below = np.nonzero(np.asarray(hist) < goal)[0]
    return int(below[0]) + 1 if below.size else None


def pattern_sse(w, coding, units=(RS, PS)):
    x, t = patterns(coding)
    y = x @ np.asarray(w, dtype=float).T
    return float(((t - y)[:, list(units)] ** 2).sum())


def training_part(seeds, epochs):
    """Training curves for the excitatory and the mixed net, and the readings of the rule."""
    out = {"seeds": list(seeds), "epochs": epochs, "curves": {}, "readings": []}
    for kind in ("excitatory", "mixed"):
        coding = sn.CODING[kind]
        hs = np.array([sn.train(coding, seed=s, epochs=epochs).history for s in seeds])
        out["curves"][kind] = {"median": np.median(hs, 0).tolist(), "min": hs.min(0).tolist(),
                               "max": hs.max(0).tolist()}
    readings = [  # (label, mode, train_sensory, start_range, learning rate)
        ("per-pattern, motor units (ours, the firmware's)", "per-pattern", False, 1.0, sn.LEARNING_RATE),
        ("per-pattern, start weights in [-0.1, 0.1]", "per-pattern", False, 0.1, sn.LEARNING_RATE),
        ("per-pattern, start weights in [-3, 3]", "per-pattern", False, 3.0, sn.LEARNING_RATE),
        ("per-pattern, sensory units trained too", "per-pattern", True, 1.0, sn.LEARNING_RATE),
        ("batch, motor units", "batch", False, 1.0, sn.LEARNING_RATE),
        ("batch, sensory units trained too", "batch", True, 1.0, sn.LEARNING_RATE),
        ("per-pattern, learning rate 0.04 (not the paper's 0.1)", "per-pattern", False, 1.0, 0.04),
    ]
    for label, mode, sens, rng_, lr in readings:
        row = {"reading": label}
        for kind in ("excitatory", "mixed"):
            coding = sn.CODING[kind]
            goals, finals, plateaus = [], [], []
            for s in seeds:
                if mode == "batch":
                    h, _ = train_batch(coding, s, epochs, lr=lr, train_sensory=sens, start_range=rng_)
                else:
                    h = sn.train(coding, seed=s, epochs=epochs, lr=lr, train_sensory=sens,
                                 start_range=rng_).history
                goals.append(epochs_to(h))
                finals.append(float(h[-1]))
            reached = [g for g in goals if g is not None]
            row[kind] = {
                "epochs_to_goal_median": float(np.median(reached)) if reached else None,
                "epochs_to_goal_min": min(reached) if reached else None,
                "epochs_to_goal_max": max(reached) if reached else None,
                "share_reaching_goal": len(reached) / len(goals),
                "final_error_median": float(np.median(finals)),
            }
            if mode == "batch" and sens and kind == "mixed":
                out["curves"]["mixed_sensory_batch"] = train_batch(coding, seeds[0], epochs, train_sensory=True)[0].tolist()
            if mode != "batch" and sens and kind == "mixed":
                out["curves"]["mixed_sensory"] = sn.train(coding, seed=seeds[0], epochs=epochs,
                                                          train_sensory=True).history
        out["readings"].append(row)
    # Table 1 against the learned mixed weights (the learned RS/PS rows of the firmware).
    wm, _ = sn.trained_weights("mixed")
    we, _ = sn.trained_weights("excitatory")
    free = []
    for s in seeds:  # the direction the patterns never excite: w_self + w_cross of RS
        w = sn.train(sn.CODING["mixed"], seed=s, epochs=epochs).weights
        free.append(w[RS][RS] + w[RS][PS])
    out["weights"] = {
        "table1": TABLE1[:2], "mixed_learned": [r[:] for r in wm[:2]],
        "fig3a": FIG3A[:2], "excitatory_learned": [r[:] for r in we[:2]],
        "table1_sse_motor": pattern_sse(TABLE1, sn.CODING["mixed"]),
        "table1_sse_all_units": pattern_sse(TABLE1, sn.CODING["mixed"], (RS, PS, PEP, AEP)),
        "fig3a_sse_motor": pattern_sse(FIG3A, sn.CODING["excitatory"]),
        "mixed_learned_sse_motor": pattern_sse(wm, sn.CODING["mixed"]),
        "mixed_free_direction_rs": {"min": min(free), "max": max(free)},
    }
    return out


# --------------------------------------------------------------------------- noise test

@dataclass(frozen=True)
class Reading:
    """One reading of the paper's noise test. Every field is one axis of the variants table."""
    act: str = "clip"            # see ACTS
    noise: str = "uniform"       # see NOISES
    sensors: str = "leg"         # leg: PEP/AEP = the leg's thresholds this iteration | fed: fed-back outputs (one iteration late)
    stroke: float = 10.0         # stroke length in iterations of the integrator leg (Fig 2a)
    leg_stops: bool = False      # the leg stops at PEP/AEP (position clipped) instead of moving on
    criterion: str = "stall"     # see CRITERIA
    ticks: int = 1000            # iterations per run
    coding: str = "native"       # native | recoded (0/1 nets run in +-0.5, the mixed net in 0/1: an affine change)
    table1: bool = False         # the mixed net with Table 1's printed weights instead of ours
    mixed_seed: int = sn.SEED    # start-weight seed of the mixed net's training (its free direction)

    def label(self, base: "Reading") -> str:
        diff = [f"{k}={getattr(self, k)}" for k in self.__dataclass_fields__
                if getattr(self, k) != getattr(base, k)]
        return ", ".join(diff) if diff else "baseline (= train_state_net.py --noise)"


ACTS = {
    "linear": "linear, unbounded (as trained)",
    "clip": "linear, clipped to the coding range (firmware, today's tool)",
    "rect": "linear, rectified at the code's off value (no upper bound)",
    "threshold": "threshold at the code's midpoint (on or off only)",
}
NOISES = {
    "uniform": "uniform in [-a, a], independent on each of the four feedback lines",
    "gauss": "Gaussian with sd a, independent on each of the four feedback lines",
    "common": "one uniform value in [-a, a] added to all four lines alike",
    "motorlines": "uniform in [-a, a] on the RS and PS feedback lines only",
    "unit": "uniform in [-a, a] added to each motor unit's net input (one value per receiving unit)",
}
CRITERIA = {
    "stall": "no complete PEP->AEP step for 4 noise-free step periods",
    "stuck": "the state (RS > PS) unchanged for 2 noise-free step periods",
    "period": "the mean step period more than 25 % away from the noise-free one",
    "sequence": "a wrong transition: a switch without its sensor, or a sensor on for 3 iterations without a switch",
}


def net(kind, r: "Reading"):
    """Weights w[receiver][sender], bias and coding (off, on) of a net in a reading."""
    off, on = sn.CODING[kind]
    if kind == "mixed" and r.table1:
        w, b = np.array(TABLE1, float), np.zeros(4)
    else:
        w, b = sn.firmware_weights_float(kind, r.mixed_seed if kind == "mixed" else sn.SEED)
        w, b = np.array(w, float), np.array(b, float)
    if r.coding == "recoded":
        # Every unit's value shifted by c: x_new = x_old + c, so s_new = W x_new + (b - c W 1 + c).
        c = -0.5 if off == 0.0 else 0.5
        b = b.copy()
        for i in (RS, PS):
            b[i] = b[i] - c * w[i].sum() + c
        off, on = off + c, on + c
    return w, b, (off, on)


def simulate(nets, r: Reading, amps, runs, seed):
    """Run `runs` noisy oscillators of every net at every amplitude at once (arrays
    nets x amps x runs). nets: list of (w, b, (off, on)) as net() gives. Returns per-run
    arrays: completed steps, longest gap between steps, longest time without a state
    change, whether a wrong transition happened."""
    n = len(nets)
    col = lambda v: np.asarray(v, float).reshape(n, 1, 1)  # noqa: E731
    w_rs = [col([nt[0][RS, j] for nt in nets]) for j in range(4)]
    w_ps = [col([nt[0][PS, j] for nt in nets]) for j in range(4)]
    b_rs, b_ps = col([nt[1][RS] for nt in nets]), col([nt[1][PS] for nt in nets])
    off, on = col([nt[2][0] for nt in nets]), col([nt[2][1] for nt in nets])
    mid, span = 0.5 * (off + on), on - off
    amps = np.asarray(amps, float)[None, :, None]
    shape = (n, amps.shape[1], runs)
    rng = np.random.default_rng(seed)
    rs, ps = off + np.zeros(shape), on + np.zeros(shape)   # power stroke at the AEP, as sn.run_oscillator
    pos = np.full(shape, r.stroke)
    eps = 1e-9
    last = np.zeros(shape, np.int8)                 # 0 none, 1 PEP seen, 2 AEP after PEP
    steps = np.zeros(shape, int)
    last_step = np.zeros(shape, int)
    max_gap = np.zeros(shape, int)
    cls = np.zeros(shape, bool)                     # in return stroke
    last_change = np.zeros(shape, int)
    max_still = np.zeros(shape, int)
    wrong = np.zeros(shape, bool)
    pep_hist = [np.zeros(shape, bool)] * 3          # the leg's sensors in the last 3 iterations
    aep_hist = [np.zeros(shape, bool)] * 3
    pep_in_ps = np.zeros(shape, int)
    aep_in_rs = np.zeros(shape, int)
    fed_pep = np.zeros(shape, bool)
    fed_aep = np.zeros(shape, bool)

    def f(s):
        if r.act == "clip":
            return np.minimum(np.maximum(s, off), on)
        if r.act == "threshold":
            return np.where(s > mid, on, off)
        if r.act == "rect":
            return np.minimum(np.maximum(s, off), 1e6)
        return np.clip(s, -1e6, 1e6)                # linear (bounded only against overflow)

    for t in range(r.ticks):
        pep, aep = pos <= eps, pos >= r.stroke - eps
        if r.sensors == "fed":
            sp, sa = fed_pep, fed_aep
            fed_pep, fed_aep = pep, aep
        else:
            sp, sa = pep, aep
        x = [rs, ps, np.where(sp, on, off), np.where(sa, on, off)]
        if r.noise in ("uniform", "gauss", "motorlines"):
            lines = 2 if r.noise == "motorlines" else 4
            z = rng.standard_normal((lines,) + shape) if r.noise == "gauss" else rng.uniform(-1.0, 1.0, (lines,) + shape)
            x = [x[j] + z[j] * amps if j < lines else x[j] for j in range(4)]
        elif r.noise == "common":
            z = rng.uniform(-1.0, 1.0, shape) * amps
            x = [xj + z for xj in x]
        s_rs = b_rs + w_rs[0] * x[0] + w_rs[1] * x[1] + w_rs[2] * x[2] + w_rs[3] * x[3]
        s_ps = b_ps + w_ps[0] * x[0] + w_ps[1] * x[1] + w_ps[2] * x[2] + w_ps[3] * x[3]
        if r.noise == "unit":
            z = rng.uniform(-1.0, 1.0, (2,) + shape) * amps
            s_rs, s_ps = s_rs + z[0], s_ps + z[1]
        rs, ps = f(s_rs), f(s_ps)
        pos = pos + (rs - ps) / span
        if r.leg_stops:
            pos = np.clip(pos, 0.0, r.stroke)
        # bookkeeping of the criteria
        pep_hist = pep_hist[1:] + [pep]
        aep_hist = aep_hist[1:] + [aep]
        new_cls = rs > ps
        changed = new_cls != cls
        if changed.any():
            to_rs, to_ps = changed & new_cls, changed & cls
            wrong |= to_rs & ~(pep_hist[0] | pep_hist[1] | pep_hist[2])
            wrong |= to_ps & ~(aep_hist[0] | aep_hist[1] | aep_hist[2])
            max_still = np.where(changed, np.maximum(max_still, t - last_change), max_still)
            last_change = np.where(changed, t, last_change)
        pep_in_ps = np.where(pep & ~new_cls, pep_in_ps + 1, 0)
        aep_in_rs = np.where(aep & new_cls, aep_in_rs + 1, 0)
        wrong |= (pep_in_ps >= 3) | (aep_in_rs >= 3)
        cls = new_cls
        p_now, a_now = pos <= eps, pos >= r.stroke - eps
        done = a_now & (last == 1)
        last = np.where(p_now & (last != 1), 1, np.where(done, 2, last)).astype(np.int8)
        if done.any():
            max_gap = np.where(done, np.maximum(max_gap, t - last_step), max_gap)
            last_step = np.where(done, t, last_step)
            steps += done
    max_gap = np.maximum(max_gap, r.ticks - last_step)
    max_still = np.maximum(max_still, r.ticks - last_change)
    return {"steps": steps, "max_gap": max_gap, "max_still": max_still, "wrong": wrong}


def disrupted(sim, criterion, period, clean_steps):
    if criterion == "stall":
        return sim["max_gap"] > 4 * period
    if criterion == "stuck":
        return sim["max_still"] > 2 * period
    if criterion == "period":
        return np.abs(sim["steps"] / max(clean_steps, 1) - 1.0) > 0.25
    if criterion == "sequence":
        return sim["wrong"]
    raise ValueError(criterion)


def noise_tests(kinds, r: Reading, amps, groups, runs, seed=0, readings=None, criteria=None):
    """The noise test of several nets at once (kinds; readings, if given, one per kind,
    e.g. the mixed net of several training seeds). For each: the amplitude at which at
    least half of a group's runs are disrupted, per group of seeds. amps[0] must be 0
    (the noise-free run gives the period). With criteria (a list), one simulation serves
    them all and the result is {criterion: [result per kind]}."""
    assert amps[0] == 0.0
    readings = readings or [r] * len(kinds)
    sims = simulate([net(k, rr) for k, rr in zip(kinds, readings)], r, amps, groups * runs, seed)
    by = {}
    for crit in (criteria or [r.criterion]):
        out = []
        for i in range(len(kinds)):
            sim = {k: v[i] for k, v in sims.items()}
            clean_steps = int(sim["steps"][0, 0])
            if clean_steps < 3:
                out.append({"oscillates": False, "thresholds": [None] * groups, "share": None, "period": None,
                            "summary": summary([None] * groups)})
                continue
            period = r.ticks / clean_steps
            bad = disrupted(sim, crit, period, clean_steps)             # amps x runs
            share = bad.reshape(len(amps), groups, runs).mean(2)        # amps x groups
            th = []
            for g in range(groups):
                hit = np.nonzero(share[:, g] >= 0.5)[0]
                th.append(float(amps[hit[0]]) if hit.size else None)
            out.append({"oscillates": True, "thresholds": th, "share": bad.mean(1).tolist(), "period": period,
                        "clean_disrupted": bool(bad[0].any()), "summary": summary(th)})
        by[crit] = out
    return by if criteria else by[r.criterion]


def noise_test(kind, r: Reading, amps, groups, runs, seed=0):
    return noise_tests([kind], r, amps, groups, runs, seed)[0]


def summary(th):
    v = [t for t in th if t is not None]
    if not v:
        return {"mean": None, "sd": None, "min": None, "max": None, "n_none": len(th)}
    return {"mean": float(np.mean(v)), "sd": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
            "min": min(v), "max": max(v), "n_none": len(th) - len(v)}


def variants():
    """The readings of the noise test: each axis alone from the baseline, then combinations.
    Returns the baseline and a list of (group, reading)."""
    b = Reading()
    one = [("baseline", b),
           ("activation", replace(b, act="linear")), ("activation", replace(b, act="rect")),
           ("activation", replace(b, act="threshold")),
           ("noise", replace(b, noise="gauss")), ("noise", replace(b, noise="common")),
           ("noise", replace(b, noise="motorlines")), ("noise", replace(b, noise="unit")),
           ("coding", replace(b, coding="recoded")),
           ("sensory gating", replace(b, sensors="fed")),
           ("leg model", replace(b, stroke=5.0)), ("leg model", replace(b, stroke=20.0)),
           ("leg model", replace(b, leg_stops=True)),
           ("criterion", replace(b, criterion="stuck")), ("criterion", replace(b, criterion="period")),
           ("criterion", replace(b, criterion="sequence")),
           ("trials", replace(b, ticks=200)), ("trials", replace(b, ticks=5000)),
           ("weights", replace(b, table1=True))]
    t = replace(b, act="threshold")
    lin = replace(b, act="linear", noise="unit")
    combos = [("threshold units", replace(t, criterion=c)) for c in ("stuck", "period", "sequence")]
    combos += [("threshold units", replace(t, noise=n)) for n in ("gauss", "common", "unit")]
    combos += [("threshold units", replace(t, sensors="fed")), ("threshold units", replace(t, leg_stops=True)),
               ("threshold units", replace(t, coding="recoded")), ("threshold units", replace(t, table1=True)),
               ("threshold units", replace(t, ticks=200)), ("threshold units", replace(t, ticks=5000))]
    rect = replace(b, act="rect", sensors="fed", leg_stops=True)   # the family --factorial finds in order
    combos += [("rectified units", rect), ("rectified units", replace(rect, criterion="period")),
               ("rectified units", replace(rect, noise="motorlines"))]
    combos += [("linear units", replace(b, act="linear", noise="motorlines")), ("linear units", lin),
               ("linear units", replace(lin, criterion="stuck")), ("linear units", replace(lin, ticks=200)),
               ("linear units", replace(lin, ticks=5000))]
    return b, one + combos


def worst_case_bound(kind, r: Reading):
    """With threshold units and noise bounded by +-a on each line, a unit's decision can only
    change once a * sum_j |w_ij| exceeds the distance of its net input from the midpoint.
    The smallest such a over the states of a noise-free cycle (the four training inputs and,
    for the inhibitory net, its both-off intermediate state): below it no run can ever be
    disrupted, by any criterion."""
    w, b, (off, on) = net(kind, r)
    mid = 0.5 * (off + on)
    states = [p for p, _ in sn.PATTERNS] + ([(0, 0, 0, 1), (0, 0, 1, 0)] if kind == "inhibitory" else [])
    best = np.inf
    for p in states:
        x = np.array(sn.code(p, (off, on)))
        for i in (RS, PS):
            best = min(best, abs(b[i] + w[i] @ x - mid) / np.abs(w[i]).sum())
    return float(best)


def stalled_share(kind, r: Reading, a, runs, seed=0):
    """Share of iterations in which both motor units are on or both off (the leg does not
    move) at noise amplitude a: where a wrong state is held (self-excitation) or ended at
    once (cross-inhibition). Includes the inhibitory net's one both-off iteration per switch."""
    w, b, (off, on) = net(kind, r)
    rng = np.random.default_rng(seed)
    rs, ps, pos = np.full(runs, off), np.full(runs, on), np.full(runs, r.stroke)
    mid = 0.5 * (off + on)
    both = 0
    for _ in range(r.ticks):
        x = np.stack([rs, ps, np.where(pos <= 1e-9, on, off), np.where(pos >= r.stroke - 1e-9, on, off)])
        x = x + rng.uniform(-1.0, 1.0, x.shape) * a
        s_rs, s_ps = b[RS] + w[RS] @ x, b[PS] + w[PS] @ x
        if r.act == "threshold":
            rs, ps = np.where(s_rs > mid, on, off), np.where(s_ps > mid, on, off)
        else:
            rs, ps = np.clip(s_rs, off, on), np.clip(s_ps, off, on)
        pos = pos + (rs - ps) / (on - off)
        both += int(np.sum(np.abs(rs - ps) < 1e-9))
    return both / (runs * r.ticks)


TRAP_AMP = 0.22   # between the excitatory and the inhibitory net's threshold-unit thresholds


def noise_part(amps, groups, runs, quick=False, mixed_seeds=range(6)):
    base, vs = variants()
    rows = []
    for group, v in vs:
        if quick and v.ticks > base.ticks:
            v = replace(v, ticks=2 * base.ticks)
        row = {"group": group, "reading": v.label(base), "fields": dict(v.__dict__), "nets": {}}
        kinds = ["mixed"] if v.table1 else list(KINDS)
        row["nets"] = dict(zip(kinds, noise_tests(kinds, v, amps, groups, runs)))
        row.update(judge(row["nets"]))  # the paper's order (resolved: group ranges apart), error
        rows.append(row)
    complete = [r for r in rows if r["complete"]]
    ordered = [r for r in complete if r["order_ok"]]
    closest = min(complete, key=lambda r: r["rel_error"])
    closest_ordered = min(ordered, key=lambda r: r["rel_error"]) if ordered else None
    # The mixed net's free direction: its threshold over training seeds.
    free = []
    for s in mixed_seeds:
        w, _, _ = net("mixed", replace(base, mixed_seed=s))
        entry = {"seed": s, "rs_self_plus_cross": float(w[RS, RS] + w[RS, PS]),
                 "ps_self_plus_cross": float(w[PS, PS] + w[PS, RS])}
        free.append(entry)
    for lab, v in (("baseline", base), ("threshold", replace(base, act="threshold"))):
        res = noise_tests(["mixed"] * len(free), v, amps, groups, runs,
                          readings=[replace(v, mixed_seed=e["seed"]) for e in free])
        for e, rr in zip(free, res):
            e[lab] = rr["summary"]
    bounds = {k: worst_case_bound(k, replace(base, act="threshold")) for k in KINDS}
    stalled = {k: stalled_share(k, replace(base, act="threshold"), TRAP_AMP, 50 if quick else 200) for k in KINDS}
    return {"amps": list(map(float, amps)), "groups": groups, "runs_per_group": runs,
            "acts": ACTS, "noises": NOISES, "criteria": CRITERIA, "rows": rows,
            "closest": closest["reading"], "closest_ordered": closest_ordered["reading"] if closest_ordered else None,
            "mixed_free_direction": free, "threshold_unit_bounds": bounds,
            "stalled_share_threshold_units": stalled, "stalled_amp": TRAP_AMP, "paper": PAPER_NOISE}


FACTORIAL = {"act": tuple(ACTS), "noise": tuple(NOISES), "sensors": ("leg", "fed"), "leg_stops": (False, True),
             "ticks": (200, 1000, 5000), "criterion": tuple(CRITERIA)}


def judge(nets):
    """Order (resolved: the groups' ranges do not overlap; and of the means) and mean
    relative error against the paper, of {kind: result} with every net's summary."""
    if any(k not in nets for k in KINDS):
        return {"complete": False}
    sums = [nets[k]["summary"] for k in KINDS]
    if any(sm["mean"] is None or sm["n_none"] for sm in sums):
        return {"complete": False}
    means = [sm["mean"] for sm in sums]
    return {"complete": True,
            "order_ok": bool(sums[0]["max"] < sums[1]["min"] and sums[1]["max"] < sums[2]["min"]),
            "order_of_means": bool(means[0] < means[1] < means[2]),
            "rel_error": float(np.mean([abs(m / PAPER_NOISE[k] - 1.0) for m, k in zip(means, KINDS)]))}


def factorial(amps, groups, runs, log=print, partial=None):
    """Every combination of FACTORIAL (one simulation serves all criteria): does any reading
    give the paper's order, and which comes closest? Minutes of CPU: not part of the default run.
    partial: a JSON-lines file of the simulations done so far, so that a run resumes."""
    import itertools
    rows = []
    sim_axes = [k for k in FACTORIAL if k != "criterion"]
    done = {}
    if partial is not None and partial.exists():
        for ln in partial.read_text().splitlines():
            if ln.strip():
                d = json.loads(ln)
                if d.get("setup") == [list(map(float, amps)), groups, runs] and "periods" in d["rows"][0]:
                    done[d["sim"]] = d["rows"]
    n = int(np.prod([len(FACTORIAL[k]) for k in sim_axes]))
    for i, vals in enumerate(itertools.product(*(FACTORIAL[k] for k in sim_axes))):
        r = replace(Reading(), **dict(zip(sim_axes, vals)))
        key = r.label(Reading())
        if key not in done:
            sim_rows = []
            by = noise_tests(list(KINDS), r, amps, groups, runs, criteria=list(FACTORIAL["criterion"]))
            for crit, res in by.items():
                nets = dict(zip(KINDS, res))
                sim_rows.append({"reading": replace(r, criterion=crit).label(Reading()),
                                 "means": {k: nets[k]["summary"]["mean"] for k in KINDS},
                                 "periods": {k: nets[k]["period"] for k in KINDS},
                                 "summaries": {k: nets[k]["summary"] for k in KINDS}, **judge(nets)})
            done[key] = sim_rows
            if partial is not None:
                with partial.open("a") as fh:
                    fh.write(json.dumps({"setup": [list(map(float, amps)), groups, runs], "sim": key,
                                         "rows": sim_rows}, default=float) + "\n")
            log(f"factorial {i + 1}/{n}: {key}")
        rows += done[key]
    complete = [r for r in rows if r["complete"]]
    best = sorted(complete, key=lambda r: r["rel_error"])
    return {"axes": {k: list(v) for k, v in FACTORIAL.items()}, "groups": groups, "runs_per_group": runs,
            "n": len(rows), "n_complete": len(complete),
            "n_order_resolved": sum(r["order_ok"] for r in complete),
            "n_order_of_means": sum(r["order_of_means"] for r in complete),
            "closest": best[:10], "closest_order_resolved": [r for r in best if r["order_ok"]][:10],
            "closest_order_of_means": [r for r in best if r["order_of_means"]][:10], "rows": rows}


def factorial_table(fa):
    def line(r):
        s = r["summaries"]
        per = " / ".join("-" if r.get("periods", {}).get(k) is None else f"{r['periods'][k]:.0f}" for k in KINDS)
        return [r["reading"]] + [fmt_th(s[k]) for k in KINDS] + [per,
            "yes" if r["order_ok"] else ("means only" if r["order_of_means"] else "no"),
            f"{100 * r['rel_error']:.0f} %"]
    hdr = ["reading", "inhibitory", "mixed", "excitatory", "noise-free period (inh / mixed / exc)", "order",
           "mean rel. error"]
    md = [f"# Oscillators: every combination of the noise-test readings\n\n"
          f"{fa['n']} readings (" + " x ".join(f"{k} {len(v)}" for k, v in fa["axes"].items()) +
          f"), {fa['groups']} groups of {fa['runs_per_group']} runs; {fa['n_complete']} with a threshold for "
          f"every net in every group; the paper's order resolved (ranges over the groups do not overlap) in "
          f"{fa['n_order_resolved']}, in the means only in {fa['n_order_of_means']}.\n\n"
          "## Closest to the paper (0.25 / 0.50 / 0.76)\n\n",
          md_table(hdr, [line(r) for r in fa["closest"]]),
          "\n## Closest with the paper's order resolved\n\n",
          md_table(hdr, [line(r) for r in fa["closest_order_resolved"]]) if fa["closest_order_resolved"] else "none\n",
          "\n## Closest with the paper's order in the means\n\n",
          md_table(hdr, [line(r) for r in fa["closest_order_of_means"]]) if fa["closest_order_of_means"] else "none\n"]
    return "".join(md)


# --------------------------------------------------------------------------- output

def fmt_th(s):
    if s is None or s.get("mean") is None:
        return "never"
    txt = f"{s['mean']:.2f} ± {s['sd']:.2f}"
    if s["n_none"]:
        txt += f" ({s['n_none']} groups never)"
    return txt


def fmt_ep(d):
    if d["epochs_to_goal_median"] is None:
        return f"never (error stays at {d['final_error_median']:.3g})"
    return f"{d['epochs_to_goal_median']:.0f} [{d['epochs_to_goal_min']}-{d['epochs_to_goal_max']}]"


def wrow(w):
    return "(" + ", ".join(f"{v:.2f}" for v in w) + ")"


def tables(res):
    tr, no = res["training"], res["noise"]
    n_seeds = len(tr["seeds"])
    md = ["# Experiment 1: oscillators (paper section 2, Figs 2, 3a, Table 1)\n\n"]
    md.append(f"## Delta-rule training ({n_seeds} start-weight seeds, {tr['epochs']} epochs)\n\n")
    md.append("Epochs until the summed squared error of an epoch is below 0.01, median [min-max] over the seeds.\n\n")
    rows = [["**paper**", f"{PAPER_EPOCHS_EXC} (\"< 0.01 after 180 epochs\")",
             f"never (\"could not be made smaller than {PAPER_MIXED_ERROR}\")"]]
    rows += [[r["reading"], fmt_ep(r["excitatory"]), fmt_ep(r["mixed"])] for r in tr["readings"]]
    md.append(md_table(["reading of the Delta rule", "excitatory (0/1)", "mixed (±0.5)"], rows))
    wt = tr["weights"]
    md.append("\n## Weights w[receiver][sender], senders RS, PS, PEP, AEP\n\n")
    md.append(md_table(["net", "RS <-", "PS <-", "SSE on the 4 patterns (RS, PS)"], [
        ["Fig 3a (paper)", wrow(wt["fig3a"][0]), wrow(wt["fig3a"][1]), f"{wt['fig3a_sse_motor']:.3g}"],
        ["excitatory, learned", wrow(wt["excitatory_learned"][0]), wrow(wt["excitatory_learned"][1]), "0"],
        ["Table 1 (paper)", wrow(wt["table1"][0]), wrow(wt["table1"][1]),
         f"{wt['table1_sse_motor']:.3g} (all four units: {wt['table1_sse_all_units']:.3g})"],
        ["mixed, learned (seed 1993, firmware)", wrow(wt["mixed_learned"][0]), wrow(wt["mixed_learned"][1]),
         f"{wt['mixed_learned_sse_motor']:.1g}"]]))
    fd = wt["mixed_free_direction_rs"]
    md.append(f"\nThe mixed net's RS weight w_self + w_cross is never trained (the two heteroassociative inputs "
              f"are negatives of each other): over the seeds it ranges {fd['min']:.2f} .. {fd['max']:.2f}; "
              f"Table 1 has -1.00.\n")
    md.append(f"\n## Noise test ({no['groups']} groups of {no['runs_per_group']} seeded runs per amplitude, "
              f"amplitudes 0..{no['amps'][-1]:g} in steps of {no['amps'][1]:g})\n\n")
    md.append("Threshold = the smallest amplitude at which at least half of a group's runs are disrupted; "
              "mean ± sd over the groups. Baseline: " + ACTS["clip"] + "; noise " + NOISES["uniform"] +
              "; sensors = the leg's thresholds; integrator leg, 10-iteration stroke; " + CRITERIA["stall"] +
              "; 1000 iterations.\n\n")
    rows = [["", "**paper**", "**0.25**", "**0.50**", "**0.76**", "\"nearly the same\"", "yes", ""]]
    for r in no["rows"]:
        n = r["nets"]
        cells = []
        for k in KINDS:
            if k not in n:
                cells.append("-")
            elif not n[k]["oscillates"]:
                cells.append("no oscillation")
            else:
                cells.append(fmt_th(n[k]["summary"]))
        mark = " **(closest)**" if r["reading"] == no["closest"] else ""
        if r["reading"] == no["closest_ordered"] and r["reading"] != no["closest"]:
            mark = " **(closest in the paper's order)**"
        per = " / ".join("-" if n.get(k, {}).get("period") is None else f"{n[k]['period']:.0f}" for k in KINDS)
        rows.append([r["group"], r["reading"] + mark, *cells, per,
                     ("yes" if r["order_ok"] else "no") if r["complete"] else "-",
                     f"{100 * r['rel_error']:.0f} %" if r["complete"] else "-"])
    md.append(md_table(["axis", "reading", "inhibitory (Fig 2)", "mixed (Table 1)", "excitatory (Fig 3a)",
                        "noise-free period, iterations (inh / mixed / exc)",
                        "order inh < mixed < exc (resolved)", "mean rel. error"], rows))
    b = no["threshold_unit_bounds"]
    md.append("\nWorst-case bound with threshold units and noise bounded by ±a on each line (below it no run "
              "can be disrupted): " + ", ".join(f"{k} {b[k]:.3f}" for k in KINDS) + ".\n")
    st = no["stalled_share_threshold_units"]
    md.append(f"\nThreshold units at a = {no['stalled_amp']}: share of iterations with both motor units on or both "
              "off (the leg does not move): " + ", ".join(f"{k} {100 * st[k]:.1f} %" for k in KINDS) + ".\n")
    md.append("\n## The mixed net over training seeds (its untrained direction w_self + w_cross)\n\n")
    md.append(md_table(["seed", "RS: w_self + w_cross", "PS: w_self + w_cross", "baseline", "threshold units"],
                       [[e["seed"], f"{e['rs_self_plus_cross']:.2f}", f"{e['ps_self_plus_cross']:.2f}",
                         fmt_th(e["baseline"]), fmt_th(e["threshold"])] for e in no["mixed_free_direction"]]))
    md.append("\nReadings: activation " + "; ".join(f"`{k}` {v}" for k, v in ACTS.items()) +
              ". Noise " + "; ".join(f"`{k}` {v}" for k, v in NOISES.items()) +
              ". Criteria " + "; ".join(f"`{k}` {v}" for k, v in CRITERIA.items()) +
              ". `sensors=fed`: the PEP/AEP units' outputs fed back, one iteration late. `leg_stops`: the "
              "leg position clipped at PEP/AEP. `coding=recoded`: the 0/1 nets run in ±0.5 coding and the "
              "mixed net in 0/1, the bias compensating (an affine change of variables). `table1`: the mixed "
              "net with Table 1's printed weights.\n")
    return "".join(md)


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def save_png(fig, path):
    """A small PNG (palette of 64 colours): these figures are copied into docs/img/."""
    import io

    from PIL import Image
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    buf.seek(0)
    Image.open(buf).convert("RGB").quantize(colors=64).save(path, optimize=True)


COLORS = {"inhibitory": "tab:red", "mixed": "tab:purple", "excitatory": "tab:blue"}


def plot_training(tr, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.8), dpi=100)
    ep = np.arange(1, tr["epochs"] + 1)
    for kind, lab, col, ls in (("excitatory", "excitatory net, 0/1 coding (Fig 3a)", COLORS["excitatory"], "-"),
                               ("mixed", "mixed net, ±0.5 coding (Table 1)", COLORS["mixed"], (0, (6, 3)))):
        c = tr["curves"][kind]
        ax.fill_between(ep, c["min"], c["max"], color=col, alpha=0.15, lw=0)
        ax.plot(ep, c["median"], color=col, lw=2, ls=ls,
                label=f"{lab}: median and range of {len(tr['seeds'])} start-weight seeds")
    ax.plot(ep, tr["curves"]["mixed_sensory"], color=COLORS["mixed"], ls=":", lw=2,
            label="mixed net with the sensory units trained too (seed 0)")
    ax.axhline(sn.ERROR_GOAL, color="k", lw=0.8, ls=":")
    ax.text(tr["epochs"] * 0.99, sn.ERROR_GOAL * 1.3, "SSE = 0.01", ha="right", fontsize=8)
    ax.axvline(PAPER_EPOCHS_EXC, color=COLORS["excitatory"], lw=1, ls="-.")
    ax.plot([PAPER_EPOCHS_EXC], [sn.ERROR_GOAL], marker="v", ms=10, color=COLORS["excitatory"], ls="none",
            label=f"paper: excitatory SSE < 0.01 after {PAPER_EPOCHS_EXC} epochs")
    ax.axhline(PAPER_MIXED_ERROR, color=COLORS["mixed"], lw=1, ls="-.",
               label=f"paper: mixed SSE never below {PAPER_MIXED_ERROR}")
    ax.set_yscale("log")
    ax.set_ylim(1e-8, 30)
    ax.set_xlim(1, tr["epochs"])
    ax.set_xlabel("epoch (4 pattern presentations, per-pattern updates, learning rate 0.1)")
    ax.set_ylabel("summed squared error of the epoch")
    ax.set_title("Delta-rule training of the state net (paper section 2)")
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3, which="major")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def plot_noise(no, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = {r["reading"]: r for r in no["rows"]}
    base = Reading()
    picks = [("a) baseline (today's tool): clipped linear units, uniform noise per line", rows[base.label(base)]),
             ("b) threshold units (the inhibitory net's 0.25 reproduced)",
              rows[replace(base, act="threshold").label(base)])]
    ordered = rows.get(no["closest_ordered"]) if no["closest_ordered"] else None
    if ordered is not None and ordered["reading"] != picks[1][1]["reading"]:
        picks.append((f"c) closest in the paper's order: {ordered['reading']}", ordered))
    fig = plt.figure(figsize=(14, 11), dpi=80)
    gs = fig.add_gridspec(len(picks), 2, width_ratios=[1, 1.25])
    amps = np.array(no["amps"])
    for i, (title, row) in enumerate(picks):
        ax = fig.add_subplot(gs[i, 0])
        for k in KINDS:
            res = row["nets"][k]
            if res.get("share") is None:
                continue
            ax.plot(amps, res["share"], color=COLORS[k], lw=1.8, label=f"{k}")
            ax.axvline(PAPER_NOISE[k], color=COLORS[k], ls="--", lw=1)
        ax.axhline(0.5, color="k", lw=0.6, ls=":")
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlim(0, amps[-1])
        ax.set_title(title, fontsize=9, loc="left")
        ax.set_ylabel("share of runs disrupted")
        if i == len(picks) - 1:
            ax.set_xlabel("noise amplitude a (±a on the feedback lines; dashed: the paper's values)")
        if i == 0:
            ax.legend(fontsize=8, loc="lower right")
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(gs[:, 1])
    labels = []
    allrows = no["rows"]
    for y, row in enumerate(allrows):
        for j, k in enumerate(KINDS):
            s = row["nets"].get(k, {}).get("summary")
            if s is None:
                continue
            if s["mean"] is None:  # never disrupted (or no oscillation): a marker at the right edge
                ax.plot(amps[-1] * 0.985, y + (j - 1) * 0.22, marker=">", ms=5, color=COLORS[k], ls="none",
                        mfc="none")
                continue
            ax.errorbar(s["mean"], y + (j - 1) * 0.22, xerr=[[max(0.0, s["mean"] - s["min"])], [max(0.0, s["max"] - s["mean"])]],
                        fmt="o", ms=3.5, color=COLORS[k], elinewidth=1, label=k if y == 0 else None)
        labels.append(row["reading"].replace("baseline (= train_state_net.py --noise)", "baseline (today's tool)"))
    for k in KINDS:
        ax.axvline(PAPER_NOISE[k], color=COLORS[k], ls="--", lw=1.2)
        ax.text(PAPER_NOISE[k], -0.9, f"paper {PAPER_NOISE[k]}", color=COLORS[k], ha="center", fontsize=8,
                bbox=dict(fc="white", ec="none", pad=0.5))
    ax.set_yticks(range(len(allrows)))
    ax.set_yticklabels(labels, fontsize=7)
    ax.set_ylim(len(allrows) - 0.5, -1.5)
    ax.set_xlim(0, amps[-1])
    ax.set_xlabel("amplitude at which the oscillation vanishes (mean, min-max over groups of seeds)")
    ax.set_title("d) every reading (open triangle: never disrupted, or no oscillation)", fontsize=9, loc="left")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.05), ncol=3)
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


# --------------------------------------------------------------------------- main

SETTINGS = {  # seeds for training, epochs, amplitude step, groups, runs per group, mixed-net seeds
    "full": (range(20), 300, 0.02, 5, 6, range(6)),
    "quick": (range(5), 300, 0.04, 3, 4, range(3)),
}


def run(out: Path, quick=False):
    t0 = time.perf_counter()
    seeds, epochs, step, groups, runs, mseeds = SETTINGS["quick" if quick else "full"]
    amps = np.round(np.arange(0.0, 1.0 + 1e-9, step), 6)
    res = {"settings": {"quick": quick, "training_seeds": len(seeds), "epochs": epochs, "amp_step": step,
                        "groups": groups, "runs_per_group": runs}}
    res["training"] = training_part(list(seeds), epochs)
    res["noise"] = noise_part(amps, groups, runs, quick, mseeds)
    out.mkdir(parents=True, exist_ok=True)
    plot_training(res["training"], out / "training.png")
    plot_noise(res["noise"], out / "noise.png")
    table = tables(res)
    res["wall_time_s"] = round(time.perf_counter() - t0, 1)
    (out / "table.md").write_text(table)
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(prog=f"{NAME}.py", description=__doc__.strip().split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "experiments" / NAME)
    ap.add_argument("--quick", action="store_true", help="fewer seeds, amplitudes and runs")
    ap.add_argument("--factorial", action="store_true",
                    help="instead: every combination of the readings (minutes of CPU) -> factorial.{json,md}")
    args = ap.parse_args(argv)
    if args.factorial:
        t0 = time.perf_counter()
        step, groups, runs = (0.04, 3, 4) if args.quick else (0.02, 4, 5)
        args.out.mkdir(parents=True, exist_ok=True)
        fa = factorial(np.round(np.arange(0.0, 1.0 + 1e-9, step), 6), groups, runs,
                       partial=args.out / "factorial.partial.jsonl")
        fa["wall_time_s"] = round(time.perf_counter() - t0, 1)
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "factorial.json").write_text(json.dumps(fa, indent=1, default=float) + "\n")
        (args.out / "factorial.md").write_text(factorial_table(fa))
        print(factorial_table(fa))
        print(f"{NAME}: {args.out}/factorial.{{json,md}} in {fa['wall_time_s']} s")
        return 0
    res = run(args.out, args.quick)
    print((args.out / "table.md").read_text())
    print(f"{NAME}: {args.out}/{{results.json,table.md,training.png,noise.png}} in {res['wall_time_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
