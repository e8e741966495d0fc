#!/usr/bin/env python3
"""Experiment: how the walk degrades under bus faults (issue 9, docs/faults.md).

    experiment_faults.py [--out out/experiments/faults] [--workers 2] [--duration 20]
                         [--seeds 1,2] [--only loss,babble,catalogue]

Three parts, every run one simulator run (six firmware agents, Box2D, the lockstep bus with
arbitration), spread over --workers processes:
  loss       random frame loss p per frame and receiver, p from 0 to 0.95, at three speeds of
             the supported range, --seeds fault seeds each: falls, distance, dominant gait,
             contralateral phases against the lossless run of that speed. Coordination "breaks
             down" at the smallest p from which a contralateral phase moves by more than 0.1
             (the tolerance the 10 % test asserts), the gait class changes, or the robot falls.
  babble     a babbling node (id 0x008) from 5 s to the end, 0 to 8000 frames/s: distance in
             the babble window against the run without, and which frames still reach the
             wire (from can.log: share of EMERGENCY_STOP, BODY_COMMAND, LEG_STATE sent).
  catalogue  every scenarios/faults_*.toml and the same scenario without its faults: falls,
             distance, gait, recovery steps, detection ticks (what docs/faults.md tabulates).
Writes results.json, table.md, loss_sweep.png and babble_sweep.png under --out, and prints
the tables. Not part of `make test`: minutes of CPU.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host_sim"))

from walknet_sim import analysis, protocol  # noqa: E402
from walknet_sim.firmware import LEGS  # noqa: E402

SPEEDS = (0.05, 0.12, 0.25)
LOSS_P = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95)
BABBLE_HZ = (0, 1000, 2000, 3000, 3500, 3700, 4000, 5000, 8000)
BABBLE_T0 = 5.0
SETTLE_S = 5.0
TOLERANCE = 0.1  # contralateral phase, cycles
PARTNER = {"L1": "R1", "L2": "R2", "L3": "R3", "R1": "L1", "R2": "L2", "R3": "L3"}
IPSI = {"L1": "L2", "L2": "L1", "L3": "L2", "R1": "R2", "R2": "R1", "R3": "R2"}


# -- one run (in a worker process) -------------------------------------------------------------

def _observe_run(data: dict, out: Path, pictures: bool) -> tuple[dict, list]:
    from walknet_sim import faults, plots

    summary, tables = faults.observe_run(data, out)
    if pictures:
        plots.make_all(out, video=False)
    return summary, tables


def _frames_through(run_dir: Path, t0: float, t1: float) -> dict:
    """Frames on the wire in [t0, t1) by kind, from can.log."""
    import can

    counts = {"emergency_stop": 0, "body_command": 0, "leg_state": 0, "heartbeat": 0, "diagnostics": 0,
              "babble": 0}
    for msg in can.LogReader(str(run_dir / "can.log")):
        if not t0 <= msg.timestamp < t1:
            continue
        fn, node = msg.arbitration_id >> 4, msg.arbitration_id & 0xF
        if msg.arbitration_id == 0x008:
            counts["babble"] += 1
        elif fn == protocol.FN_EMERGENCY_STOP:
            counts["emergency_stop"] += 1
        elif fn == protocol.FN_BODY_COMMAND:
            counts["body_command"] += 1
        elif fn == protocol.FN_LEG_STATE:
            counts["leg_state"] += 1
        elif fn == protocol.FN_HEARTBEAT:
            counts["heartbeat"] += 1
        elif fn == protocol.FN_DIAGNOSTICS:
            counts["diagnostics"] += 1
    return counts


def _detection(tables: list, leg: str, k0: int, k1: int | None) -> dict:
    """Ticks from the fault's first tick until no other leg holds `leg` valid, and from its
    end until every other leg does again."""
    others = [x for x in LEGS if x != leg]
    n = len(tables)
    gone = next((k for k in range(k0, k1 or n) if all(leg not in tables[k][o] for o in others)), None)
    back = None
    if k1 is None and gone is not None:  # a reset: trusted again after the jump it caused
        k1 = gone
    if k1 is not None:
        back = next((k for k in range(k1, n) if all(leg in tables[k][o] for o in others)), None)
    return {"detected_after_ticks": None if gone is None else gone - k0,
            "trusted_again_after_ticks": None if back is None else back - k1}


def _firmware_id() -> str:
    """The host library's content hash: a cached row of another firmware is not reused."""
    import hashlib

    from walknet_sim import paths

    return hashlib.sha256(Path(paths.HOST_LIB).read_bytes()).hexdigest()[:16]


