#!/usr/bin/env python3
"""A small speed sweep through the Python API: duty factor against speed.

    .venv/bin/python examples/speed_sweep.py [--out DIR] [--workers 2]

Four speeds, 4 simulated seconds each, on the local cores (walknet_sim.sweep, as
`walknet-sim sweep` runs it); the table results.parquet read back with pandas; the mean duty
factor (stance share of a step cycle) plotted against the speed command into
DIR/duty_factor.png. About 10-20 s on two cores (most of it starting the workers).
"""
import argparse
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from walknet_sim.sweep import Sweep, run_sweep  # noqa: E402

SPEEDS = [0.05, 0.10, 0.15, 0.20]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="sweep directory (default: a temporary one)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="walknet-sweep-"))

    # The same dict as a sweep file's [base] and [grid] tables (docs/sweeps.md).
    sweep = Sweep({"base": {"duration_s": 4.0, "output": {"settle_s": 1.0}},
                   "grid": {"speed_mps": SPEEDS}})
    run_sweep(sweep, out, workers=args.workers, progress=False)

    df = pd.read_parquet(out / "results.parquet")        # one row per run
    df = df[df["error"].isna() | (df["error"] == "")].sort_values("speed_mps")
    print(df[["speed_mps", "mean_body_speed_mps", "mean_duty_factor", "gait_fractions.tripod"]]
          .to_string(index=False, float_format=lambda v: f"{v:.3f}"))

    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(df["speed_mps"], df["mean_duty_factor"], "o-")
    ax.set_xlabel("speed command (m/s)")
    ax.set_ylabel("mean duty factor")
    ax.set_title("Duty factor against speed (4 s per speed)", fontsize=10)
    ax.grid(color="0.9")
    fig.tight_layout()
    fig.savefig(out / "duty_factor.png", dpi=100)
    print(f"figure: {out / 'duty_factor.png'}")


if __name__ == "__main__":
    main()
