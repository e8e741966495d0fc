#!/usr/bin/env python3
"""Experiment: the gait against speed, start and terrain, as a Markdown table.

    experiment_gaits.py [--speeds 0.05,0.12,0.25] [--starts default] [--terrains flat]
                        [--duration 60] [--settle 10] [--out out/experiments]

Every combination is one simulator run (six firmware agents, Box2D, the bus); the gait
measures leave out the first --settle seconds. A sweep, not a test: minutes of CPU for a
large grid. Prints one row per run and writes each run directory under --out.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

from walknet_sim import analysis, scenario
from walknet_sim.simulation import run_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", default="0.05,0.12,0.25")
    ap.add_argument("--starts", default="default")
    ap.add_argument("--terrains", default="flat")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--settle", type=float, default=10.0)
    ap.add_argument("--out", type=Path, default=Path("out/experiments"))
    args = ap.parse_args()
    speeds = [float(v) for v in args.speeds.split(",")]
    print("| terrain | start | v cmd m/s | body m/s | falls | swing s | stance s | duty | tripod | "
          "tetrapod | wave | all down | other | tripod strength | contra phase L1/R1 L2/R2 L3/R3 |")
    print("|" + "---|" * 15)
    for terrain, start, v in itertools.product(args.terrains.split(","), args.starts.split(","), speeds):
        sc = scenario.from_dict({"speed_mps": v, "duration_s": args.duration, "terrain": {"kind": terrain},
                                 "start": {"mode": start}, "output": {"video": False}})
        out = args.out / f"{terrain}_{start}_{v:.3f}"
        s = run_scenario(sc, out, pictures=False)
        m = analysis.metrics_from_trace(out, skip_s=args.settle)
        g = m["gait_fractions"]
        ph = " ".join(f"{p['phase']:.2f}" if p["phase"] is not None else "-"
                      for p in m["phase_contralateral"].values())
        strength = m["tripod_coordination_strength"]
        print(f"| {terrain} | {start} | {v:.3f} | {m['mean_body_speed_mps']:.3f} | {s['falls']} | "
              f"{m['mean_swing_duration_s']:.3f} | {m['mean_stance_duration_s']:.3f} | "
              f"{m['mean_duty_factor']:.2f} | {g['tripod']:.2f} | {g['tetrapod']:.2f} | {g['wave']:.2f} | "
              f"{g['all_down']:.2f} | {g['other']:.2f} | {strength if strength is not None else 0:.2f} | {ph} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
