#!/usr/bin/env python3
"""Speed of the Box2D plant alone, in lockstep at the control rate (100 Hz).

Scenarios: standing in the rest posture, and the open-loop tripod gait on flat and on
irregular ground (targets computed each tick, as a controller would send them; their
cost is measured separately and excluded). Prints a table and writes JSON:

    .venv/bin/python tools/bench_plant.py build/bench/plant.json [--seconds 20]

Target: real_time_factor >= 35 for the plant (the whole simulator must reach 20).
"""

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from walknet_sim.geometry import RobotGeometry
from walknet_sim.plant import Plant
from walknet_sim.scripted_gait import tripod_targets
from walknet_sim.terrain import make_terrain

DT = 0.01


def bench(name, terrain, gait, seconds):
    g = RobotGeometry()
    ticks = int(round(seconds / DT))
    # Targets are precomputed so that only the plant is timed.
    targets = [tripod_targets(k * DT, g) if gait else [leg.q_rest for leg in g.legs]
               for k in range(ticks)]
    p = Plant(geometry=g, terrain=terrain, q_init=targets[0])
    t0 = time.perf_counter()
    for k in range(ticks):
        p.set_targets(targets[k])
        p.step(DT)
        p.joint_angles()
        p.ground_contact()
        p.body_pose()
    wall = time.perf_counter() - t0
    rep = p.report()
    x = p.body_pose()[0]
    p.close()
    return {
        "scenario": name,
        "sim_time_s": rep["sim_time_s"],
        "wall_time_s": wall,
        "real_time_factor": rep["sim_time_s"] / wall,
        "us_per_control_tick": wall / ticks * 1e6,
        "body_distance_m": x,
        "falls": rep["falls"],
        "max_joint_separation_m": rep["max_joint_separation_m"],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", help="JSON file to write")
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per scenario")
    a = ap.parse_args(argv)
    runs = [
        bench("stand_flat", make_terrain("flat"), False, a.seconds),
        bench("tripod_flat", make_terrain("flat"), True, a.seconds),
        bench("tripod_irregular", make_terrain("irregular", seed=1, amplitude=0.01), True, a.seconds),
    ]
    ph = Plant().physics
    result = {
        "physics_rate_hz": ph.rate_hz,
        "substeps": ph.substeps,
        "control_period_s": DT,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "scenarios": runs,
        # the headline figure: the gait on flat ground, what a walking run looks like
        "real_time_factor": next(r for r in runs if r["scenario"] == "tripod_flat")["real_time_factor"],
        "target_real_time_factor": 35.0,
    }
    for r in runs:
        print(f"{r['scenario']:18s} {r['real_time_factor']:6.1f}x real time  "
              f"{r['us_per_control_tick']:6.1f} us/tick  falls {r['falls']}  "
              f"max joint separation {r['max_joint_separation_m'] * 1000:.2f} mm")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")
    if result["real_time_factor"] < result["target_real_time_factor"]:
        # a benchmark reports; it does not fail the build (targets are not tests)
        print(f"below the target of {result['target_real_time_factor']:.0f}x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
