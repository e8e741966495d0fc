#!/usr/bin/env python3
"""make experiments: all six experiments of docs/experiments.md into out/experiments/.

    run_all.py [--quick] [--timing realistic|stress|lockstep] [--controller defaults|paper]
               [--out DIR] [--workers N] [--only NAME,...] [--docs]

Each experiment is its own script (tools/experiments/<name>.py, with its sweep file
<name>.toml or <name>.quick.toml); this runs them in order, prints each one's table and its
wall time, and writes DIR/timing.json. A failing experiment is reported and the others run.
--timing is the nodes' clock setting (docs/timing.md): realistic (the default) writes into
out/experiments/, the others into out/experiments/<setting>/. --controller paper runs the
paper's rules alone (docs/firmware.md section 3) into out/experiments/paper/ (and
out/experiments/paper/<setting>/).
--docs then puts the tables and figures into docs/experiments.md (docs_tables.py).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ("oscillators", "gait_speed", "perturbation", "starts", "ground", "param_map")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, help="default out/experiments (realistic), else out/experiments/<setting>")
    ap.add_argument("--timing", choices=("realistic", "stress", "lockstep"), default="realistic",
                    help="the nodes' clocks (docs/timing.md)")
    ap.add_argument("--controller", choices=("defaults", "paper"), default="defaults",
                    help="the leg controller (paper: the paper's rules alone)")
    ap.add_argument("--workers", type=int)
    ap.add_argument("--only", help="comma-separated experiment names")
    ap.add_argument("--docs", action="store_true", help="copy tables and figures into docs/experiments.md")
    args = ap.parse_args()
    if args.out is None:
        root = HERE.parents[1] / "out" / "experiments"
        if args.controller != "defaults":
            root = root / args.controller
        args.out = root if args.timing == "realistic" else root / args.timing
    names = args.only.split(",") if args.only else list(ORDER)
    unknown = [n for n in names if n not in ORDER]
    if unknown:
        ap.error(f"unknown experiment {unknown[0]!r} (known: {', '.join(ORDER)})")
    timing, failed = {}, []
    for name in names:
        script = HERE / f"{name}.py"
        cmd = [sys.executable, str(script), "--out", str(args.out / name)]
        if args.quick:
            cmd.append("--quick")
        if args.workers and name != "oscillators":
            cmd += ["--workers", str(args.workers)]
        if name != "oscillators":  # the state net's training has no clocks and no rules
            cmd += ["--timing", args.timing, "--controller", args.controller]
        print(f"== {name}: {' '.join(cmd[1:])}", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call(cmd)
        timing[name] = {"wall_time_s": round(time.perf_counter() - t0, 1), "exit": rc}
        if rc:
            failed.append(name)
    args.out.mkdir(parents=True, exist_ok=True)
    total = round(sum(t["wall_time_s"] for t in timing.values()), 1)
    (args.out / "timing.json").write_text(json.dumps({"quick": args.quick, "clocks": args.timing,
                                                      "controller": args.controller,
                                                      "experiments": timing,
                                                      "total_wall_time_s": total}, indent=2) + "\n")
    print(f"experiments: {total} s in all; " + ", ".join(f"{k} {v['wall_time_s']} s" for k, v in timing.items()))
    if args.docs:
        subprocess.call([sys.executable, str(HERE / "docs_tables.py"), "--out", str(args.out)])
    if failed:
        print(f"FAILED: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
