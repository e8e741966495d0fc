"""walknet-sim: run, analyse and sniff the six-legged walker.

    walknet-sim run [--speed V | --stand] [--duration S] [--terrain KIND] [--terrain-seed N]
                    [--start MODE] [--start-seed N] [--scenario FILE] [--out DIR]
                    [--video gif|mp4|both | --no-video] [--no-pictures]
                    [--bus-interface NAME] [--bus-channel CH]
                    [--timing async|lockstep] [--timing-seed N] [--drift-ppm X] [--jitter-us Y]
                    [--controller defaults|paper]
    walknet-sim sweep SWEEP.toml --out DIR [--workers N] [--engine local|dask] [--scheduler ADDR]
                    [--timing ...] [--timing-seed N] [--drift-ppm X] [--jitter-us Y]
                    [--controller defaults|paper]
    walknet-sim analyze DIR
    walknet-sim sniff (--log FILE | --interface NAME --channel CH) [--count N] [--timeout S] [--idle S]

Flags override the scenario file, which overrides the defaults (scenario.py).

Every command ends in one of its exit codes (see each command's --help): an input it cannot
take is one line on stderr and exit 2, an unexpected error one line naming the exception
and the file its traceback went to (WALKNET_DEBUG=1 prints the traceback instead) and exit 3,
an interrupt exit 130 (SIGINT, Ctrl-C) or 143 (SIGTERM).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

from . import add_version_flag, errors
from . import scenario as scenario_mod

EXIT_INPUT = 2
"""A flag, file, directory or bus the command cannot take (one line on stderr)."""
EXIT_INTERNAL = 3
"""An unexpected exception: a bug (one line on stderr, the traceback in a file)."""
STOPPED = "130 interrupted (Ctrl-C, SIGINT), 143 terminated (SIGTERM)"
EPILOG = {
    "run": "exit codes: 0 the run finished (warnings, e.g. a speed outside the gait's range or a picture "
           "that could not be drawn, are on stderr and in summary.json), 1 the run failed (error in "
           f"summary.json), 2 a bad flag, scenario key or --out, 3 an internal error, {STOPPED} "
           "(the data of what ran are kept and summarised)",
    "sweep": "exit codes: 0 every run of the sweep succeeded, 1 some are error rows, 2 a bad sweep file, "
             f"option, table or scheduler (nothing ran), 3 an internal error, {STOPPED} (the table of the "
             "finished runs is written; the same command runs the rest)",
    "analyze": "exit codes: 0 can.log and trace.csv agree (or there is no trace.csv: the metrics of "
               "can.log alone), 1 they disagree, 2 not a run directory, or its can.log, trace.csv or "
               "robot.json cannot be read, 3 analyze itself failed (an internal error)",
    "sniff": "exit codes: 0 done (--count frames, --timeout, the end of the log, or Ctrl-C), 2 no source, "
             "a bad option, a log that is not one (the frames before the bad line are printed) or a bus "
             "that cannot be opened, 3 an internal error",
}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="walknet-sim", description=__doc__.split("\n\n")[0])
    add_version_flag(p)
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="simulate a walk and write a run directory", epilog=EPILOG["run"])
    run.add_argument("--scenario", type=Path, help="TOML scenario file (see docs/simulator.md)")
    walk = run.add_mutually_exclusive_group()
    walk.add_argument("--speed", type=float, help="central velocity command v, m/s (the gait is made for 0.03..0.25)")
    walk.add_argument("--stand", action="store_true", help="command the robot to stand (BODY_COMMAND WALK=0; walk = false)")
    run.add_argument("--duration", type=float, help="simulated time, s")
    run.add_argument("--terrain", choices=scenario_mod.TERRAIN_KINDS, help="terrain of every track")
    run.add_argument("--terrain-seed", type=int, help="seed of the irregular terrain")
    run.add_argument("--start", choices=scenario_mod.START_MODES, help="start positions of the legs")
    run.add_argument("--start-seed", type=int, help="seed of the random start")
    run.add_argument("--out", type=Path, default=Path("out/run"), help="run directory (default out/run)")
    vid = run.add_mutually_exclusive_group()
    vid.add_argument("--video", choices=scenario_mod.VIDEO_CHOICES,
                     help="the animation: walk.gif (default), walk.mp4 (ffmpeg) or both (output.video)")
    vid.add_argument("--no-video", action="store_true", help="no animation (output.video = false)")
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

    _timing_flags(run)
    _controller_flag(run)

    sw = sub.add_parser("sweep", help="many runs of a scenario (grid or seeded random), one row each",
                        epilog=EPILOG["sweep"])
    sw.add_argument("sweep_file", type=Path, help="TOML sweep file: [base], [grid], [random] (docs/sweeps.md)")
    sw.add_argument("--out", type=Path, required=True, help="directory of results.parquet / results.csv")
    sw.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    sw.add_argument("--engine", choices=("local", "dask"), default="local",
                    help="local process pool (default) or a Dask distributed cluster")
    sw.add_argument("--scheduler", help="address of a running Dask scheduler (with --engine dask)")
    sw.add_argument("--scheduler-timeout", type=float, default=10.0, metavar="S",
                    help="give up on a scheduler that does not answer within S s (default 10)")
    sw.add_argument("--keep-runs", action="store_true", help="keep each run's logs under OUT/runs/")
    sw.add_argument("--retry-failed", action="store_true", help="run the failed rows of the table again")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    _timing_flags(sw)
    _controller_flag(sw)

    an = sub.add_parser("analyze", help="recompute the metrics of a run from can.log alone", epilog=EPILOG["analyze"])
    an.add_argument("run_dir", type=Path)

    sn = sub.add_parser("sniff", help="decode frames with the DBC from a bus or a log file", epilog=EPILOG["sniff"])
    src = sn.add_mutually_exclusive_group()
    src.add_argument("--log", type=Path, help="a log file python-can reads, by its suffix: .log (candump -L), "
                     ".asc, .blf, .csv, .trc, ... (also .gz)")
    src.add_argument("--interface", help="python-can interface to listen on, one that crosses processes (e.g. socketcan)")
    sn.add_argument("--channel", default="walknet", help="bus channel (default walknet)")
    sn.add_argument("--count", type=int, default=0, help="stop after N frames (0 = never)")
    sn.add_argument("--timeout", type=float, default=0.0,
                    help="live bus: stop S s after the start, frames or not (0 = never)")
    sn.add_argument("--idle", type=float, default=0.0, metavar="S",
                    help="live bus: stop S s after the last frame (or the start) (0 = never)")
    return p


def _timing_flags(p: argparse.ArgumentParser) -> None:
    """The [timing] table's flags (docs/timing.md), for run and sweep alike."""
    g = p.add_argument_group("timing", "the nodes' clocks; override the scenario's [timing] table")
    g.add_argument("--timing", choices=("async", "lockstep"),
                   help="async: each node on its own clock (the default); lockstep: one tick for all")
    g.add_argument("--timing-seed", type=int, help="seed of the phases, drifts and jitter")
    g.add_argument("--drift-ppm", type=float, help="bound of each node's clock drift, ppm")
    g.add_argument("--jitter-us", type=float, help="each tick starts up to this much late, us")


