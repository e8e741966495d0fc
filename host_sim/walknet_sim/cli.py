"""walknet-sim: run, analyse and sniff the six-legged walker.

    walknet-sim run [--speed V] [--duration S] [--terrain KIND] [--terrain-seed N]
                    [--start MODE] [--start-seed N] [--scenario FILE] [--out DIR] [--no-video]
                    [--bus-interface NAME] [--bus-channel CH]
    walknet-sim sweep SWEEP.toml --out DIR [--workers N] [--engine local|dask] [--scheduler ADDR]
    walknet-sim analyze DIR
    walknet-sim sniff [--log FILE | --interface NAME --channel CH] [--count N]

Flags override the scenario file, which overrides the defaults (scenario.py).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import add_version_flag
from . import scenario as scenario_mod


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="walknet-sim", description=__doc__.split("\n\n")[0])
    add_version_flag(p)
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="simulate a walk and write a run directory")
    run.add_argument("--scenario", type=Path, help="TOML scenario file (see docs/simulator.md)")
    run.add_argument("--speed", type=float, help="central velocity command v, m/s")
    run.add_argument("--duration", type=float, help="simulated time, s")
    run.add_argument("--terrain", choices=scenario_mod.TERRAIN_KINDS, help="terrain of every track")
    run.add_argument("--terrain-seed", type=int, help="seed of the irregular terrain")
    run.add_argument("--start", choices=scenario_mod.START_MODES, help="start positions of the legs")
    run.add_argument("--start-seed", type=int, help="seed of the random start")
    run.add_argument("--out", type=Path, default=Path("out/run"), help="run directory (default out/run)")
    run.add_argument("--no-video", action="store_true", help="skip walk.gif")
    run.add_argument("--no-pictures", action="store_true",
                     help="skip gait.png, positions.png, frames.png and walk.gif (data files only)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--fault", action="append", default=[], metavar="KIND:KEY=V,...",
                     help="add a [[fault]] (docs/faults.md), e.g. loss:p=0.1 or reset:leg=R2,t_s=5; repeatable")
    run.add_argument("--firmware", choices=("host", "board"),
                     help="firmware backend: host library (default) or six emulated STM32F103 boards")
    run.add_argument("--bus-interface", help="python-can interface of the simulated bus (default walknet-sim; "
                     "socketcan: a kernel bus, docs/socketcan.md)")
    run.add_argument("--bus-channel", help="channel of that bus (default walknet; socketcan: vcan0, can0)")

    sw = sub.add_parser("sweep", help="many runs of a scenario (grid or seeded random), one row each")
    sw.add_argument("sweep_file", type=Path, help="TOML sweep file: [base], [grid], [random] (docs/sweeps.md)")
    sw.add_argument("--out", type=Path, required=True, help="directory of results.parquet / results.csv")
    sw.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    sw.add_argument("--engine", choices=("local", "dask"), default="local",
                    help="local process pool (default) or a Dask distributed cluster")
    sw.add_argument("--scheduler", help="address of a running Dask scheduler (with --engine dask)")
    sw.add_argument("--keep-runs", action="store_true", help="keep each run's logs under OUT/runs/")
    sw.add_argument("--retry-failed", action="store_true", help="run the failed rows of the table again")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")

    an = sub.add_parser("analyze", help="recompute the metrics of a run from can.log alone")
    an.add_argument("run_dir", type=Path)

    sn = sub.add_parser("sniff", help="decode frames with the DBC from a bus or a log file")
    src = sn.add_mutually_exclusive_group()
    src.add_argument("--log", type=Path, help="a candump -L, .asc or .blf log file")
    src.add_argument("--interface", help="python-can interface to listen on (e.g. socketcan, virtual)")
    sn.add_argument("--channel", default="walknet", help="bus channel (default walknet)")
    sn.add_argument("--count", type=int, default=0, help="stop after N frames (0 = never)")
    sn.add_argument("--timeout", type=float, default=0.0, help="stop after S s without a frame (0 = never)")
    return p


def _scenario_from_args(args: argparse.Namespace) -> scenario_mod.Scenario:
    data: dict = {}
    if args.scenario is not None:
        sc = scenario_mod.load(args.scenario)
        data = sc.to_dict()
    overrides = {
        ("speed_mps",): args.speed,
        ("duration_s",): args.duration,
        ("terrain", "kind"): args.terrain,
        ("terrain", "seed"): args.terrain_seed,
        ("start", "mode"): args.start,
        ("start", "seed"): args.start_seed,
        ("bus", "interface"): args.bus_interface,
        ("firmware", "backend"): args.firmware,
        ("bus", "channel"): args.bus_channel,
    }
    for path, value in overrides.items():
        if value is None:
            continue
        d = data
        for key in path[:-1]:
            d = d.setdefault(key, {})
        d[path[-1]] = value
    if args.no_video:
        data.setdefault("output", {})["video"] = False
    if args.fault:  # after the scenario file's own faults
        from . import faults

        data["fault"] = list(data.get("fault", [])) + [faults.parse_cli(s) for s in args.fault]
    return scenario_mod.from_dict(data)


def cmd_run(args: argparse.Namespace) -> int:
    from .simulation import run_scenario

    sc = _scenario_from_args(args)
    summary = run_scenario(sc, args.out, progress=not args.no_progress, pictures=not args.no_pictures)
    print(format_summary(summary))
    print(f"\nrun directory: {args.out}")
    for name in ("summary.json", "trace.csv", "can.log", "robot.json", "terrain.json", "scenario.json",
                 "gait.png", "positions.png", "frames.png", "walk.gif", "walk.mp4"):
        if (args.out / name).exists():
            print(f"  {args.out / name}")
    return 1 if summary.get("error") else 0


def _f(v, fmt="{:.3f}") -> str:
    return "-" if v is None else fmt.format(v)


def format_summary(s: dict) -> str:
    """The figures a researcher looks at first; summary.json has all of them."""
    g = s.get("gait_fractions") or {}
    lines = [
        f"simulated {s['sim_time_s']:.1f} s in {s['wall_time_s']:.1f} s "
        f"({_f(s.get('real_time_factor'), '{:.1f}')}x real time); terrain {s.get('terrain')}"
        # what the feet met (an irregular track's amplitude is its highest point anywhere)
        + (f" (the feet met ground up to {s['touchdown_ground_max_m']:.3f} m)"
           if s.get("terrain") != "flat" and s.get("touchdown_ground_max_m") is not None else "")
        + f", start {s.get('start')}",
        f"speed command {s['speed_command_mps']:.3f} m/s (supported {s['speed_range_mps'][0]:.2f}"
        f"..{s['speed_range_mps'][1]:.2f}), mean body speed {_f(s.get('mean_body_speed_mps'))} m/s, "
        f"distance {_f(s.get('body_distance_m'))} m",
        "gait: " + "  ".join(f"{k} {100 * v:.0f}%" for k, v in g.items())
        + f"   tripod coordination strength {_f(s.get('tripod_coordination_strength'), '{:.2f}')}",
        f"swing {_f(s.get('mean_swing_duration_s'))} s, stance {_f(s.get('mean_stance_duration_s'))} s "
        f"(means over legs); steps per leg "
        + " ".join(f"{k}:{v}" for k, v in (s.get("steps_per_leg") or {}).items()),
        f"falls {s['falls']}, largest joint separation {1000 * s['max_joint_separation_m']:.1f} mm, "
        f"{s['frames_on_bus']} frames on the bus ({100 * s['bus_load_500k']:.1f} % of 500 kbit/s)",
    ]
    fl = s.get("faults") or {}
    if fl.get("applied"):  # faults.py: what was injected and what the legs counted
        n = fl["nodes"]
        legs = [v for k, v in n.items() if k != "BODY"]
        lines.append("faults: " + " ".join(f["label"] for f in fl["applied"])
                     + f"; frames lost to the nodes {sum(v['lost'] for v in n.values())}, "
                     f"stale events {sum(v['stale'] for v in legs)}, ALIVE drops "
                     f"{sum(v['alive_drops'] for v in legs)}, own-id conflicts "
                     f"{sum(v['own_id_conflicts'] for v in legs)}, resets {sum(v['resets'] for v in legs)}; "
                     f"busiest tick {100 * fl['bus']['max_tick_load']:.0f} % of 500 kbit/s, "
                     f"{fl['bus']['saturated_ticks']} ticks saturated")
    if s.get("error"):
        lines.append(f"THE RUN FAILED: {s['error']} (logs up to the failure are kept)")
    return "\n".join(lines)


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import Sweep, run_sweep

    if args.workers is not None and args.workers < 1:
        raise scenario_mod.ScenarioError("--workers: at least 1")
    sweep = Sweep.load(args.sweep_file)
    try:
        rows = run_sweep(sweep, args.out, workers=args.workers, engine=args.engine, scheduler=args.scheduler,
                         keep_runs=args.keep_runs, retry_failed=args.retry_failed,
                         progress=not args.no_progress)
    except KeyboardInterrupt:  # run_sweep has written the table of what finished
        print(f"walknet-sim sweep: interrupted; the finished runs are in {args.out}, "
              "the same command runs the rest", file=sys.stderr)
        return 130
    wanted = {rid for rid, _, _ in sweep.runs}
    return 1 if any(r.get("error") for r in rows if r["run_id"] in wanted) else 0


def cmd_analyze(args: argparse.Namespace) -> int:
    from .simulation import analyze_run

    report = analyze_run(args.run_dir)
    print(json.dumps(report, indent=2, sort_keys=True))
    return 0 if report.get("agree", False) else 1


def cmd_sniff(args: argparse.Namespace) -> int:
    from .sniff import sniff

    return sniff(log=args.log, interface=args.interface, channel=args.channel, count=args.count,
                 timeout=args.timeout)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return {"run": cmd_run, "sweep": cmd_sweep, "analyze": cmd_analyze,
                "sniff": cmd_sniff}[args.command](args)
    except scenario_mod.ScenarioError as e:
        msg = str(e)
        for key, flag in scenario_mod.FLAGS.items():
            if f"'{key}'" in msg:
                msg += f" (set by {flag} or the scenario file)"
                break
        print(f"walknet-sim: {msg}", file=sys.stderr)
        return 2
    except FileNotFoundError as e:
        print(f"walknet-sim: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `walknet-sim sniff | head`: the reader has had enough
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
