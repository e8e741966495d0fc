#!/usr/bin/env python3
"""Experiment 8: the paper's rules against the defaults, and what each addition does.

    controllers.py [--out DIR] [--workers N] [--experiments DIR] [--timing SETTING]
                   [--compare-timing SETTING] [--left-out]

Two parts (docs/experiments.md section 8, docs/firmware.md section 3):
  1. The goals of experiments 2-5 side by side for the defaults and the paper's rules alone
     ([controller] preset = "paper") at the clock setting --compare-timing (default: --timing),
     read from `make experiments` (DIR/<name>, or DIR/<setting>/<name>) and `make experiments
     CONTROLLER=paper` (DIR/paper/<name>, DIR/paper/<setting>/<name>). A controller whose results
     are missing is a '-', said in the output.
  2. Each addition alone: the paper's rules plus that one addition (an addition is a field in
     which wn_config_default and wn_config_paper differ, common.additions()), against the paper's
     rules and the defaults, on the reduced sweeps (--quick) of experiments 3 (held legs), 4
     (starts), 5 (ground) and 2 (gait against speed) at --timing, run here into
     DIR/controllers/<addition>/; with --left-out also the defaults without it
     (.../without-<addition>/).
Writes DIR/controllers/table.md (both tables) and results.json.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

NAME = "controllers"
EXPERIMENTS = ("gait_speed", "perturbation", "starts", "ground")
HERE = Path(__file__).resolve().parent


def _results(d: Path):
    f = d / "results.json"
    return json.loads(f.read_text()) if f.exists() else None


def _run_quick(args, out: Path, extra: list[str]) -> dict:
    """The reduced sweeps of experiments 2-5 with the given controller flags, into out/<name>."""
    got = {}
    for name in EXPERIMENTS:
        cmd = [sys.executable, str(HERE / f"{name}.py"), "--quick", "--timing", args.timing,
               "--out", str(out / name), *extra]
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        rc = subprocess.call(cmd, stdout=subprocess.DEVNULL)
        got[name] = _results(out / name) if rc == 0 else None
    return got


def _summary(r: dict) -> list[str]:
    """One row of the additions table (the measures of _measures, grouped): starts, held legs,
    ground, tripod strength, falls."""
    m = _measures(r)
    group = lambda prefix: " ".join(v for k, v in m.items() if k.startswith(prefix)) or "-"
    ground = ", ".join(f"{k} {v.replace(' mm', '')}" for k, v in m.items()
                       if not k.startswith(("starts", "holds", "tripod", "falls"))) or "-"
    return [group("starts"), group("holds"), ground, m.get("tripod", "-"), m["falls"]]


def main() -> int:
    ap = common.parser(NAME, __doc__, reads_experiments=True)
    ap.add_argument("--compare-timing", choices=common.TIMINGS,
                    help="the clock setting of part 1 (default: --timing)")
    ap.add_argument("--left-out", action="store_true", help="also the defaults without each addition")
    args = ap.parse_args()
    compare = args.compare_timing or args.timing
    t0 = time.perf_counter()
    root = args.experiments
    res: dict = {"missing": []}
    # 1. side by side
    cols = {}
    sub = "" if compare == "realistic" else compare
    for label, d in (("defaults", root / sub), ("paper's rules", root / "paper" / sub)):
        cols[label] = {name: _results(d / name) for name in EXPERIMENTS}
        res["missing"] += [f"{label}/{n}" for n, v in cols[label].items() if v is None]
    if res["missing"]:
        print("controllers: no results for " + ", ".join(res["missing"]) +
              " (run make experiments and make experiments CONTROLLER=paper)", file=sys.stderr)
    devs: dict = {}
    rows = [[label, *cells] for _, label, cells in common.goal_rows(cols, ref="defaults", devs=devs)]
    res["paper_vs_defaults"] = devs
    table = (f"The goals of experiments 2-5 at full size, {compare} clocks, defaults against the paper's rules "
             "alone:\n\n")
    table += common.md_table(["measure", "defaults", "paper's rules"], rows)
    # 2. each addition alone, on the reduced sweeps
    quick = {"paper's rules": _run_quick(args, args.out / "paper", ["--controller", "paper"]),
             "defaults": _run_quick(args, args.out / "defaults", [])}
    for field in common.additions():
        quick[f"paper + {field}"] = _run_quick(args, args.out / field, ["--addition", field])
        if args.left_out:
            quick[f"defaults - {field}"] = _run_quick(args, args.out / f"without-{field}", ["--without", field])
        print(f"controllers: {field} done", flush=True)
    res["additions"] = {k: {n: v for n, v in r.items()} for k, r in quick.items()}
    speeds = lambda name, key: " ".join(f"{float(v):.2f}" for v in sorted(
        (quick["defaults"].get(name) or {}).get(key, {}), key=float))
    what = ("alone (paper + the field at its default) and left out (defaults - the field at the paper's value)"
            if args.left_out else "alone (paper + the field at its default)")
    table += (f"\n\nEach addition {what}, at {args.timing} clocks on the reduced "
              f"sweeps: random starts regular within 5 steps at {speeds('starts', 'speeds')} m/s, held legs back "
              f"within 2 steps at {speeds('perturbation', 'by_speed')} m/s, the largest irregular ground, obstacle, "
              "one-sided obstacle and step passed from every start (mm), the tripod strength at the top speed, falls in the starts and "
              "holds:\n\n")
    table += common.md_table(["controller", "starts", "held legs", "ground mm", "tripod", "falls"],
                             [[k, *_summary(r)] for k, r in quick.items()])
    if res["missing"]:
        table += "\nNot measured: " + ", ".join(res["missing"]) + ".\n"
    common.write(args.out, NAME, res, table, t0)
    effects = _effects(quick, args.timing)
    (args.out.parent / "additions").mkdir(parents=True, exist_ok=True)
    (args.out.parent / "additions" / "table.md").write_text(effects)
    print(f"controllers: {args.out.parent / 'additions' / 'table.md'} (the effects of each addition)")
    return 0


def _measures(r: dict) -> dict:
    """Every measure of the additions table as label -> value (for the changes between two)."""
    out = {}
    for v, d in sorted(((r.get("starts") or {}).get("speeds") or {}).items(), key=lambda x: float(x[0])):
        out[f"starts {float(v):.2f}"] = f"{d['regular_within_5_without_fall']}/{d['starts']}"
    for v, d in sorted(((r.get("perturbation") or {}).get("by_speed") or {}).items(), key=lambda x: float(x[0])):
        out[f"holds {float(v):.2f}"] = f"{d['within_goal']}/{d['runs']}"
    for k, d in sorted(((r.get("ground") or {}).get("kinds") or {}).items()):
        name = k.replace("_height_m", "").replace("_amplitude_m", "").replace("_", " ")
        out[name] = "-" if d["largest_passed_m"] is None else f"{1000 * d['largest_passed_m']:.0f} mm"
    gs = (r.get("gait_speed") or {}).get("speeds") or {}
    if gs:
        top = max(gs, key=float)
        out["tripod"] = common.fmt(gs[top]["tripod_coordination_strength"]["mean"], "{:.2f}")
    falls = sum(int(d.get("falls") or 0) for n, key in (("starts", "speeds"), ("perturbation", "by_speed"))
                for d in ((r.get(n) or {}).get(key) or {}).values())
    out["falls"] = str(falls)
    return out


def _changes(a: dict, b: dict) -> str:
    """The measures that differ from a to b: "holds 0.22 16/18 -> 18/18; ..."."""
    ma, mb = _measures(a), _measures(b)
    diff = [f"{k} {ma[k]} -> {mb.get(k, '-')}" for k in ma if ma[k] != mb.get(k)]
    return "; ".join(diff) if diff else "no change"


def _effects(quick: dict, timing: str = "realistic") -> str:
    """The table of docs/firmware.md section 3: what each addition changes on the reduced sweeps."""
    from walknet_sim.controller import flatten
    from walknet_sim.firmware import Firmware

    fw = Firmware()
    paper, defaults = quick["paper's rules"], quick["defaults"]
    rows = []
    for field in common.additions():
        on = {flatten(fw.config(leg))[field] for leg in ("L1", "L2")}
        off = flatten(fw.config("L1", "paper"))[field]
        rows.append([f"`{field}` ({' / '.join(f'{round(x, 4):g}' for x in sorted(on))}; off {round(off, 4):g})",
                     _changes(paper, quick[f"paper + {field}"]),
                     _changes(defaults, quick[f"defaults - {field}"]) if f"defaults - {field}" in quick
                     else "not measured (--left-out)"])
    head = ("Measured by experiment 8 (`make experiments-controllers`, docs/experiments.md section 8) on the "
            f"reduced sweeps at the {timing} clocks: the measures that change when the addition is added to "
            "the paper's rules, and when it is taken out of the defaults (random starts regular within 5 "
            "steps and holds back within 2 steps, per speed; the largest ground from every start; tripod "
            "strength at the top speed; falls).\n\n")
    return head + common.md_table(["addition (default; off)", "paper's rules -> + this addition",
                                   "defaults -> defaults without it"], rows) + \
        f"\nReference: the paper's rules {', '.join(f'{k} {v}' for k, v in _measures(paper).items())}; " \
        f"the defaults {', '.join(f'{k} {v}' for k, v in _measures(defaults).items())}.\n"


if __name__ == "__main__":
    sys.exit(main())
