#!/usr/bin/env python3
"""Experiment 7: the paper's results on six clocks. The goals of experiments 2-5 and a bus
with losses, side by side for lockstep and two asynchronous settings (docs/timing.md).

    timing.py [--out DIR] [--quick] [--workers N] [--experiments DIR]

It reads the results of `make experiments` at each clock setting (run_all.py --timing
realistic | stress | lockstep: DIR/<name> or DIR/realistic/<name>, DIR/stress/<name>,
DIR/lockstep/<name>; `make experiments-timing` makes the last two), runs its
own loss sweep (10 % random loss against none, at 0.05 and 0.25 m/s, start seeds 1-3, each
setting), draws the tick phases of one run per asynchronous setting, and writes
DIR/timing/table.md, results.json and timing.png. A setting whose experiments are missing
is a '-' in the table, said in the output.

Goals (realistic unless said; stress where it has its own):
  starts: >= 99 % of the random starts of each speed regular within 5 steps (stress: 95 %), no fall;
  held legs: every hold back within 2 steps (stress: within 3), no fall;
  gait against speed: the gait class shares and the phases within 0.05 of lockstep;
  ground: every-start limits within 10 mm of lockstep;
  losses: 10 % random loss at 0.05 and 0.25 m/s walks the gait of the same speed without loss
  (gait class shares within 0.10, tripod strength within 0.10, no fall).
"""
from __future__ import annotations

import copy
import json
import math
import sys
import time
from pathlib import Path

import common

NAME = "timing"
SETTINGS = ("lockstep", "realistic", "stress")
LOSS_SPEEDS = (0.05, 0.25)
LOSS_SEEDS = (1, 2, 3)
CLASSES = common.GAIT_CLASSES


def _results(root: Path, setting: str, name: str):
    """root/<setting>/<name>/results.json; realistic also at root/<name> (make experiments)."""
    for d in (root / setting / name, root / name if setting == "realistic" else None):
        if d is not None and (d / "results.json").exists():
            return json.loads((d / "results.json").read_text())
    return None


def _loss_sweep(args, setting: str, out: Path) -> dict:
    spec = {"base": {"duration_s": 12.0 if args.quick else 20.0,
                     "output": {"video": False, "settle_s": 4.0},
                     "timing": common.timing_table(setting), "start": {"mode": "random"}},
            "grid": {"speed_mps": list(LOSS_SPEEDS), "start.seed": list(LOSS_SEEDS[:2] if args.quick else LOSS_SEEDS),
                     "fault": [[], [{"kind": "loss", "p": 0.1}]]}}
    rows = common.run(spec, out, args, source=f"loss sweep ({setting})")
    res = {}
    for v in LOSS_SPEEDS:
        for lossy in (False, True):
            rs = [r for r in rows if r["speed_mps"] == v and bool(json.loads(r["fault"]) if isinstance(r["fault"], str)
                                                                  else r["fault"]) == lossy]
            res[f"{v}:{'loss' if lossy else 'none'}"] = {
                "runs": len(rs), "falls": int(sum(1 for r in rs if r.get("falls"))),
                **{c: common.stats(r.get(f"gait_fractions.{c}") for r in rs)["mean"] for c in CLASSES},
                "tripod_strength": common.stats(r.get("tripod_coordination_strength") for r in rs)["mean"]}
    return res


def _phase_runs(args, out: Path) -> dict:
    """One 4 s run per asynchronous setting: each leg's LEG_STATE times (the tick phases)."""
    import can

    from walknet_sim import scenario
    from walknet_sim.simulation import run_scenario

    times = {}
    for setting in ("realistic", "stress"):
        d = out / f"phases-{setting}"
        run_scenario(scenario.from_dict({"duration_s": 4.0, "output": {"video": False},
                                         "timing": common.timing_table(setting)}), d, pictures=False)
        per = {}
        for m in can.LogReader(str(d / "can.log")):
            if 0x21 <= m.arbitration_id <= 0x26:
                per.setdefault(("L1", "L2", "L3", "R1", "R2", "R3")[m.arbitration_id - 0x21], []).append(m.timestamp)
        summary = json.loads((d / "summary.json").read_text())
        times[setting] = {"frames": per, "clocks": summary["timing"]["nodes"]}
    return times


