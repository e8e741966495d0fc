#!/usr/bin/env python3
"""Benchmark of the simulator: real-time factor of the default scenario and the cost of
the harness over the physics alone, measured in one process.

    bench_sim.py OUT.json [--duration S] [--repeat N]

real_time_factor: simulated time / wall time of the default scenario (flat, 0.12 m/s, six
firmware nodes on the lockstep bus, can.log and trace.csv written, no pictures, no video).
sim_async_real_time_factor: the same with [timing] mode = "async" (each node on its own
clock, the bus in microseconds, the physics stepped one step at a time; timing.py), run in
the same repeats, interleaved with the lockstep run so that both meet the same load;
async_over_lockstep is their ratio (target >= 0.7, docs/timing.md).
harness_over_physics: wall time of that run / wall time of stepping the same world (same
plant, same start) through the same joint targets, replayed open loop from the run's
trace, with no controller, bus or logging (so both walk with the same contacts). Each figure is the best of N repeats (the least disturbed by other load).
Targets (docs/simulator.md): real_time_factor >= 20, harness_over_physics <= 1.5.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

from walknet_sim import analysis, scenario
from walknet_sim.simulation import Run


def physics_only(run: Run, targets) -> float:
    """Step the same world (same plant, same start) through the joint targets that the
    controller gave in the full run, replayed open loop: the same walking contacts, no
    controller, no bus, no logging."""
    plant, dt = run.plant, run.period_s
    per_tick = [targets[:, :, k] for k in range(targets.shape[2])]
    t0 = time.perf_counter()
    for q in per_tick:
        plant.set_targets(q)
        plant.step(dt)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    base = {"duration_s": args.duration, "output": {"video": False}}
    sc = scenario.from_dict(dict(base, timing={"mode": "lockstep"}))
    sc_async = scenario.from_dict(dict(base, timing={"mode": "async"}))
    full, phys, asyn = [], [], []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            ra = Run(sc_async, Path(tmp) / "async")
            t0 = time.perf_counter()
            summary_async = ra.run()
            asyn.append(time.perf_counter() - t0)
            ra.plant.close()
            r = Run(sc, Path(tmp) / "full")
            t0 = time.perf_counter()
            summary = r.run()
            full.append(time.perf_counter() - t0)
            r.plant.close()
            targets = analysis.as_series(Path(tmp) / "full").q_target
            r2 = Run(sc, Path(tmp) / "physics")
            r2.net.close()  # the replay needs the plant only
            if r2.faults is not None:
                r2.faults.close()
            phys.append(physics_only(r2, targets))
            r2.plant.close()
    result = {
        "scenario": "default (flat, 0.12 m/s, default start; lockstep and async)",
        "sim_time_s": args.duration,
        "repeats": args.repeat,
        "full_run_wall_s": min(full),
        "physics_only_wall_s": min(phys),
        "real_time_factor": args.duration / min(full),
        "async_run_wall_s": min(asyn),
        "sim_async_real_time_factor": args.duration / min(asyn),
        "async_over_lockstep": min(full) / min(asyn),
        "async_falls": summary_async["falls"],
        "physics_real_time_factor": args.duration / min(phys),
        "harness_over_physics": min(full) / min(phys),
        "falls": summary["falls"],
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    for k in ("real_time_factor", "sim_async_real_time_factor", "async_over_lockstep",
              "harness_over_physics", "physics_real_time_factor", "full_run_wall_s",
              "async_run_wall_s", "physics_only_wall_s"):
        print(f"{k:26s} {result[k]:.3f}")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