def run_one(job: dict) -> dict:
    """One run, or its row from an earlier call with the same job and the same firmware
    (row.json in its directory)."""
    out = Path(job["out"])
    cached = out / "row.json"
    job = dict(job, firmware=_firmware_id())
    if cached.exists():
        row = json.loads(cached.read_text())
        if row.get("job") == json.loads(json.dumps(job)):
            return row
    row = _run_one(job)
    row["job"] = job
    cached.write_text(json.dumps(row, default=float) + "\n")
    return row


def _run_one(job: dict) -> dict:
    out = Path(job["out"])
    summary, tables = _observe_run(job["data"], out, job.get("pictures", False))
    series = analysis.as_series(out)
    m = analysis.metrics_from_trace(series, SETTLE_S)
    g = m["gait_fractions"]
    row = {
        "name": job["name"], "part": job["part"], "params": job.get("params", {}),
        "falls": summary["falls"], "distance_m": summary["body_distance_m"],
        "gait": max(("tripod", "tetrapod", "wave"), key=lambda k: g[k]), "gait_fractions": g,
        "phase_contralateral": {k: v["phase"] for k, v in m["phase_contralateral"].items()},
        "stale_events": sum(n.get("stale", 0) for n in summary["faults"]["nodes"].values()),
        "faults": summary["faults"], "error": summary["error"],
    }
    # lift-offs per leg, for recovery steps in the parent
    row["lift_offs"] = {leg: series.t[analysis.leg_events(series.swing[i]).lo].tolist()
                        for i, leg in enumerate(LEGS)}
    row["body_x"] = [float(series.t[0]), *[float(series.body_x[k]) for k in range(0, series.n, 10)]]
    if job.get("babble_window"):
        t0, t1 = job["babble_window"]
        row["frames_through"] = _frames_through(out, t0, t1)
        row["window_ticks"] = int(round((t1 - t0) * 100))
    if job.get("detect"):
        leg, k0, k1 = job["detect"]
        row["detection"] = _detection(tables, leg, k0, k1)
    if not job.get("keep"):
        for f in ("can.log", "trace.csv"):
            (out / f).unlink(missing_ok=True)
    return row


# -- analysis in the parent --------------------------------------------------------------------

def _circ(a: float, b: float) -> float:
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


def _phase_dev_mirror(row: dict, ref: dict) -> float:
    """The same, but a walk whose contralateral phases are all mirrored (p -> 1 - p: the left
    side leads instead of the right) counts as the same coordination."""
    devs = []
    for mirror in (False, True):
        d = []
        for k, p in ref["phase_contralateral"].items():
            q = row["phase_contralateral"].get(k)
            d.append(0.5 if q is None or p is None else _circ(q, (1.0 - p) % 1.0 if mirror else p))
        devs.append(max(d))
    return min(devs)


def _phase_dev(row: dict, ref: dict) -> float:
    """Largest contralateral phase shift against ref; 0.5 (anti-phase, the most) for a pair
    whose phase cannot be measured (a leg that did not step twice)."""
    devs = [0.5 if row["phase_contralateral"].get(k) is None or p is None else _circ(row["phase_contralateral"][k], p)
            for k, p in ref["phase_contralateral"].items()]
    return max(devs)


def _phases(lo_leg: list, lo_ref: list, t0: float) -> list:
    t = np.array(sorted(lo_ref))
    out = []
    for x in lo_leg:
        if x < t0:
            continue
        k = np.searchsorted(t, x, side="right") - 1
        if 0 <= k < t.size - 1:
            out.append((x - t[k]) / (t[k + 1] - t[k]))
    return out


MIRROR = {"L1": "R1", "L2": "R2", "L3": "R3", "R1": "L1", "R2": "L2", "R3": "L3"}


