#!/usr/bin/env python3
"""Load a run's trace.csv with pandas and plot one leg's foot x over time, swing shaded.

    .venv/bin/python examples/plot_foot_x.py RUN_DIR [--leg R2] [--out foot_x.png]

RUN_DIR is what `walknet-sim run` or examples/run_from_dict.py wrote. trace.csv has one row
per leg per control tick (docs/simulator.md section 8); foot_x_m is the foot relative to the
hip in the body frame, pep_m and aep_m the thresholds the leg used.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--leg", default="R2", choices=["L1", "L2", "L3", "R1", "R2", "R3"])
    ap.add_argument("--out", type=Path, help="the figure (default RUN_DIR/foot_x_<leg>.png)")
    args = ap.parse_args(argv)

    trace = pd.read_csv(args.run_dir / "trace.csv")
    leg = trace[trace["leg"] == args.leg]
    # the same table with one column per leg: trace.pivot(index="t_s", columns="leg", values="foot_x_m")

    fig, ax = plt.subplots(figsize=(8, 3))
    swing = leg["swing"].to_numpy().astype(bool)
    t = leg["t_s"].to_numpy()
    ax.fill_between(t, 0, 1, where=swing, color="0.88", lw=0, transform=ax.get_xaxis_transform(),
                    label="return stroke (swing)")
    ax.plot(t, 1000 * leg["foot_x_m"], label="foot x")
    ax.plot(t, 1000 * leg["pep_m"], "--", lw=0.9, label="PEP")
    ax.plot(t, 1000 * leg["aep_m"], "--", lw=0.9, label="AEP")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{args.leg} foot x (mm)")
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4, fontsize=8, frameon=False)
    fig.tight_layout()
    out = args.out or args.run_dir / f"foot_x_{args.leg}.png"
    fig.savefig(out, dpi=100)

    steps = int((~swing[:-1] & swing[1:]).sum())
    print(f"{args.leg} over the whole run: {len(leg)} ticks, {steps} lift-offs, foot x from "
          f"{1000 * leg['foot_x_m'].min():.1f} to {1000 * leg['foot_x_m'].max():.1f} mm, "
          f"swing {100 * swing.mean():.0f} % of the ticks")
    print(f"figure: {out}")


if __name__ == "__main__":
    main()
