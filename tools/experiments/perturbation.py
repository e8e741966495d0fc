#!/usr/bin/env python3
"""Experiment 3 (paper Fig 7a): how fast does coordination come back after a leg is held?

"When the movement of the right middle leg is interrupted briefly during the power stroke,
the normal coordination is regained immediately at the end of the perturbation." Every leg
is held for several durations at several points of its power stroke, at a slow and a fast
speed, each in the free walk of several random starts (`start_seeds`); recovery_steps
(recovery.py) counts the held leg's steps after the release until its
contralateral phase stays within 0.1 of its steady value (the run's last third) and no
neighbours swing together any more. The control: the same measure at the same placements in
the free walk itself (no hold), which must find every leg coordinated at its first step;
otherwise the measure would count what the walk does anyway. Writes results.json, table.md,
perturbation.png and the worst case's run directory (with gait.png) under worst/.
"""
from __future__ import annotations

import copy
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

NAME = "perturbation"
GOAL_STEPS = 2  # issue 10: every held leg back within 2 steps


def _int(v):
    return None if v is None else int(v)


def stance_phases(run, leg: str, after_s: float) -> tuple[float, float]:
    """(touchdown, next lift-off) of the leg's first complete power stroke after after_s in a
    run (its directory, or its GaitSeries: loading a trace costs about 0.1 s)."""
    from walknet_sim import analysis
    from walknet_sim.recorder import LEGS

    s = analysis.as_series(run)
    ev = analysis.leg_events(s.swing[LEGS.index(leg)])
    td, lo = analysis.complete_stances(ev)
    k = np.nonzero(s.t[td] >= after_s)[0]
    if k.size == 0:
        raise RuntimeError(f"{leg}: no power stroke after {after_s} s in {run}")
    return float(s.t[td[k[0]]]), float(s.t[lo[k[0]]])


def hold_start(stance: tuple[float, float], frac: float) -> float:
    """The start of a hold at the fraction frac of a power stroke (touchdown, lift-off), s,
    to the 10 ms of the control tick."""
    td, lo = stance
    return round(td + frac * (lo - td), 2)


def control_steps(run, placements) -> list:
    """recovery_steps of each (leg, t_s, duration_s) in the undisturbed walk of a run (its
    directory or its GaitSeries): the measure applied where a hold would be, to a walk that
    was not held."""
    from walknet_sim import analysis, recovery

    s = analysis.as_series(run)
    return [recovery.recovery_steps(s, leg, t_s, t_s + hold)["recovery_steps"] for leg, t_s, hold in placements]


def seeded_base(base: dict, seed) -> dict:
    """The base scenario with its random start drawn from `seed` (None: the base's own)."""
    b = copy.deepcopy(base)
    if seed is not None:
        b["start"] = dict(b.get("start", {}), seed=seed)
    return b