def _controller_flag(p: argparse.ArgumentParser) -> None:
    from .controller import PRESETS

    p.add_argument("--controller", choices=PRESETS,
                   help="the leg controller: defaults (the paper's plus the additions of docs/firmware.md "
                   "section 3) or paper (the paper's alone); sets [controller] preset")


def _timing_overrides(args: argparse.Namespace) -> dict:
    given = {"mode": args.timing, "seed": args.timing_seed, "drift_ppm": args.drift_ppm,
             "jitter_us": args.jitter_us}
    return {k: v for k, v in given.items() if v is not None}


def _scenario_from_args(args: argparse.Namespace) -> scenario_mod.Scenario:
    """The scenario file as its author wrote it (not a Scenario with every default filled in:
    a [[fault]] takes only the keys of its kind), the flags set over it, validated once."""
    data: dict = scenario_mod.read_file(args.scenario) if args.scenario is not None else {}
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
        ("output", "video"): False if args.no_video else None,
        ("walk",): False if args.stand else None,
    }
    for path, value in overrides.items():
        if value is None:
            continue
        d = data
        for key in path[:-1]:
            d = d.setdefault(key, {})
            if not isinstance(d, dict):
                raise scenario_mod.ScenarioError(f"scenario key '{key}': expected a table, got {d!r}")
        d[path[-1]] = value
    timing = _timing_overrides(args)
    if timing:
        data["timing"] = dict(data.get("timing", {}), **timing)
    if args.controller is not None:
        own = data.get("controller", {})
        data["controller"] = dict(own, preset=args.controller) if isinstance(own, dict) else own
    if args.video is not None and not args.no_video:
        data.setdefault("output", {})["video"] = args.video
    if args.fault:  # after the scenario file's own faults
        from . import faults

        own = data.get("fault", [])
        extra = [faults.parse_cli(s) for s in args.fault]
        data["fault"] = own + extra if isinstance(own, list) else own  # not a list: from_dict says so
    return scenario_mod.from_dict(data)


