#!/usr/bin/env python3
"""Benchmark of the sweep engine: what a sweep costs per worker and how it scales here.

    bench_sweep.py OUT.json [--runs N] [--duration S] [--workers 1,2]

The same sweep (N = 12 runs of the default scenario, S = 20 simulated seconds each, seeds 1..N, no
pictures) on the local process pool with 1 and with 2 workers (and on a local Dask
cluster of 2 workers), each into a fresh directory. Figures: simulated seconds per wall
second in all and per worker, the speed-up from 1 to 2 workers, the cost of one run, and
what a 10,000-run study of 10 s runs takes at the measured rate. The wall time includes
starting the workers (about a second each with spawn), as a real sweep pays it.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from walknet_sim.sweep import Sweep, run_sweep


def measure(runs: int, duration: float, workers: int, engine: str) -> dict:
    spec = {"base": {"duration_s": duration, "output": {"video": False}},
            "grid": {"start.seed": list(range(1, runs + 1))}}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rows = run_sweep(Sweep(spec), Path(tmp), workers=workers, engine=engine, progress=False)
        wall = time.perf_counter() - t0
    failed = sum(1 for r in rows if r.get("error"))
    sim = sum(r.get("sim_time_s") or 0.0 for r in rows)
    return {"engine": engine, "workers": workers, "runs": runs, "failed": failed, "wall_s": round(wall, 2),
            "sim_s": round(sim, 1), "sim_s_per_wall_s": round(sim / wall, 2),
            "sim_s_per_wall_s_per_worker": round(sim / wall / workers, 2),
            "wall_s_per_run": round(wall / runs, 3)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--workers", default="1,2")
    args = ap.parse_args()
    results = [measure(args.runs, args.duration, int(w), "local") for w in args.workers.split(",")]
    results.append(measure(args.runs, args.duration, 2, "dask"))
    one = next(r for r in results if r["workers"] == 1 and r["engine"] == "local")
    two = next((r for r in results if r["workers"] == 2 and r["engine"] == "local"), one)
    study_sim_s = 10_000 * 10.0
    out = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_avg_1min": os.getloadavg()[0]},
        "measurements": results,
        "sweep_sim_s_per_wall_s_per_worker": one["sim_s_per_wall_s_per_worker"],
        "sweep_speedup_1_to_2_workers": round(one["wall_s"] / two["wall_s"], 2),
        "study_10000_runs_of_10s_hours_here": round(study_sim_s / two["sim_s_per_wall_s"] / 3600, 2),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    for r in results:
        print(f"{r['engine']:5s} {r['workers']} worker(s): {r['runs']} runs x {args.duration:g} s in {r['wall_s']} s "
              f"-> {r['sim_s_per_wall_s']} simulated s per wall s ({r['sim_s_per_wall_s_per_worker']} per worker)")
    print(f"speed-up 1 -> 2 workers: {out['sweep_speedup_1_to_2_workers']}x; a 10,000-run study of 10 s runs: "
          f"{out['study_10000_runs_of_10s_hours_here']} h here (load average {out['machine']['load_avg_1min']:.1f})")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
