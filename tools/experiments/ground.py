#!/usr/bin/env python3
"""Experiment 5 (paper Fig 8 and "walk ... over irregular surfaces"): the ground it copes with.

Obstacle height (both sides, and under the left legs only), step height and irregular
amplitude, each swept upward, every height from several seeds; a seed is the random start
stand (start.seed) and, on irregular ground, the bumps too (terrain.seed): an obstacle or a
step is the same for every seed, so without another start its runs would be copies. A run
succeeds when the robot does not fall (plant.py's definition, docs/simulator.md) and the body
gets past the feature (body distance > the feature's far end + the body length). Reported:
the largest height crossed by every seed at it and at every height below (as a fraction of
the leg length, the three segments, and of the stance height), the first height that some
seed fails, the largest height crossed by at least half the seeds at it and at every height
below (less sensitive to one unlucky start than "every seed"), the largest height that some
seed crosses, the share of seeds per height
(ground.png), the highest ground a foot touched down on at the every-seed limit (what the
feet met: an irregular track's amplitude is its highest point anywhere), and the longest
return stroke with ground contact (a leg hanging). Writes
results.json, table.md and ground.png.
"""
from __future__ import annotations

import copy
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

NAME = "ground"
KINDS = {  # experiment key -> (terrain table of one run, label)
    "obstacle_height_m": lambda h: {"kind": "obstacle", "height_m": h, "side": "both"},
    "side_obstacle_height_m": lambda h: {"kind": "obstacle", "height_m": h, "side": "left"},
    "step_height_m": lambda h: {"kind": "step", "height_m": h},
    "irregular_amplitude_m": lambda h: {"kind": "irregular", "amplitude_m": h},
}


def robot_scale() -> dict:
    from walknet_sim.firmware import Firmware

    cfg = Firmware().config("L1")
    return {"leg_length_m": float(sum(cfg["geometry"]["seg_len"])),
            "stance_height_m": float(cfg["movement"]["stance_height"])}


def passed(r: dict, terrain: dict) -> bool:
    """No fall, and the body got past the feature (irregular ground: walked 1 m)."""
    if r.get("error") or r.get("falls"):
        return False
    dist = r.get("body_distance_m") or 0.0
    if terrain["kind"] == "irregular":
        return dist >= 1.0
    far = 0.5 + (0.15 if terrain["kind"] == "obstacle" else 0.0)
    return dist >= far + 0.40  # body length (geometry.BodyGeometry)


def sweeps(base: dict, ex: dict) -> list[tuple[int, dict]]:
    """One sweep per seed: the seed is the start stand's and the terrain's (the bumps of
    irregular ground), so that the runs of one obstacle or step height differ by their start."""
    out = []
    for seed in ex["seeds"]:
        terrains = [dict(make(h), seed=seed) for key, make in KINDS.items() for h in ex.get(key, [])]
        out.append((seed, {"base": dict(copy.deepcopy(base), start={"seed": seed}), "grid": {"terrain": terrains}}))
    return out


