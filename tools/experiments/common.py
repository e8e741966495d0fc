"""What every experiment script shares: its command line, running its sweep through the
sweep engine (host_sim/walknet_sim/sweep.py, the same as `walknet-sim sweep`), and writing
results.json / table.md beside its figure.

    <experiment>.py [--out DIR] [--quick] [--workers N] [--engine local|dask] [--scheduler ADDR]

Each experiment's sweep file is tools/experiments/<name>.toml; --quick uses
tools/experiments/<name>.quick.toml, a smaller grid of the same experiment.
"""
from __future__ import annotations

import argparse
import json
import math
import time
import tomllib
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


TIMINGS = ("realistic", "stress", "lockstep")
"""The clock settings an experiment runs at (docs/timing.md): realistic (the default: random
phases, +-50 ppm, 200 us jitter), stress (random phases, +-20,000 ppm, 1,000 us jitter) and
lockstep (one tick for all nodes, the loop of every result before the nodes had clocks)."""


def timing_table(setting: str) -> dict:
    from walknet_sim import timing

    if setting == "lockstep":
        return {"mode": "lockstep"}
    return dict(mode="async", **(timing.REALISTIC if setting == "realistic" else timing.STRESS))


def parser(name: str, doc: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=f"{name}.py", description=doc.strip().split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "experiments" / name)
    ap.add_argument("--timing", choices=TIMINGS, default="realistic",
                    help="the nodes' clocks (default realistic; docs/timing.md)")
    ap.add_argument("--quick", action="store_true", help="the reduced sweep (<name>.quick.toml)")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--engine", choices=("local", "dask"), default="local")
    ap.add_argument("--scheduler", help="Dask scheduler address (with --engine dask)")
    return ap


def sweep_path(name: str, quick: bool) -> Path:
    """tools/experiments/<name>.toml, or <name>.quick.toml with --quick."""
    return HERE / (f"{name}.quick.toml" if quick else f"{name}.toml")


def sweep_spec(name: str, quick: bool, timing: str = "realistic") -> dict:
    """The experiment's sweep, its base at the clock setting `timing` (a [timing] key the
    sweep file sets itself wins)."""
    spec = tomllib.loads(sweep_path(name, quick).read_text())
    base = spec.setdefault("base", {})
    base["timing"] = dict(timing_table(timing), **base.get("timing", {}))
    return spec


def run(spec: dict, out: Path, args: argparse.Namespace, source: str) -> list[dict]:
    """Run a sweep (dict as in a sweep file) into out/; returns its rows."""
    from walknet_sim.sweep import Sweep, run_sweep

    sweep = Sweep(spec, source=source)
    rows = run_sweep(sweep, out, workers=args.workers, engine=args.engine, scheduler=args.scheduler,
                     progress=False)
    wanted = {rid for rid, _, _ in sweep.runs}
    return [r for r in rows if r["run_id"] in wanted]


def finite(values: Iterable[Any]) -> np.ndarray:
    a = np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    return a[np.isfinite(a)]


def stats(values: Iterable[Any]) -> dict[str, Any]:
    a = finite(values)
    if a.size == 0:
        return {"n": 0, "mean": None, "sd": None, "min": None, "max": None}
    return {"n": int(a.size), "mean": float(a.mean()), "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0,
            "min": float(a.min()), "max": float(a.max())}


def fmt(v: Any, spec: str = "{:.3f}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return spec.format(v)


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write(out: Path, name: str, results: dict, table: str, t0: float) -> None:
    out.mkdir(parents=True, exist_ok=True)
    results = dict(results, experiment=name, wall_time_s=round(time.perf_counter() - t0, 1))
    (out / "results.json").write_text(json.dumps(results, indent=2, sort_keys=True, default=float) + "\n")
    (out / "table.md").write_text(table)
    print(table)
    print(f"{name}: {out / 'results.json'}, {out / 'table.md'} ({results['wall_time_s']} s)")


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend (experiments run without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path) -> None:
    """Every experiment's figure: laid out, 110 dpi PNG, closed."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
