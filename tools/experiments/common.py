"""What every experiment script shares: its command line, running its sweep through the
sweep engine (host_sim/walknet_sim/sweep.py, the same as `walknet-sim sweep`), and writing
results.json / table.md beside its figure.

    <experiment>.py [--out DIR] [--quick] [--timing realistic|stress|lockstep]
                    [--controller defaults|paper] [--workers N] [--engine local|dask] [--scheduler ADDR]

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


CONTROLLERS = ("defaults", "paper")
"""The controllers an experiment runs (the [controller] presets of host_sim/walknet_sim/controller.py)."""


def additions() -> list[str]:
    """The additions to the paper: the fields of wn_config_t in which the defaults and the
    paper's preset differ (wn_config_default and wn_config_paper, firmware/core/config.c), for
    any leg. Read from the firmware, so that they are listed in config.c alone."""
    from walknet_sim.controller import flatten
    from walknet_sim.firmware import LEGS, Firmware

    fw = Firmware()
    out = set()
    for leg in LEGS:
        d, p = flatten(fw.config(leg)), flatten(fw.config(leg, "paper"))
        out |= {k for k in d if d[k] != p[k]}
    return sorted(out)


def addition_table(field: str, without: bool = False) -> dict:
    """A [controller] table: the paper's preset with `field` at each leg's default value, or
    (without) the defaults with `field` at the paper's value."""
    import sys

    from walknet_sim.controller import flatten
    from walknet_sim.firmware import LEGS, Firmware

    if field not in additions():  # one line and exit 2, as for any other bad flag
        print(f"{'--without' if without else '--addition'} {field}: not an addition "
              f"(known: {', '.join(additions())})", file=sys.stderr)
        sys.exit(2)
    fw = Firmware()
    group, name = field.split(".")
    if without:
        return {leg: {group: {name: flatten(fw.config(leg, "paper"))[field]}} for leg in LEGS}
    return {"preset": "paper", **{leg: {group: {name: flatten(fw.config(leg))[field]}} for leg in LEGS}}


def timing_table(setting: str) -> dict:
    from walknet_sim import timing

    if setting == "lockstep":
        return {"mode": "lockstep"}
    return dict(mode="async", **(timing.REALISTIC if setting == "realistic" else timing.STRESS))


def parser(name: str, doc: str, reads_experiments: bool = False) -> argparse.ArgumentParser:
    """The command line of an experiment; reads_experiments: it reads the results of others
    (experiments 7 and 8: --experiments DIR)."""
    ap = argparse.ArgumentParser(prog=f"{name}.py", description=doc.strip().split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "experiments" / name)
    if reads_experiments:
        ap.add_argument("--experiments", type=Path, default=ROOT / "out" / "experiments",
                        help="where make experiments wrote its results (default out/experiments)")
    ap.add_argument("--timing", choices=TIMINGS, default="realistic",
                    help="the nodes' clocks (default realistic; docs/timing.md)")
    ap.add_argument("--controller", choices=CONTROLLERS, default="defaults",
                    help="the leg controller: defaults, or paper (the paper's rules alone, [controller] "
                    "preset = \"paper\"; docs/firmware.md section 3)")
    ap.add_argument("--addition", metavar="FIELD",
                    help="the paper's rules plus this one addition (a field of additions(), e.g. "
                    "coordination.r1_yield, at its default value): experiment 8")
    ap.add_argument("--without", metavar="FIELD",
                    help="the defaults without this one addition (the field at the paper's value): experiment 8")
    ap.add_argument("--quick", action="store_true", help="the reduced sweep (<name>.quick.toml)")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--engine", choices=("local", "dask"), default="local")
    ap.add_argument("--scheduler", help="Dask scheduler address (with --engine dask)")
    return ap


def sweep_path(name: str, quick: bool) -> Path:
    """tools/experiments/<name>.toml, or <name>.quick.toml with --quick."""
    return HERE / (f"{name}.quick.toml" if quick else f"{name}.toml")


def sweep_spec(name: str, quick: bool, timing: str = "realistic", controller: str = "defaults",
               addition: str | None = None, without: str | None = None) -> dict:
    """The experiment's sweep, its base at the clock setting `timing` (a [timing] key the
    sweep file sets itself wins) and with the controller preset `controller` (or, with
    `addition`, the paper's preset plus that one addition; with `without`, the defaults less
    that one)."""
    spec = tomllib.loads(sweep_path(name, quick).read_text())
    base = spec.setdefault("base", {})
    base["timing"] = dict(timing_table(timing), **base.get("timing", {}))
    if addition is not None:
        base["controller"] = addition_table(addition)
    elif without is not None:
        base["controller"] = addition_table(without, without=True)
    elif controller != "defaults":
        base["controller"] = dict(base.get("controller", {}), preset=controller)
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


