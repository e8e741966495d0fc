#!/usr/bin/env python3
"""Experiment 6: where does coordination hold? Two coordination gains on a grid.

The contralateral rule 2 gain (coordination.r2_contra) and the contralateral rule 3 shift
(coordination.r3_contra) of every leg, set through the scenario's [controller] table, at a
fast speed from random starts: the tripod coordination strength (after the start
transient), the share of runs regular within 5 steps and the falls, as heat maps. The grid
runs twice: with the contralateral rule 1 of the defaults (coordination.r1_contra, an
addition to the paper) and without it (0: the paper's contralateral rules 2 and 3 alone).
The firmware's defaults are marked. Writes results.json, table.md and param_map.png.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

NAME = "param_map"
X, Y = "controller.coordination.r2_contra", "controller.coordination.r3_contra"
R1 = "controller.coordination.r1_contra"  # one map per value


def _map(rows: list[dict], xs, ys, r1: float) -> dict:
    """The cells of one map: tripod strength, share regular within 5 steps, falls."""
    tcs = np.full((len(ys), len(xs)), np.nan)
    regular = np.full_like(tcs, np.nan)
    falls = np.zeros_like(tcs)
    cells = []
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            rs = [r for r in rows if r[X] == x and r[Y] == y and r[R1] == r1]
            tcs[i, j] = common.stats(r.get("tripod_coordination_strength") for r in rs)["mean"] or np.nan
            ok = [r for r in rs if r.get("steps_to_regular") is not None and r["steps_to_regular"] <= 5]
            regular[i, j] = len(ok) / len(rs) if rs else np.nan
            falls[i, j] = sum(1 for r in rs if r.get("falls"))
            cells.append({"r1_contra": r1, "r2_contra": x, "r3_contra": y, "runs": len(rs),
                          "tripod_coordination_strength": tcs[i, j], "regular_within_5": regular[i, j],
                          "falls": int(falls[i, j])})
    return {"r1_contra": r1, "tcs": tcs, "regular": regular, "falls": falls, "cells": cells,
            "runs": sum(c["runs"] for c in cells)}


def _falls(m: dict) -> str:
    """The map's falls in words (a cell with a fall is marked in the figure and the table)."""
    n = int(m["falls"].sum())
    return f"falls in {n} of {m['runs']} runs" if n else f"no fall in its {m['runs']} runs"


def _label(r1: float) -> str:
    return (f"with the contralateral rule 1 (r1_contra = {r1:g} m)" if r1
            else "the paper's contralateral rules alone (r1_contra = 0)")


def main() -> int:
    args = common.parser(NAME, __doc__).parse_args()
    t0 = time.perf_counter()
    spec = common.sweep_spec(NAME, args.quick, args.timing, args.controller, args.addition, args.without)
    rows = common.run(spec, args.out / "runs", args, source=f"{NAME}.toml")
    xs, ys, r1s = spec["grid"][X], spec["grid"][Y], spec["grid"][R1]
    from walknet_sim.firmware import Firmware

    cfg = Firmware().config("L1")["coordination"]
    default = (cfg["r2_contra"], cfg["r3_contra"], cfg["r1_contra"])
    maps = [_map(rows, xs, ys, r1) for r1 in r1s]
    results = {"x": X, "y": Y, "maps_by": R1,
               "default": {"r1_contra": default[2], "r2_contra": default[0], "r3_contra": default[1]},
               "speed_mps": spec["base"]["speed_mps"], "cells": [c for m in maps for c in m["cells"]]}
    _figure(xs, ys, maps, default, args.out / "param_map.png")
    text = ""
    for m in maps:
        tcs, falls = m["tcs"], m["falls"]
        text += f"Tripod coordination strength, {_label(m['r1_contra'])}:\n\n"
        text += common.md_table(["r3_contra \\ r2_contra", *(f"{x:g}" for x in xs)],
                                [[f"{y:g}", *(f"{tcs[i, j]:.2f}" + (f" ({int(falls[i, j])} falls)" if falls[i, j] else "")
                                              for j in range(len(xs)))] for i, y in enumerate(ys)])
        text += f"\n{_falls(m).capitalize()}.\n\n"
    common.write(args.out, NAME, results, text.rstrip("\n") + "\n", t0)
    return 0


def _figure(xs, ys, maps, default, path: Path) -> None:
    plt = common.pyplot()

    fig, axes = plt.subplots(len(maps), 2, figsize=(11, 4.2 * len(maps)), squeeze=False)
    for row, m in zip(axes, maps):
        for ax, data, title, cmap in ((row[0], m["tcs"], "tripod coordination strength", "viridis"),
                                      (row[1], m["regular"], "share of starts regular within 5 steps", "magma")):
            im = ax.imshow(data, origin="lower", cmap=cmap, vmin=0, vmax=1, aspect="auto")
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
            ax.set_xlabel("contralateral rule 2 gain r2_contra")
            ax.set_ylabel("contralateral rule 3 shift r3_contra (m)")
            for i in range(len(ys)):
                for j in range(len(xs)):
                    txt = f"{data[i, j]:.2f}" + ("\nfall" if m["falls"][i, j] else "")
                    ax.text(j, i, txt, ha="center", va="center", fontsize=7,
                            color="white" if (np.isnan(data[i, j]) or data[i, j] < 0.6) else "black")
            # the defaults, as Q16 numbers (0.4 is 0.39999): the grid cell within 1e-4 of them,
            # on the map of the default r1_contra
            dj = next((j for j, x in enumerate(xs) if abs(x - default[0]) < 1e-4), None)
            di = next((i for i, y in enumerate(ys) if abs(y - default[1]) < 1e-4), None)
            if dj is not None and di is not None and abs(m["r1_contra"] - default[2]) < 1e-4:
                ax.add_patch(plt.Rectangle((dj - 0.5, di - 0.5), 1, 1, fill=False, ec="red", lw=2))
            ax.set_title(f"{title}\n{_label(m['r1_contra'])}; {_falls(m)}", fontsize=9)
            fig.colorbar(im, ax=ax)
    fig.suptitle("Where contralateral coordination holds at 0.25 m/s (red: the defaults)")
    common.save_figure(fig, path)


if __name__ == "__main__":
    sys.exit(main())