def main() -> int:
    args = common.parser(NAME, __doc__).parse_args()
    t0 = time.perf_counter()
    path = common.sweep_path(NAME, args.quick)
    spec = common.sweep_spec(NAME, args.quick, args.timing, args.controller, args.addition, args.without)
    base, ex = spec["base"], spec["experiment"]
    from walknet_sim.sweep import Sweep

    label, rows = {}, []
    for seed, sweep in sweeps(base, ex):
        for rid, settings, _ in Sweep(sweep).runs:
            label[rid] = settings["terrain"]
        rows += common.run(sweep, args.out / f"runs-seed{seed}", args, source=f"{path.name}, seed {seed}")
    scale = robot_scale()
    results: dict = {"scale": scale, "kinds": {}}
    table_rows = []
    for key, make in KINDS.items():
        heights = ex.get(key, [])
        per_h = []
        for h in heights:
            rs = [r for r in rows if label[r["run_id"]] == dict(make(h), seed=label[r["run_id"]]["seed"])]
            ok = [passed(r, label[r["run_id"]]) for r in rs]
            per_h.append({"height_m": h, "runs": len(rs), "passed": int(sum(ok)),
                          "falls": int(sum(1 for r in rs if r.get("falls"))),
                          "hanging_swing_s": max((r.get("hanging_swing_s") or 0.0) for r in rs) if rs else None,
                          "body_distance_m": common.stats(r.get("body_distance_m") for r in rs)["mean"],
                          "touchdown_ground_max_m": max((r.get("touchdown_ground_max_m") or 0.0) for r in rs) if rs else None})
        largest = _largest_held(per_h, 1.0)
        half = _largest_held(per_h, 0.5)
        first_fail = next((d["height_m"] for d in per_h if d["passed"] < d["runs"]), None)
        some = max((d["height_m"] for d in per_h if d["passed"]), default=None)
        results["kinds"][key] = {"heights": per_h, "largest_passed_m": largest, "first_failure_m": first_fail,
                                 "largest_passed_by_half_m": half, "largest_passed_by_some_seed_m": some}
        table_rows.append([key.replace("_m", "").replace("_", " "), common.fmt(largest, "{:.3f}"),
                           common.fmt(None if largest is None else largest / scale["leg_length_m"], "{:.2f}"),
                           common.fmt(None if largest is None else largest / scale["stance_height_m"], "{:.2f}"),
                           common.fmt(next((d["touchdown_ground_max_m"] for d in per_h if d["height_m"] == largest),
                                           None), "{:.3f}"),
                           common.fmt(first_fail, "{:.3f}"),
                           _seeds_at(per_h, first_fail), common.fmt(half, "{:.3f}"), common.fmt(some, "{:.3f}"),
                           common.fmt(max((d["hanging_swing_s"] or 0) for d in per_h) if per_h else None, "{:.2f}")])
    _figure(results, args.out / "ground.png")
    table = common.md_table(["feature", "largest passed by every seed (m)", "/ leg length", "/ stance height",
                             "the feet met there (m)", "first failure (m)", "seeds passed there", "largest passed by half the seeds (m)",
                             "largest passed by some seed (m)",
                             "longest hanging swing (s)"], table_rows)
    table += f"\n{len(ex['seeds'])} seeds per height (start stand and bumps), {len(rows)} runs.\n"
    common.write(args.out, NAME, results, table, t0)
    return 0


def _largest_held(per_h: list, share: float):
    """The largest height at which, and at every lower one, at least this share of the seeds
    passed (None if the lowest already fails)."""
    largest = None
    for d in per_h:
        if d["runs"] and d["passed"] >= share * d["runs"]:
            largest = d["height_m"]
        else:
            break
    return largest


def _seeds_at(per_h: list, height) -> str:
    """'k of n' seeds passed at the given height ('-' when none failed)."""
    d = next((d for d in per_h if d["height_m"] == height), None)
    return "-" if d is None else f"{d['passed']} of {d['runs']}"


def _figure(results: dict, path: Path) -> None:
    plt = common.pyplot()

    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    for key, d in results["kinds"].items():
        hs = [x["height_m"] * 1000 for x in d["heights"]]
        share = [x["passed"] / x["runs"] if x["runs"] else np.nan for x in d["heights"]]
        ax.plot(hs, share, marker="o", label=key.replace("_m", "").replace("_", " "))
    ax.axvline(results["scale"]["stance_height_m"] * 1000, color="#999999", ls=":", lw=1)
    ax.text(results["scale"]["stance_height_m"] * 1000, 0.75, " stance height", color="#777777", fontsize=8)
    ax.set_xlabel("height / amplitude (mm)")
    ax.set_ylabel("share of seeds passed (no fall, past it)")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=8)
    seeds = max((x["runs"] for d in results["kinds"].values() for x in d["heights"]), default=0)
    ax.set_title(f"Ground: obstacles, steps, irregular ground at 0.12 m/s ({seeds} seeds per height)")
    common.save_figure(fig, path)


if __name__ == "__main__":
    sys.exit(main())
