#!/usr/bin/env python3
"""Experiment 4 (paper Fig 7b): does the walk become regular from any start?

Seeded random starts (every foot uniform between PEP + 5 mm and AEP - 5 mm) and the same-x
start of Fig 7b at several speeds. A start succeeds when the walk is regular within 5 steps
(recovery.py: no neighbouring legs swing together from then on; steps_to_regular <= 5)
without a fall. Writes results.json, table.md, starts.png (steps to regular per speed) and,
for the first failing start of each speed (if any), its run directory with gait.png under
worst-<speed>/.
"""
from __future__ import annotations

import copy
import shutil
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

NAME = "starts"
REGULAR_WITHIN = 5


def success(r: dict) -> bool:
    return (not r.get("error") and r.get("falls") == 0 and r.get("steps_to_regular") is not None
            and r["steps_to_regular"] <= REGULAR_WITHIN)


def main() -> int:
    args = common.parser(NAME, __doc__).parse_args()
    t0 = time.perf_counter()
    spec = common.sweep_spec(NAME, args.quick, args.timing, args.controller, args.addition, args.without)
    rows = common.run(spec, args.out / "random", args, source=f"{NAME}.toml")
    same = {"base": dict(copy.deepcopy(spec["base"]), start={"mode": "same-x"}),
            "grid": {"speed_mps": spec["grid"]["speed_mps"]}}
    same_rows = common.run(same, args.out / "same-x", args, source=f"{NAME}.toml (same-x)")
    speeds = sorted({r["speed_mps"] for r in rows})
    results: dict = {"regular_within_steps": REGULAR_WITHIN, "speeds": {}}
    table_rows = []
    for v in speeds:
        rs = [r for r in rows if r["speed_mps"] == v]
        ok = [r for r in rs if success(r)]
        fails = sorted((r for r in rs if not success(r)),
                       key=lambda r: (-(r.get("falls") or 0), -(r.get("steps_to_regular") or 99)))
        sx = next((r for r in same_rows if r["speed_mps"] == v), None)
        steps = common.finite(r.get("steps_to_regular") for r in rs)
        results["speeds"][str(v)] = {
            "starts": len(rs), "regular_within_5_without_fall": len(ok),
            "share": len(ok) / len(rs) if rs else None,
            "falls": int(sum(1 for r in rs if r.get("falls"))),
            "never_regular": int(sum(1 for r in rs if r.get("steps_to_regular") is None)),
            "steps_to_regular": common.stats(steps),
            "steps_to_regular_p95": float(np.percentile(steps, 95)) if steps.size else None,
            "longest_hanging_swing_s": max((r.get("hanging_swing_s") or 0.0) for r in rs),
            "failing": [{"seed": int(r["start.seed"]), "steps_to_regular": r.get("steps_to_regular"),
                         "falls": r.get("falls"), "neighbour_overlap_s": r.get("neighbour_overlap_s"),
                         "error": r.get("error")} for r in fails],
            "same_x": None if sx is None else {"steps_to_regular": sx.get("steps_to_regular"),
                                                "falls": sx.get("falls"), "success": success(sx)},
        }
        d = results["speeds"][str(v)]
        table_rows.append([f"{v:.2f}", d["starts"], f"{100 * d['share']:.1f} %", d["falls"], d["never_regular"],
                           common.fmt(d["steps_to_regular"]["mean"], "{:.1f}"),
                           common.fmt(d["steps_to_regular_p95"], "{:.0f}"),
                           common.fmt(d["steps_to_regular"]["max"], "{:.0f}"),
                           ", ".join(str(f["seed"]) for f in d["failing"][:8]) or "-",
                           "-" if sx is None else f"{sx.get('steps_to_regular')} ({'ok' if success(sx) else 'FAIL'})"])
    # the first failing start of each speed, run again with its pictures, so that it can be looked at
    from walknet_sim import scenario
    from walknet_sim.simulation import run_scenario

    for v in speeds:
        fails = results["speeds"][str(v)]["failing"]
        shutil.rmtree(args.out / f"worst-{v:.2f}", ignore_errors=True)  # none from an earlier run
        if fails:
            data = copy.deepcopy(spec["base"])
            data.update(speed_mps=v, start={"mode": "random", "seed": fails[0]["seed"]})
            data["output"] = {"video": False}
            run_scenario(scenario.from_dict(data), args.out / f"worst-{v:.2f}", pictures=True)
    _figure(rows, speeds, args.out / "starts.png")
    table = common.md_table(["v m/s", "random starts", "regular <= 5 steps, no fall", "falls",
                             "never regular", "steps to regular mean", "p95", "max", "failing seeds",
                             "same-x: steps"], table_rows)
    common.write(args.out, NAME, results, table, t0)
    return 0


def _figure(rows: list[dict], speeds: list[float], path: Path) -> None:
    plt = common.pyplot()

    fig, axes = plt.subplots(1, len(speeds), figsize=(4.2 * len(speeds), 3.4), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, v in zip(axes, speeds):
        rs = [r for r in rows if r["speed_mps"] == v]
        steps = [r["steps_to_regular"] if r.get("steps_to_regular") is not None else 16 for r in rs]
        ax.hist(steps, bins=np.arange(-0.5, 17.5, 1.0), color="#4a7ab8", edgecolor="white")
        ax.axvline(REGULAR_WITHIN + 0.5, color="#c0392b", ls="--", lw=1.2, label="5 steps")
        ax.set_title(f"{v:.2f} m/s: {len(rs)} random starts")
        ax.set_xlabel("steps until regular (16 = never)")
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_ylabel("starts")
    fig.suptitle("Starts from random leg positions (Fig 7b): steps until no neighbours swing together")
    common.save_figure(fig, path)


if __name__ == "__main__":
    sys.exit(main())