def recovery_steps(row: dict, ref: dict, legs: list, t_end: float) -> int | None:
    """Steps each concerned leg makes after t_end before its phases to its contralateral
    partner and its ipsilateral neighbour stay within TOLERANCE of the fault-free run's (max
    over the legs; None if it never settles). The walk is left-right symmetric: a
    contralateral phase p and its mirror 1 - p, and an ipsilateral phase and the one of the
    mirrored pair on the other side, are the same coordination, so either counts."""
    worst = 0
    for leg in legs:
        for other, contra in ((PARTNER[leg], True), (IPSI[leg], False)):
            means = []
            for a, b in ((leg, other), (MIRROR[leg], MIRROR[other])):
                ref_ph = _phases(ref["lift_offs"][a], ref["lift_offs"][b], t_end)
                if ref_ph:
                    m, _ = analysis.circular_mean(ref_ph)
                    means += [m, (1.0 - m) % 1.0] if contra else [m]
            if not means:
                continue
            ph = _phases(row["lift_offs"][leg], row["lift_offs"][other], t_end)
            if not ph:
                return None
            bad = [i for i, p in enumerate(ph) if min(_circ(p, m) for m in means) > TOLERANCE]
            steps = bad[-1] + 1 if bad else 0
            if steps >= len(ph):
                return None
            worst = max(worst, steps)
    return worst


def _distance_between(row: dict, t0: float, t1: float) -> float:
    xs = np.array(row["body_x"][1:])
    t = row["body_x"][0] + 0.1 * np.arange(xs.size)
    sel = (t >= t0) & (t <= t1)
    return float(xs[sel][-1] - xs[sel][0]) if sel.any() else float("nan")


# -- the three parts ---------------------------------------------------------------------------

def loss_jobs(out: Path, duration: float, seeds: list[int]) -> list[dict]:
    jobs = []
    for v in SPEEDS:
        for p in LOSS_P:
            for seed in (seeds if p > 0 else seeds[:1]):
                data = {"speed_mps": v, "duration_s": duration, "fault_seed": seed, "output": {"video": False}}
                if p > 0:
                    data["fault"] = [{"kind": "loss", "p": p}]
                jobs.append({"part": "loss", "name": f"loss_v{v}_p{p}_s{seed}", "data": data,
                             "params": {"v": v, "p": p, "seed": seed}, "out": str(out / "runs" / f"loss_v{v}_p{p}_s{seed}")})
    return jobs


def babble_jobs(out: Path, duration: float) -> list[dict]:
    jobs = []
    for hz in BABBLE_HZ:
        data = {"speed_mps": 0.12, "duration_s": duration, "output": {"video": False}}
        if hz:
            data["fault"] = [{"kind": "babble", "rate_hz": hz, "t_s": BABBLE_T0}]
        jobs.append({"part": "babble", "name": f"babble_{hz}", "data": data, "params": {"rate_hz": hz},
                     "babble_window": (BABBLE_T0, duration), "out": str(out / "runs" / f"babble_{hz}")})
    return jobs