# ---------------------------------------------------------------------------------------------
# The goals of experiments 2-5 side by side (experiment 7: clocks; experiment 8: controllers)
# ---------------------------------------------------------------------------------------------

GAIT_CLASSES = ("wave", "tetrapod", "tripod")


def goal_rows(cols: dict[str, dict], ref: str, devs: dict | None = None) -> list[tuple[str, str, list[str]]]:
    """The goal measures of experiments 2-5 for each column: (kind, measure, cells), kind one
    of starts, held, gait, ground. cols[label] holds the results.json of "starts",
    "perturbation", "gait_speed" and "ground" (None: not measured, a '-'). The gait rows give
    every other column's largest deviation from column `ref` (its shares and phases; also put
    into devs[f"{label}:{speed}"])."""
    rows = []
    labels = list(cols)

    def cell_of(label, name, pick, fmt_cell):
        d = pick((cols[label].get(name) or {}))
        return "-" if d is None else fmt_cell(d)

    def fmt_start(d):
        return f"{d['regular_within_5_without_fall']}/{d['starts']} ({100 * d['share']:.1f} %), falls {d['falls']}"

    def fmt_held(d):
        within3 = sum(n for k, n in d["histogram"].items() if k != "None" and int(k) <= 3)
        return (f"{d['within_goal']}/{d['runs']} within 2, {within3} within 3, "
                f"max {fmt(d['recovery_steps']['max'], '{:.0f}')}, falls {d['falls']}")

    def fmt_ground(d):
        return (f"{fmt(_mm(d['largest_passed_m']), '{:.0f}')} mm "
                f"(half {fmt(_mm(d['largest_passed_by_half_m']), '{:.0f}')} mm)")

    speeds = sorted({v for c in cols.values() if c.get("starts") for v in c["starts"]["speeds"]}, key=float)
    for v in speeds:
        rows.append(("starts", f"starts {float(v):.2f} m/s regular <= 5 steps",
                     [cell_of(lb, "starts", lambda r: r.get("speeds", {}).get(v), fmt_start) for lb in labels]))
    speeds = sorted({v for c in cols.values() if c.get("perturbation") for v in c["perturbation"]["by_speed"]},
                    key=float)
    for v in speeds:
        rows.append(("held", f"held legs {float(v):.2f} m/s",
                     [cell_of(lb, "perturbation", lambda r: r.get("by_speed", {}).get(v), fmt_held) for lb in labels]))
    gref = ((cols[ref].get("gait_speed") or {}).get("speeds", {}))
    for v in sorted({v for c in cols.values() if c.get("gait_speed") for v in c["gait_speed"]["speeds"]}, key=float):
        cells = []
        for lb in labels:
            d = (cols[lb].get("gait_speed") or {}).get("speeds", {}).get(v)
            if d is None:
                cells.append("-")
                continue
            shares = " / ".join(f"{d['gait_fractions'][c]['mean']:.2f}" for c in GAIT_CLASSES)
            if lb == ref or v not in gref:
                cells.append(shares)
                continue
            dev = max(abs(d["gait_fractions"][c]["mean"] - gref[v]["gait_fractions"][c]["mean"])
                      for c in GAIT_CLASSES)
            pdev = phase_dev(d, gref[v])
            if devs is not None:
                devs[f"{lb}:{v}"] = {"share_dev": dev, "phase_dev": pdev}
            cells.append(f"{shares} (shares dev {dev:.2f}, phases dev {fmt(pdev, '{:.2f}')})")
        rows.append(("gait", f"gait {float(v):.2f} m/s: wave / tetrapod / tripod", cells))
    kinds = sorted({k for c in cols.values() if c.get("ground") for k in c["ground"]["kinds"]})
    for k in kinds:
        rows.append(("ground", f"ground {k.replace('_m', '').replace('_', ' ')}: every start",
                     [cell_of(lb, "ground", lambda r: r.get("kinds", {}).get(k), fmt_ground) for lb in labels]))
    return rows


def _mm(v):
    return None if v is None else 1000.0 * v


def phase_dev(d: dict, ref: dict):
    """The largest circular difference of the mean phases (every pair of experiment 2)."""
    worst = None
    for pair, e in (ref.get("phases") or {}).items():
        a, b = (d.get("phases") or {}).get(pair, {}).get("mean"), e.get("mean")
        if a is None or b is None:
            continue
        x = (a - b) % 1.0
        x = min(x, 1.0 - x)
        worst = x if worst is None else max(worst, x)
    return worst
