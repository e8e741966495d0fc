#!/usr/bin/env python3
"""Run a scenario given as a dict (the same keys as a scenario file) and print the gait measures.

    .venv/bin/python examples/run_from_dict.py [--speed 0.15] [--duration 6] [--out DIR]

Writes a run directory (can.log, trace.csv, summary.json, ...; no pictures) and prints the
figures of its summary.json. About 1 s for 6 simulated seconds.
"""
import argparse
import tempfile
from pathlib import Path

from walknet_sim import scenario, simulation


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=0.15, help="speed command, m/s")
    ap.add_argument("--duration", type=float, default=6.0, help="simulated time, s")
    ap.add_argument("--out", type=Path, help="run directory (default: a temporary one)")
    args = ap.parse_args(argv)

    # Any scenario key of docs/simulator.md section 6; a bad key raises ScenarioError naming it.
    sc = scenario.from_dict({
        "speed_mps": args.speed,
        "duration_s": args.duration,
        "terrain": {"kind": "flat"},
        "start": {"mode": "random", "seed": 1},
        "output": {"settle_s": 1.0},       # the gait measures skip the first second
    })
    out = args.out or Path(tempfile.mkdtemp(prefix="walknet-"))
    summary = simulation.run_scenario(sc, out, pictures=False)   # the dict of summary.json
    if summary["error"]:
        raise SystemExit(f"the run failed: {summary['error']}")

    print(f"run directory: {out}")
    print(f"speed command: {summary['speed_command_mps']:.3f} m/s, "
          f"mean body speed: {summary['mean_body_speed_mps']:.3f} m/s")
    print(f"mean duty factor: {summary['mean_duty_factor']:.3f}")
    print(f"mean swing: {summary['mean_swing_duration_s']:.3f} s, "
          f"mean stance: {summary['mean_stance_duration_s']:.3f} s, "
          f"mean period: {summary['mean_period_s']:.3f} s")
    print("gait fractions: " + ", ".join(f"{k} {v:.2f}" for k, v in summary["gait_fractions"].items()))
    print(f"tripod coordination strength: {summary['tripod_coordination_strength']:.2f}")
    print("steps per leg: " + " ".join(f"{k}:{v}" for k, v in summary["steps_per_leg"].items()))
    print(f"falls: {summary['falls']}")


if __name__ == "__main__":
    main()