def _notify(message: str) -> None:
    print(f"walknet-sim run: {message}", file=sys.stderr, flush=True)


def cmd_run(args: argparse.Namespace) -> int:
    from .simulation import RUN_FILES, run_scenario

    sc = _scenario_from_args(args)
    out = args.out
    if out.exists() and not out.is_dir():
        raise errors.InputError(f"--out {out}: a file, not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise errors.InputError(f"--out {out}: cannot create the run directory: {e.strerror or e}") from None
    summary = run_scenario(sc, out, progress=not args.no_progress, pictures=not args.no_pictures,
                           notify=_notify)
    print(format_summary(summary))
    print(f"\nrun directory: {out}")
    for name in RUN_FILES:  # a run removes what an earlier one left: these are this run's
        if (out / name).exists():
            print(f"  {out / name}")
    if errors.was_stopped():
        return errors.exit_code()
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
        ("controller: the paper's rules alone (preset paper)" if s.get("controller") == "paper" else
         "controller: the defaults (the paper's plus the additions of docs/firmware.md section 3)")
        + (f", {s['controller_fields']} field(s) of the [controller] table set over it"
           if s.get("controller_fields") else ""),
        ("standing (walk = false: BODY_COMMAND WALK=0)" if s.get("walk") is False else
         f"speed command {s['speed_command_mps']:.3f} m/s (supported {s['speed_range_mps'][0]:.2f}"
         f"..{s['speed_range_mps'][1]:.2f})")
        + f", mean body speed {_f(s.get('mean_body_speed_mps'))} m/s, distance {_f(s.get('body_distance_m'))} m",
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
    if s.get("warnings"):  # each was said on stderr as it arose
        lines.append(f"{len(s['warnings'])} warning(s), in summary.json")
    if s.get("error") in ("interrupted", "terminated (SIGTERM)"):
        lines.append(f"THE RUN WAS STOPPED at {s['sim_time_s']:.2f} s: {s['error']} (what ran is kept and summarised)")
    elif s.get("error"):
        lines.append(f"THE RUN FAILED: {s['error']} (logs up to the failure are kept)")
    return "\n".join(lines)


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import Sweep, SweepError, run_sweep

    if args.workers is not None and args.workers < 1:
        raise SweepError("--workers: at least 1")
    if not args.scheduler_timeout > 0:
        raise SweepError(f"--scheduler-timeout: more than 0 s, got {args.scheduler_timeout}")
    sweep = Sweep.load(args.sweep_file, timing=_timing_overrides(args), controller=args.controller)
    try:
        rows = run_sweep(sweep, args.out, workers=args.workers, engine=args.engine, scheduler=args.scheduler,
                         keep_runs=args.keep_runs, retry_failed=args.retry_failed,
                         progress=not args.no_progress, scheduler_timeout_s=args.scheduler_timeout)
    except KeyboardInterrupt:  # run_sweep has written the table of what finished
        print(f"walknet-sim sweep: {'terminated' if errors.exit_code() == 143 else 'interrupted'}; "
              f"the finished runs are in {args.out}, the same command runs the rest", file=sys.stderr)
        return errors.exit_code()
    wanted = {rid for rid, _, _ in sweep.runs}
    return 1 if any(r.get("error") for r in rows if r["run_id"] in wanted) else 0


def cmd_analyze(args: argparse.Namespace) -> int:
    from .simulation import analyze_run

    report = analyze_run(args.run_dir)
    print(json.dumps(report, indent=2, sort_keys=True))
    if report.get("run_error"):
        print(f"walknet-sim analyze: the run in {args.run_dir} did not finish ({report['run_error']}): "
              "its logs end early", file=sys.stderr)
    return 0 if report.get("agree") in (True, None) else 1


def cmd_sniff(args: argparse.Namespace) -> int:
    from .sniff import sniff

    return sniff(log=args.log, interface=args.interface, channel=args.channel, count=args.count,
                 timeout=args.timeout, idle=args.idle)


COMMANDS = {"run": cmd_run, "sweep": cmd_sweep, "analyze": cmd_analyze, "sniff": cmd_sniff}


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _internal_error(command: str, e: BaseException) -> int:
    """An exception no command expects: one line naming it and where it was raised; the
    traceback into a file (or onto stderr with WALKNET_DEBUG=1)."""
    tb = traceback.format_exc()
    frames = traceback.extract_tb(e.__traceback__)
    where = f" at {Path(frames[-1].filename).name}:{frames[-1].lineno}" if frames else ""
    head = f"walknet-sim {command}: internal error: {type(e).__name__}: {_one_line(e)}{where}"
    if os.environ.get("WALKNET_DEBUG", "") not in ("", "0"):
        print(tb, end="", file=sys.stderr)
        print(head, file=sys.stderr)
        return EXIT_INTERNAL
    try:
        fd, name = tempfile.mkstemp(prefix=f"walknet-sim-{command}-{time.strftime('%Y%m%dT%H%M%S')}-",
                                    suffix=".traceback")
        with os.fdopen(fd, "w") as f:
            f.write(tb)
        told = f"; the traceback is in {name} (WALKNET_DEBUG=1 prints it)"
    except OSError:
        told = "; WALKNET_DEBUG=1 prints the traceback"
    print(head + told, file=sys.stderr)
    return EXIT_INTERNAL


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    command = args.command
    with errors.StopSignals():
        try:
            return COMMANDS[command](args)
        except KeyboardInterrupt:
            print(f"walknet-sim {command}: {'terminated (SIGTERM)' if errors.exit_code() == 143 else 'interrupted'}",
                  file=sys.stderr)
            return errors.exit_code()
        except errors.InputError as e:
            msg = _one_line(e)
            if isinstance(e, scenario_mod.ScenarioError):
                for key, flag in scenario_mod.FLAGS.items():
                    if f"'{key}'" in msg:
                        msg += f" (set by {flag} or the scenario file)"
                        break
            print(f"walknet-sim {command}: {msg}", file=sys.stderr)
            return EXIT_INPUT
        except FileNotFoundError as e:  # a file the user named
            print(f"walknet-sim {command}: {_one_line(e)}", file=sys.stderr)
            return EXIT_INPUT
        except BrokenPipeError:  # `walknet-sim sniff | head`: the reader has had enough
            try:  # no second error when Python flushes stdout at exit
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            except (OSError, ValueError):
                pass
            return 0
        except Exception as e:  # noqa: BLE001
            return _internal_error(command, e)


if __name__ == "__main__":
    sys.exit(main())