def catalogue_jobs(out: Path) -> list[dict]:
    jobs = []
    for path in sorted((ROOT / "scenarios").glob("faults_*.toml")):
        data = tomllib.loads(path.read_text())
        name = path.stem
        f = data["fault"][0]
        ref = {k: v for k, v in data.items() if k not in ("fault", "fault_seed")}
        t0 = float(f.get("t_s", 0.0))
        t1 = None if f.get("duration_s") is None else t0 + float(f["duration_s"])
        leg = f.get("leg")
        detect = None
        if leg in LEGS and f["kind"] in ("silent", "bus_off", "rogue", "reset"):
            detect = (leg, round(t0 * 100), None if t1 is None else round(t1 * 100))
        common = {"part": "catalogue", "params": {"file": f"scenarios/{path.name}", "fault": f}}
        jobs.append(dict(common, name=name, data=data, out=str(out / name), pictures=True, detect=detect, keep=True,
                         window=(t0, t1 if f["kind"] != "reset" else t0)))
        jobs.append(dict(common, name=name + "_ref", data=ref, out=str(out / "runs" / (name + "_ref")),
                         window=(t0, t1)))
    return jobs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "experiments" / "faults")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--only", default="loss,babble,catalogue")
    args = ap.parse_args()
    parts = set(args.only.split(","))
    seeds = [int(s) for s in args.seeds.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = []
    if "loss" in parts:
        jobs += loss_jobs(args.out, args.duration, seeds)
    if "babble" in parts:
        jobs += babble_jobs(args.out, args.duration)
    if "catalogue" in parts:
        jobs += catalogue_jobs(args.out)
    windows = {j["name"]: j.get("window") for j in jobs}
    with multiprocessing.get_context("fork").Pool(args.workers) as pool:
        rows = pool.map(run_one, jobs, chunksize=1)
    by_name = {r["name"]: r for r in rows}
    results: dict = {"command": " ".join(["tools/experiment_faults.py", *sys.argv[1:]]),
                     "duration_s": args.duration, "settle_s": SETTLE_S}
    lines: list[str] = []
    if "loss" in parts:
        results["loss"] = loss_report(rows, lines)
    if "babble" in parts:
        results["babble"] = babble_report(rows, lines, args.duration)
    if "catalogue" in parts:
        results["catalogue"] = catalogue_report(rows, by_name, windows, lines)
    for r in rows:  # the per-run detail stays out of results.json but for the counters
        for k in ("lift_offs", "body_x", "job"):
            r.pop(k, None)
    results["runs"] = rows
    (args.out / "results.json").write_text(json.dumps(results, indent=1, sort_keys=True, default=float) + "\n")
    (args.out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"\nwritten: {args.out}/results.json, table.md, loss_sweep.png, babble_sweep.png")
    return 0


def loss_report(rows: list, lines: list) -> dict:
    loss = [r for r in rows if r["part"] == "loss"]
    ref = {r["params"]["v"]: r for r in loss if r["params"]["p"] == 0}
    table = []
    lines += ["## Random frame loss", "",
              "| v cmd m/s | p | seeds | falls | distance m (lossless) | gait (lossless) | max contra phase shift | "
              "same, mirror allowed |", "|---|---|---|---|---|---|---|---|"]
    breakdown = {}
    for v in SPEEDS:
        base = ref[v]
        for p in LOSS_P:
            rs = [r for r in loss if r["params"]["v"] == v and r["params"]["p"] == p]
            dev = max(_phase_dev(r, base) for r in rs)
            dev_m = max(_phase_dev_mirror(r, base) for r in rs)
            falls = sum(r["falls"] for r in rs)
            gaits = sorted({r["gait"] for r in rs})
            dist = float(np.mean([r["distance_m"] for r in rs]))
            ok = dev_m <= TOLERANCE and falls == 0 and gaits == [base["gait"]]
            table.append({"v": v, "p": p, "falls": falls, "distance_m": dist, "gaits": gaits,
                          "max_phase_shift": dev, "max_phase_shift_mirror": dev_m, "coordinated": ok})
            if not ok and v not in breakdown:
                breakdown[v] = p
            lines.append(f"| {v} | {p} | {len(rs)} | {falls} | {dist:.3f} ({base['distance_m']:.3f}) | "
                         f"{'/'.join(gaits)} ({base['gait']}) | {dev:.3f} | {dev_m:.3f} |")
    lines += ["", "Coordination breaks down (first p with a contralateral phase shift > 0.1 that is not the "
              "mirrored walk, a gait class change or a fall): " + ", ".join(f"{v} m/s: p = {breakdown.get(v, '> 0.95')}" for v in SPEEDS), ""]
    _plot_loss(table)
    return {"table": table, "breakdown_p": {str(v): breakdown.get(v) for v in SPEEDS}}


def babble_report(rows: list, lines: list, duration: float) -> dict:
    bab = sorted((r for r in rows if r["part"] == "babble"), key=lambda r: r["params"]["rate_hz"])
    base = bab[0]
    d0 = _distance_between(base, BABBLE_T0, duration)
    table = []
    lines += ["## Babbling node (id 0x008) from 5 s to the end", "",
              "| frames/s | falls | distance in window m | of no babble | LEG_STATE through | BODY_COMMAND through | "
              "saturated ticks | stale events |", "|---|---|---|---|---|---|---|---|"]
    for r in bab:
        ft, n = r["frames_through"], r["window_ticks"]
        d = _distance_between(r, BABBLE_T0, duration)
        row = {"rate_hz": r["params"]["rate_hz"], "falls": r["falls"], "distance_window_m": d,
               "distance_ratio": d / d0 if d0 else None, "leg_state_through": ft["leg_state"] / (6 * n),
               "body_command_through": ft["body_command"] / (n / 2), "frames_through": ft,
               "saturated_ticks": r["faults"]["bus"]["saturated_ticks"], "stale_events": r["stale_events"]}
        table.append(row)
        lines.append(f"| {row['rate_hz']} | {r['falls']} | {d:.3f} | {100 * row['distance_ratio']:.0f} % | "
                     f"{100 * row['leg_state_through']:.0f} % | {100 * row['body_command_through']:.0f} % | "
                     f"{row['saturated_ticks']} | {row['stale_events']} |")
    lines.append("")
    _plot_babble(table)
    return {"table": table}


def catalogue_report(rows: list, by_name: dict, windows: dict, lines: list) -> dict:
    cat = [r for r in rows if r["part"] == "catalogue" and not r["name"].endswith("_ref")]
    out = []
    lines += ["## Fault catalogue (scenarios/faults_*.toml, 0.12 m/s, 15 s)", "",
              "| scenario | falls | distance m (no fault) | gait (no fault) | recovery steps | detected / trusted again, ticks |",
              "|---|---|---|---|---|---|"]
    for r in sorted(cat, key=lambda r: r["name"]):
        ref = by_name[r["name"] + "_ref"]
        f = r["params"]["fault"]
        t0, t1 = windows[r["name"]]
        legs = [f["leg"]] if f.get("leg") in LEGS else list(LEGS)
        rec = None if t1 is None else recovery_steps(r, ref, legs, t1)
        det = r.get("detection") or {}
        row = {"scenario": r["params"]["file"], "fault": f, "falls": r["falls"], "distance_m": r["distance_m"],
               "ref_distance_m": ref["distance_m"], "gait": r["gait"], "ref_gait": ref["gait"],
               "recovery_steps": rec, "detection": det,
               "nodes": r["faults"]["nodes"], "bus": r["faults"]["bus"]}
        out.append(row)
        d = "-" if not det else f"{det.get('detected_after_ticks')} / {det.get('trusted_again_after_ticks')}"
        lines.append(f"| {row['scenario']} | {r['falls']} | {r['distance_m']:.3f} ({ref['distance_m']:.3f}) | "
                     f"{r['gait']} ({ref['gait']}) | {'-' if rec is None else rec} | {d} |")
    lines.append("")
    return {"table": out}


def _plot_loss(table: list) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5))
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for v in SPEEDS:
        rs = [r for r in table if r["v"] == v]
        ps = [r["p"] for r in rs]
        ax1.plot(ps, [r["max_phase_shift"] for r in rs], "o-", label=f"{v} m/s")
        base = rs[0]["distance_m"]
        ax2.plot(ps, [r["distance_m"] / base for r in rs], "o-", label=f"{v} m/s")
    for v in SPEEDS:
        rs = [r for r in table if r["v"] == v]
        ax1.plot([r["p"] for r in rs], [r["max_phase_shift_mirror"] for r in rs], "x:", color="0.5", lw=0.6)
    ax1.axhline(TOLERANCE, color="0.4", ls="--", lw=0.8)
    ax1.set_xlabel("frame loss p (per frame and receiver)")
    ax1.set_ylabel("largest contralateral phase shift (cycles)")
    ax2.set_xlabel("frame loss p")
    ax2.set_ylabel("distance / lossless distance")
    ax1.legend(fontsize=8)
    fig.suptitle("Random frame loss: coordination and walk", fontsize=10)
    fig.tight_layout()
    FigureCanvasAgg(fig).print_png(str(OUT / "loss_sweep.png"))


def _plot_babble(table: list) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot(1, 1, 1)
    hz = [r["rate_hz"] for r in table]
    ax.plot(hz, [r["distance_ratio"] for r in table], "o-", label="distance / no babble")
    ax.plot(hz, [r["leg_state_through"] for r in table], "s-", label="LEG_STATE on the wire")
    ax.plot(hz, [r["body_command_through"] for r in table], "^-", label="BODY_COMMAND on the wire")
    ax.set_xlabel("babble rate (frames/s, id 0x008)")
    ax.set_ylabel("share")
    ax.set_ylim(-0.05, 1.1)
    ax.legend(fontsize=8)
    ax.set_title("Babbling node at 500 kbit/s", fontsize=10)
    fig.tight_layout()
    FigureCanvasAgg(fig).print_png(str(OUT / "babble_sweep.png"))


OUT = ROOT / "out" / "experiments" / "faults"

if __name__ == "__main__":
    _args = [a for a in sys.argv[1:]]
    if "--out" in _args:
        OUT = Path(_args[_args.index("--out") + 1])
    sys.exit(main())