def main() -> int:
    args = common.parser(NAME, __doc__).parse_args()
    t0 = time.perf_counter()
    path = common.sweep_path(NAME, args.quick)
    spec = common.sweep_spec(NAME, args.quick, args.timing, args.controller, args.addition, args.without)
    base, ex = spec["base"], spec["experiment"]
    # the same holds, placed in the free walk of each start seed: one seed's 108 holds are
    # not enough to tell a controller from a lucky start
    seeds = list(ex.get("start_seeds", [None]))
    from walknet_sim import analysis, scenario
    from walknet_sim.simulation import run_scenario
    from walknet_sim.sweep import Sweep

    rows, label, control = [], {}, []
    for seed, v in itertools.product(seeds, ex["speeds"]):
        tag = f"{v:.2f}" if seed is None else f"{v:.2f}-seed{seed}"
        b = dict(seeded_base(base, seed), speed_mps=v)
        free_dir = args.out / f"free-{tag}"
        free = run_scenario(scenario.from_dict(copy.deepcopy(b)), free_dir, pictures=False)
        if free.get("error"):
            raise RuntimeError(f"free walk at {v} m/s (start seed {seed}) failed: {free['error']}")
        runs, placements = [], {}
        free_walk = analysis.as_series(free_dir)  # read once: every placement and the control use it
        stances = {leg: stance_phases(free_walk, leg, ex["hold_after_s"]) for leg in ex["legs"]}
        for leg, hold, frac in itertools.product(ex["legs"], ex["hold_s"], ex["stance_fraction"]):
            t_s = hold_start(stances[leg], frac)
            placements[(leg, hold, t_s)] = (seed, v, leg, hold, frac, t_s)
            runs.append([{"leg": leg, "t_s": t_s, "duration_s": hold}])
        steps = control_steps(free_walk, [(p[0]["leg"], p[0]["t_s"], p[0]["duration_s"]) for p in runs])
        control += [{"start_seed": seed, "speed_mps": v, "leg": p[0]["leg"], "t_s": p[0]["t_s"],
                     "hold_s": p[0]["duration_s"], "recovery_steps": _int(n)} for p, n in zip(runs, steps)]
        sweep = {"base": b, "grid": {"perturbation": runs}}
        for rid, settings, _ in Sweep(sweep).runs:  # which run is which, by its run_id
            p = settings["perturbation"][0]
            label[rid] = placements[(p["leg"], p["duration_s"], p["t_s"])]
        rows += common.run(sweep, args.out / f"runs-{tag}", args, source=f"{path.name} at {v} m/s, start seed {seed}")
    results: dict = {"goal_steps": GOAL_STEPS, "start_seeds": seeds, "runs": [], "by_speed": {},
                     "control": control}
    for r in rows:
        seed, v, leg, hold, frac, t_s = label[r["run_id"]]
        results["runs"].append({"start_seed": seed, "speed_mps": v, "leg": leg, "hold_s": hold,
                                "stance_fraction": frac, "t_s": t_s,
                                "recovery_steps": _int(r.get("max_recovery_steps")),
                                "falls": r.get("falls"), "error": r.get("error"),
                                "neighbour_overlap_s": r.get("neighbour_overlap_s")})

    def within(rs):
        return sum(1 for r in rs if r["recovery_steps"] is not None and r["recovery_steps"] <= GOAL_STEPS)

    def worst_of(rs):
        return max(rs, key=lambda r: (r["recovery_steps"] is None, r["recovery_steps"] or 0))

    table_rows = []
    for v in ex["speeds"]:
        rs = [r for r in results["runs"] if r["speed_mps"] == v]
        steps = [r["recovery_steps"] for r in rs]
        back = [s for s in steps if s is not None]
        worst = worst_of(rs)
        per_seed = [within([r for r in rs if r["start_seed"] == seed]) for seed in seeds]
        ctl = [c for c in control if c["speed_mps"] == v]
        ctl_first = sum(1 for c in ctl if c["recovery_steps"] == 1)
        results["by_speed"][str(v)] = {
            "runs": len(rs), "within_goal": within(rs), "within_goal_per_seed": per_seed,
            "control_first_step": ctl_first, "control_within_goal": within(ctl),
            "never_back": sum(1 for s in steps if s is None), "falls": sum(1 for r in rs if r["falls"]),
            "recovery_steps": common.stats(back),
            "histogram": {str(k): int(sum(1 for s in back if s == k)) for k in sorted(set(back))},
            "worst": worst}
        d = results["by_speed"][str(v)]
        where = "" if worst["start_seed"] is None else f" (start seed {worst['start_seed']})"
        table_rows.append([f"{v:.2f}", d["runs"], f"{d['within_goal']} ({100 * d['within_goal'] / max(d['runs'], 1):.0f} %)"]
                          + ([] if seeds == [None] else [" / ".join(str(n) for n in per_seed)]) + [
                           d["never_back"], d["falls"], common.fmt(d["recovery_steps"]["mean"], "{:.2f}"),
                           common.fmt(d["recovery_steps"]["max"], "{:.0f}"),
                           f"{worst['leg']} held {worst['hold_s']} s at {worst['stance_fraction']:.1f} of stance"
                           f"{where}: {worst['recovery_steps']} steps", f"{ctl_first} of {len(ctl)}"])
    per_leg = []
    for leg in ex["legs"]:
        for v in ex["speeds"]:
            cells = []
            for seed in seeds:
                st = [r["recovery_steps"] for r in results["runs"]
                      if r["leg"] == leg and r["speed_mps"] == v and r["start_seed"] == seed]
                cells.append(" ".join("-" if s is None else str(s) for s in st))
            per_leg.append([leg, f"{v:.2f}"] + cells)
    # the worst case, again with its pictures (gait.png marks the hold)
    worst = worst_of(results["runs"])
    data = dict(seeded_base(base, worst["start_seed"]), speed_mps=worst["speed_mps"],
                perturbation=[{"leg": worst["leg"], "t_s": worst["t_s"], "duration_s": worst["hold_s"]}])
    run_scenario(scenario.from_dict(data), args.out / "worst", pictures=True)
    results["worst"] = worst
    _figure(results, ex, seeds, args.out / "perturbation.png")
    seeds_head = [] if seeds == [None] else ["per start seed " + " / ".join(str(s) for s in seeds)]
    table = common.md_table(["v m/s", "holds", f"back within {GOAL_STEPS} steps"] + seeds_head
                            + ["never back", "falls", "steps mean", "max", "worst case",
                               "control: not held, coordinated at the first step"], table_rows)
    table += ("\nRecovery steps per leg (holds x points of the power stroke, in the order of the sweep file"
              + ("" if seeds == [None] else "; a column per start seed") + "):\n\n")
    table += common.md_table(["leg", "v m/s"] + [f"seed {s}" if s is not None else "steps" for s in seeds], per_leg)
    common.write(args.out, NAME, results, table, t0)
    return 0


def _figure(results: dict, ex: dict, seeds: list, path: Path) -> None:
    plt = common.pyplot()
    from matplotlib.ticker import MaxNLocator

    speeds = ex["speeds"]
    fig, axes = plt.subplots(1, len(speeds), figsize=(5.0 * len(speeds), 3.6), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, v in zip(axes, speeds):
        rs = [r for r in results["runs"] if r["speed_mps"] == v]
        for j, hold in enumerate(ex["hold_s"]):
            sel = [r for r in rs if r["hold_s"] == hold]
            # holds of the same leg and duration spread by point of the power stroke and seed
            xs = [ex["legs"].index(r["leg"]) + (j - 1) * 0.22
                  + (seeds.index(r["start_seed"]) - (len(seeds) - 1) / 2) * 0.05 for r in sel]
            ys = [r["recovery_steps"] if r["recovery_steps"] is not None else 13 for r in sel]
            ax.scatter(xs, ys, s=22, label=f"held {hold} s", alpha=0.85)
        ax.axhline(GOAL_STEPS + 0.5, color="#c0392b", ls="--", lw=1, label=f"goal: within {GOAL_STEPS} steps")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # steps are whole numbers
        ax.set_ylim(0.5, max(GOAL_STEPS + 1.5, ax.get_ylim()[1] + 0.25))
        ax.set_xticks(range(len(ex["legs"])), ex["legs"])
        ax.set_title(f"{v:.2f} m/s")
        ax.set_xlabel("held leg (hold durations and start seeds side by side)")
    axes[0].set_ylabel("steps until coordinated (13 = never)")
    axes[-1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: no point hidden
    fig.suptitle("A leg held in its power stroke (Fig 7a): steps until its coordination is back")
    common.save_figure(fig, path)


if __name__ == "__main__":
    sys.exit(main())