def _figure(phase: dict, gait: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1, 1, 1.2]})
    colours = dict(zip(("L1", "L2", "L3", "R1", "R2", "R3"), plt.cm.tab10.colors))
    for ax, setting in zip(axes[:2], ("realistic", "stress")):
        for leg, ts in sorted(phase[setting]["frames"].items()):
            t = np.array(ts)
            ax.plot(t, (t * 1000.0) % 10.0, ".", ms=1.5, color=colours[leg], label=leg)
        c = phase[setting]["clocks"]
        ax.set_title(f"{setting}: LEG_STATE end of frame within the 10 ms period", fontsize=9)
        ax.set_xlabel("time, s")
        ax.set_ylabel("ms after a multiple of 10 ms")
        ax.set_ylim(0, 10)
        drift = ", ".join(f"{leg} {c[leg]['drift_ppm']:+.0f}" for leg in ("L1", "L2", "L3", "R1", "R2", "R3"))
        ax.text(0.01, -0.26, f"drift ppm: {drift}", transform=ax.transAxes, fontsize=7)
        ax.legend(fontsize=7, markerscale=6, loc="upper right", ncol=3)
    ax = axes[2]
    speeds = sorted({float(v) for s in gait.values() if s for v in s})
    width = 0.8 / len(SETTINGS)
    bottoms = {}
    hatch = {"wave": "", "tetrapod": "//", "tripod": "xx"}
    for k, setting in enumerate(SETTINGS):
        g = gait.get(setting) or {}
        x = np.arange(len(speeds)) + (k - 1) * width
        bottom = np.zeros(len(speeds))
        for cls in CLASSES:
            vals = np.array([((g.get(str(v)) or g.get(f"{v}") or {}).get("gait_fractions", {}).get(cls, {}) or {}).get("mean") or 0.0
                             for v in speeds])
            ax.bar(x, vals, width * 0.95, bottom=bottom, color=plt.cm.Set2.colors[k], hatch=hatch[cls],
                   edgecolor="#333333", lw=0.4, label=f"{setting} {cls}" if True else None)
            bottom += vals
        bottoms[setting] = bottom
    ax.set_xticks(np.arange(len(speeds)), [f"{v:.2f}" for v in speeds])
    ax.set_xlabel("speed command, m/s (bars: lockstep, realistic, stress)")
    ax.set_ylabel("share of the walk")
    ax.set_title("gait classes against speed (hatching: wave, tetrapod //, tripod xx)", fontsize=9)
    ax.legend(fontsize=6, ncol=3, loc="upper left", bbox_to_anchor=(0, -0.18))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _row(label: str, cells: list, goal: str) -> list:
    return [label] + cells + [goal]


def main() -> int:
    args = common.parser(NAME, __doc__, reads_experiments=True).parse_args()
    t0 = time.perf_counter()
    root = args.experiments
    res: dict = {"settings": {}, "missing": []}
    for setting in SETTINGS:
        r = {name: _results(root, setting, name) for name in ("starts", "perturbation", "gait_speed", "ground")}
        for name, v in r.items():
            if v is None:
                res["missing"].append(f"{setting}/{name}")
        r["loss"] = _loss_sweep(args, setting, args.out / f"loss-{setting}")
        res["settings"][setting] = r
    if res["missing"]:
        print("timing: no results for " + ", ".join(res["missing"]) + " (run make experiments at that setting)",
              file=sys.stderr)
    S = res["settings"]
    goals = {"starts": ">= 99 % (stress 95 %), no fall", "held": "all within 2 (stress: 3), no fall",
             "gait": "within 0.05 of lockstep", "ground": "within 10 mm of lockstep"}
    rows = []
    for kind, label, cells in common.goal_rows({s: S[s] for s in SETTINGS}, ref="lockstep",
                                               devs=res.setdefault("gait_vs_lockstep", {})):
        rows.append(_row(label, cells, goals[kind]))
    # losses
    for v in LOSS_SPEEDS:
        cells = []
        for setting in SETTINGS:
            a, b = S[setting]["loss"][f"{v}:none"], S[setting]["loss"][f"{v}:loss"]
            dev = max(abs((a[c] or 0) - (b[c] or 0)) for c in CLASSES)
            cells.append(f"{' / '.join(f'{b[c]:.2f}' for c in CLASSES)} vs {' / '.join(f'{a[c]:.2f}' for c in CLASSES)}"
                         f" (dev {dev:.2f}), falls {b['falls']}")
        rows.append(_row(f"10 % loss {v:.2f} m/s: wave / tetrapod / tripod, with vs without", cells,
                         "within 0.10, no fall"))
    phase = _phase_runs(args, args.out)
    res["phase_clocks"] = {s: phase[s]["clocks"] for s in phase}
    _figure(phase, {s: (S[s]["gait_speed"] or {}).get("speeds") for s in SETTINGS}, args.out / "timing.png")
    table = common.md_table(["measure", "lockstep", "realistic", "stress", "goal"], rows)
    if res["missing"]:
        table += "\nNot measured: " + ", ".join(res["missing"]) + ".\n"
    common.write(args.out, NAME, res, table, t0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
