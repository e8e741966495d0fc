"""The gait of a run from can.log alone, and whether it agrees with trace.csv.

can.log is candump -L text, "(12.340000) vcan0 021#CD1E80DA701E0000", one frame a line, with
simulation-time stamps. The LEG_STATE_<leg> frames (can_protocol/walknet.dbc) carry each leg's
SWING, GROUND_CONTACT, FOOT_X, FOOT_Z, PEP_X (m), HELD_BACK, TIME_SINCE_TOUCHDOWN (s) and an ALIVE counter;
the frames a leg sends in one control tick share one timestamp, so the distinct timestamps are
the ticks. From those series the same gait metrics are computed as from the trace
(analysis.metrics_from_series), then compare_with_trace() checks them metric by metric:
event counts, durations, phases and gait fractions must agree exactly (1e-9) when the swing
series agree; positions agree within the quantisation of the frame (0.1 mm) plus a tolerance
for the difference between the firmware's own estimate and the plant's.

A line that is not a candump -L frame is counted and skipped, never fatal.
"""

from __future__ import annotations

import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from . import analysis, protocol, tickclock
from .analysis import GaitSeries, TIME_DECIMALS
from .errors import InputError
from .recorder import LEGS

_LINE = re.compile(
    r"^\((?P<ts>\d+(?:\.\d*)?)\)\s+(?P<ch>\S+)\s+(?P<id>[0-9A-Fa-f]{1,8})"
    r"(?P<sep>##?)(?P<data>[0-9A-Fa-f]*|R\d?)(?:\s+\S+)?\s*$")
LEG_MSG = re.compile(r"^LEG_STATE_(?P<leg>[LR][123])$")
BUS_BITRATE = 500_000
# Tolerances of compare_with_trace.
EXACT = 1e-9
POS_TOL_M = 2e-3       # firmware's foot estimate vs the plant's, plus 0.1 mm quantisation
SPEED_REL_TOL = 0.02
SPEED_ABS_TOL = 1e-3


class LogError(InputError):
    """A run directory, log or trace that cannot be analysed; the message names the file."""


class NoLegStateError(ValueError):
    """A log without a single LEG_STATE frame: there is no gait in it."""


@dataclass
class Frame:
    t: float
    channel: str
    can_id: int
    data: bytes
    extended: bool = False


@dataclass
class LogStats:
    lines: int = 0
    frames: int = 0
    malformed: int = 0
    malformed_lines: list = field(default_factory=list)  # first few line numbers
    remote: int = 0
    unknown_id: int = 0
    undecodable: int = 0
    per_message: dict = field(default_factory=dict)
    alive_gaps: dict = field(default_factory=dict)       # leg -> frames lost by the ALIVE counter
    counter_gaps: int = 0                                # BODY_COMMAND COUNTER
    bits: int = 0                                        # bits on the wire, worst-case stuffing
    t_first: float | None = None
    t_last: float | None = None

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["bus_load_500k"] = self.bus_load()
        return d

    def bus_load(self, bitrate: int = BUS_BITRATE) -> float | None:
        if self.t_first is None or self.t_last is None or self.t_last <= self.t_first:
            return None
        # frames are stamped at tick starts: the log covers one more period than last - first
        n = self.frames_ticks
        span = (self.t_last - self.t_first) * (n / (n - 1) if n > 1 else 1.0)
        return self.bits / (span * bitrate)

    frames_ticks: int = 1


# ---------------------------------------------------------------------------------------------
# candump -L text
# ---------------------------------------------------------------------------------------------

def format_line(t: float, can_id: int, data: bytes, channel: str = "vcan0",
                extended: bool = False) -> str:
    """One candump -L line: 3 hex digits for a standard id, 8 for an extended one."""
    ident = f"{can_id:08X}" if extended else f"{can_id:03X}"
    return f"({t:.6f}) {channel} {ident}#{bytes(data).hex().upper()}"


def parse_line(line: str) -> Frame | None | str:
    """A Frame, 'remote' for a remote frame, or None if the line is not a candump -L frame."""
    m = _LINE.match(line.strip())
    if not m:
        return None
    data = m.group("data")
    if data.startswith("R"):
        return "remote"
    sep = m.group("sep")
    if sep == "##":           # CAN FD: one flags nibble, then the data
        if not data:
            return None
        data = data[1:]
    if len(data) % 2:
        return None
    ident = m.group("id")
    can_id = int(ident, 16)
    extended = len(ident) > 3
    if (not extended and can_id > 0x7FF) or can_id > 0x1FFFFFFF:
        return None
    payload = bytes.fromhex(data)
    if sep == "#" and len(payload) > 8:
        return None
    return Frame(t=float(m.group("ts")), channel=m.group("ch"), can_id=can_id,
                 data=payload, extended=extended)


def read_log(path: str | Path) -> tuple[list[Frame], LogStats]:
    stats = LogStats()
    frames: list[Frame] = []
    with open(path, encoding="ascii", errors="replace") as f:
        for no, line in enumerate(f, 1):
            stats.lines += 1
            if not line.strip():
                continue
            fr = parse_line(line)
            if fr is None:
                stats.malformed += 1
                if len(stats.malformed_lines) < 10:
                    stats.malformed_lines.append(no)
                continue
            if fr == "remote":
                stats.remote += 1
                continue
            frames.append(fr)
    stats.frames = len(frames)
    return frames, stats


# ---------------------------------------------------------------------------------------------
# Decoding into per-tick series
# ---------------------------------------------------------------------------------------------

def load_dbc(dbc_path: str | Path | None = None):
    """The DBC (protocol.load_dbc: one loader, cached, strict)."""
    return protocol.load_dbc(Path(dbc_path) if dbc_path else None)


@dataclass
class LogData:
    series: GaitSeries
    stats: LogStats
    time_since_touchdown: np.ndarray | None       # (6, n) s
    speed_command: np.ndarray                     # (m, 2): t, SPEED of frames with WALK = 1
    walk: np.ndarray                              # (m, 2): t, WALK


def decode_log(frames: Iterable[Frame], stats: LogStats, db=None,
               tick_period_s: float | None = None, stamped: str = "tick") -> LogData:
    """Decode the frames and rebuild the per-leg series, one column per tick.

    tick_period_s snaps timestamps to the control grid. stamped says what a stamp is:
    "tick", the time of the tick that sent the frame (a lockstep run): rounded to the grid;
    "end", the frame's end of frame (an asynchronous run, timing.py): the frame's own
    duration is taken off, which leaves the start of its transmission, at or after the tick
    that sent it, and it is put on the first grid instant at or after that (where trace.csv
    samples the leg's tick). A frame that waited for the bus across a grid instant lands
    one sample late."""
    db = db or load_dbc()
    rows: dict[str, list] = {k: [] for k in ("t_s", "leg", "swing", "ground_contact",
                                            "foot_x_m", "foot_z_m", "pep_m", "tstd")}
    body_cmd, walk = [], []
    last_alive: dict[str, int] = {}
    last_counter = None
    gaps = {leg: 0 for leg in LEGS}
    for fr in frames:
        if stats.t_first is None or fr.t < stats.t_first:
            stats.t_first = fr.t
        if stats.t_last is None or fr.t > stats.t_last:
            stats.t_last = fr.t
        stats.bits += protocol.frame_bits(len(fr.data), extended=fr.extended)
        try:
            msg = db.get_message_by_frame_id(fr.can_id)
        except KeyError:
            stats.unknown_id += 1
            continue
        try:
            sig = msg.decode(fr.data, decode_choices=False, scaling=True)
        except Exception:  # cantools raises several kinds for a short or bad payload
            stats.undecodable += 1
            continue
        stats.per_message[msg.name] = stats.per_message.get(msg.name, 0) + 1
        t = fr.t
        if tick_period_s:
            if stamped == "end":
                sent = t - protocol.frame_bits(len(fr.data), extended=fr.extended) / BUS_BITRATE
                t = math.ceil(round(sent / tick_period_s, 9)) * tick_period_s
            else:
                t = round(t / tick_period_s) * tick_period_s
        lm = LEG_MSG.match(msg.name)
        if lm:
            leg = lm.group("leg")
            rows["t_s"].append(t)
            rows["leg"].append(leg)
            rows["swing"].append(float(sig["SWING"]))
            rows["ground_contact"].append(float(sig["GROUND_CONTACT"]))
            rows["foot_x_m"].append(float(sig["FOOT_X"]))
            rows["foot_z_m"].append(float(sig["FOOT_Z"]))
            rows["pep_m"].append(float(sig["PEP_X"]))
            rows["tstd"].append(float(sig["TIME_SINCE_TOUCHDOWN"]))
            alive = int(sig["ALIVE"])
            if leg in last_alive:
                gaps[leg] += (alive - last_alive[leg] - 1) % 16
            last_alive[leg] = alive
        elif msg.name == "BODY_COMMAND":
            walk.append((t, float(sig["WALK"])))
            if sig["WALK"]:
                body_cmd.append((t, float(sig["SPEED"])))
            c = int(sig["COUNTER"])
            if last_counter is not None:
                stats.counter_gaps += (c - last_counter - 1) % 16
            last_counter = c
    stats.alive_gaps = gaps
    cols = {k: np.asarray(v, dtype=str if k == "leg" else float) for k, v in rows.items()}
    if cols["t_s"].size == 0:
        raise NoLegStateError("no LEG_STATE frames in the log")
    series = analysis.series_from_columns(cols)
    stats.frames_ticks = series.n
    tstd = analysis._ffill(analysis.leg_matrix(*analysis._grid(cols["t_s"], cols["leg"])[1:],
                                               series.n, cols["tstd"]))
    return LogData(series=series, stats=stats, time_since_touchdown=tstd,
                   speed_command=np.array(body_cmd).reshape(-1, 2),
                   walk=np.array(walk).reshape(-1, 2))


def load_log(path: str | Path, dbc_path: str | Path | None = None,
             tick_period_s: float | None = None, stamped: str = "tick") -> LogData:
    frames, stats = read_log(path)
    return decode_log(frames, stats, load_dbc(dbc_path), tick_period_s, stamped)


def metrics_from_log(data: LogData | str | Path, dbc_path=None,
                     tick_period_s: float | None = None) -> dict[str, Any]:
    """The gait metrics of can.log, plus what the log says about the bus."""
    if not isinstance(data, LogData):
        data = load_log(data, dbc_path, tick_period_s)
    m = analysis.metrics_from_series(data.series)
    m["speed_command_mps"] = (float(np.mean(data.speed_command[:, 1]))
                              if data.speed_command.size else None)
    m["can"] = data.stats.as_dict()
    return m


# ---------------------------------------------------------------------------------------------
# Writing (synthetic logs for tests; the simulator logs through python-can)
# ---------------------------------------------------------------------------------------------

def _clip(sig, value: float) -> float:
    lo = sig.minimum if sig.minimum is not None else -math.inf
    hi = sig.maximum if sig.maximum is not None else math.inf
    return min(max(value, lo), hi)


def write_log_from_series(path: str | Path, s: GaitSeries, dbc_path=None,
                          speed_command: float = 0.08, body_every: int = 2,
                          channel: str = "vcan0") -> Path:
    """can.log of a GaitSeries: BODY_COMMAND every `body_every` ticks, then the six LEG_STATEs."""
    db = load_dbc(dbc_path)
    body = db.get_message_by_name("BODY_COMMAND")
    legs = {leg: db.get_message_by_name(f"LEG_STATE_{leg}") for leg in LEGS}
    lines = []
    last_td = [None] * 6
    for k in range(s.n):
        t = float(s.t[k])
        if k % body_every == 0:
            data = body.encode({"WALK": 1, "COUNTER": (k // body_every) % 16,
                                "SPEED": speed_command})
            lines.append(format_line(t, body.frame_id, data, channel))
        for i, leg in enumerate(LEGS):
            if k and s.swing[i, k - 1] and not s.swing[i, k]:
                last_td[i] = t
            tstd = 0.0 if (s.swing[i, k] or last_td[i] is None) else t - last_td[i]
            msg = legs[leg]
            vals = {"SWING": int(s.swing[i, k]),
                    "GROUND_CONTACT": int(s.contact[i, k]) if s.contact is not None else 0,
                    "ALIVE": k % 16, "FOOT_X": float(s.foot_x[i, k]),
                    "FOOT_Z": float(s.foot_z[i, k]), "PEP_X": float(s.pep[i, k]),
                    "TIME_SINCE_TOUCHDOWN": tstd,
                    "HELD_BACK": 0}  # a series has no configuration to say it
            vals = {n: _clip(msg.get_signal_by_name(n), v) for n, v in vals.items()}
            lines.append(format_line(t, msg.frame_id, msg.encode(vals), channel))
    Path(path).write_text("\n".join(lines) + "\n", encoding="ascii")
    return Path(path)


# ---------------------------------------------------------------------------------------------
# Comparison with the trace
# ---------------------------------------------------------------------------------------------

def best_lag(can: GaitSeries, trace: GaitSeries, max_lag: int = 3) -> tuple[int, int]:
    """(lag in ticks, swing mismatches) that best aligns the can series to the trace.

    A positive lag means can's frame of tick k holds the trace's state of tick k - lag."""
    best = (0, None)
    for lag in sorted(range(-max_lag, max_lag + 1), key=abs):
        a, b = _overlap(can, trace, lag)
        if a is None:
            continue
        mism = int((can.swing[:, a] != trace.swing[:, b]).sum())
        if best[1] is None or mism < best[1]:
            best = (lag, mism)
    return best[0], (best[1] if best[1] is not None else -1)


def _overlap(can: GaitSeries, trace: GaitSeries, lag: int):
    """Index arrays of the ticks both series have, can tick k paired with trace tick k - lag."""
    dt = trace.dt if trace.n > 1 else can.dt
    if not np.isfinite(dt):
        return None, None
    key_c = np.round((can.t - lag * dt) / dt).astype(np.int64)
    key_t = np.round(trace.t / dt).astype(np.int64)
    common, ia, ib = np.intersect1d(key_c, key_t, return_indices=True)
    if common.size == 0:
        return None, None
    return ia, ib


def aligned(can: GaitSeries, trace: GaitSeries, lag: int) -> tuple[GaitSeries, GaitSeries]:
    """Both series restricted to their common ticks (can shifted by lag)."""
    ia, ib = _overlap(can, trace, lag)

    def take(s: GaitSeries, idx, shift=0.0):
        def cut(a):
            return None if a is None else a[..., idx]
        return GaitSeries(t=np.round(s.t[idx] - shift, TIME_DECIMALS), swing=s.swing[:, idx],
                          contact=cut(s.contact), foot_x=cut(s.foot_x), foot_z=cut(s.foot_z),
                          pep=cut(s.pep), aep=cut(s.aep), body_x=cut(s.body_x),
                          body_z=cut(s.body_z), pitch=cut(s.pitch), q=cut(s.q),
                          q_target=cut(s.q_target), missing=s.missing)
    return take(can, ia, lag * trace.dt), take(trace, ib)


def _check(name, a, b, tol, rel=0.0):
    if a is None or b is None:
        ok = a is None and b is None
        diff = None
    elif isinstance(a, (int, np.integer)) and isinstance(b, (int, np.integer)) and tol == 0:
        diff = abs(int(a) - int(b))
        ok = diff == 0
    else:
        diff = abs(float(a) - float(b))
        ok = diff <= tol + rel * abs(float(b))
    return {"metric": name, "can": a, "trace": b, "diff": diff, "tol": tol + rel * abs(b or 0),
            "agree": bool(ok)}


def _circ_diff(a, b):
    if a is None or b is None:
        return None
    d = (a - b) % 1.0
    return min(d, 1.0 - d)


def compare_with_trace(can_metrics: dict, trace_metrics: dict, can: GaitSeries | None = None,
                       trace: GaitSeries | None = None, pos_tol_m: float = POS_TOL_M) -> dict:
    """Metric by metric: does the log agree with the trace? Returns {'agree', 'checks', ...}."""
    checks = []
    for leg in LEGS:
        checks.append(_check(f"steps_per_leg.{leg}", can_metrics["steps_per_leg"][leg],
                             trace_metrics["steps_per_leg"][leg], 0))
        for key in ("swing_duration_s", "stance_duration_s", "period_s", "duty_factor"):
            checks.append(_check(f"{key}.{leg}", can_metrics[key][leg], trace_metrics[key][leg],
                                 EXACT))
    for cls in analysis.GAIT_CLASSES:
        checks.append(_check(f"gait_fractions.{cls}", can_metrics["gait_fractions"][cls],
                             trace_metrics["gait_fractions"][cls], EXACT))
    checks.append(_check("tripod_coordination_strength",
                         can_metrics["tripod_coordination_strength"],
                         trace_metrics["tripod_coordination_strength"], EXACT))
    for grp in ("phase_ipsilateral", "phase_contralateral", "phase_vs_L1"):
        for pair, e in trace_metrics[grp].items():
            c = can_metrics[grp][pair]["phase"]
            d = _circ_diff(c, e["phase"])
            ok = (c is None and e["phase"] is None) or (d is not None and d <= EXACT)
            checks.append({"metric": f"{grp}.{pair}", "can": c, "trace": e["phase"],
                           "diff": d, "tol": EXACT, "agree": bool(ok)})
    v_c, v_t = can_metrics.get("stance_foot_speed_mps"), trace_metrics.get("stance_foot_speed_mps")
    if v_c is not None or v_t is not None:
        checks.append(_check("stance_foot_speed_mps", v_c, v_t, SPEED_ABS_TOL, SPEED_REL_TOL))
    if can is not None and trace is not None:
        for name, a, b in (("foot_x_m", can.foot_x, trace.foot_x),
                           ("foot_z_m", can.foot_z, trace.foot_z), ("pep_m", can.pep, trace.pep)):
            if a is None or b is None:
                continue
            d = np.abs(a - b)
            d = d[np.isfinite(d)]
            worst = float(d.max()) if d.size else 0.0
            checks.append({"metric": f"max_abs.{name}", "can": worst, "trace": 0.0,
                           "diff": worst, "tol": pos_tol_m, "agree": worst <= pos_tol_m})
        for name, a, b in (("swing", can.swing, trace.swing),
                           ("ground_contact", can.contact, trace.contact)):
            if a is None or b is None:
                continue
            mism = int((a != b).sum())
            checks.append({"metric": f"mismatched_ticks.{name}", "can": mism, "trace": 0,
                           "diff": mism, "tol": 0, "agree": mism == 0})
    return {"agree": all(c["agree"] for c in checks), "checks": checks,
            "disagree": [c["metric"] for c in checks if not c["agree"]]}


def analyze_run(run_dir: str | Path, dbc_path=None, pos_tol_m: float = POS_TOL_M) -> dict:
    """Metrics from <run_dir>/can.log alone, and their comparison with <run_dir>/trace.csv.

    Both are measured over the ticks they have in common, after aligning the log to the trace
    by the lag (at most 3 ticks) that makes their swing series agree best."""
    d = Path(run_dir)
    if not d.exists():
        raise LogError(f"no such run directory: {d}")
    if not d.is_dir():
        raise LogError(f"{d} is a file, not a run directory (give the directory that holds can.log)")
    log_path = d / "can.log"
    if not log_path.is_file():
        raise LogError(f"{d} has no can.log: not a run directory")
    period = None
    robot = d / "robot.json"
    if robot.exists():
        try:
            period = json.loads(robot.read_text()).get("control_period_s")
        except (OSError, UnicodeDecodeError, ValueError, AttributeError) as e:
            raise LogError(f"{robot}: not the robot.json of a run ({type(e).__name__}: {e})") from None
        if isinstance(period, bool) or not isinstance(period, (int, float)) or not 0 < period < math.inf:
            raise LogError(f"{robot}: control_period_s is not a positive number, got {period!r}")
    mode = "lockstep"  # a run from before the [timing] table was in lockstep
    sc_path = d / "scenario.json"
    if sc_path.exists():
        try:
            mode = (json.loads(sc_path.read_text()).get("timing") or {}).get("mode", "lockstep")
        except (OSError, UnicodeDecodeError, ValueError, AttributeError):
            mode = "lockstep"
    frames, stats = read_log(log_path)
    if not frames:
        if not stats.malformed:
            raise LogError(f"{log_path} has no data frame to analyse"
                           + (f" (only {stats.remote} remote frames)" if stats.remote else ": it is empty"))
        raise LogError(f"{log_path}: none of its {stats.lines} lines is a candump -L frame "
                       f"(first bad line {stats.malformed_lines[0]})")
    try:
        log = decode_log(frames, stats, load_dbc(dbc_path), period, "end" if mode == "async" else "tick")
    except NoLegStateError:
        raise LogError(f"{log_path}: no LEG_STATE frame among its {len(frames)} frames "
                       "(not a log of the walking legs)") from None
    report: dict[str, Any] = {"run_dir": str(d), "can_metrics": metrics_from_log(log)}
    # each node's tick period, phase (after L1), jitter and drift from the frames' stamps
    report["tick_clocks"] = tickclock.as_dict(tickclock.tick_clocks(read_log(d / "can.log")[0], db=load_dbc(dbc_path)))
    trace_path = d / "trace.csv"
    if not trace_path.exists():
        report.update(agree=None, comparison=None, trace_metrics=None)
        return report
    try:
        trace = analysis.as_series(trace_path)
        if trace.n == 0:
            raise ValueError("no ticks")
    except Exception as e:  # noqa: BLE001  (a cut or foreign file: whatever its reader raises)
        raise LogError(f"{trace_path}: not a readable trace ({type(e).__name__}: {e})") from None
    lag, mism = best_lag(log.series, trace)
    can_s, tr_s = aligned(log.series, trace, lag)
    can_m = analysis.metrics_from_series(can_s)
    tr_m = analysis.metrics_from_series(tr_s)
    cmp = compare_with_trace(can_m, tr_m, can_s, tr_s, pos_tol_m)
    report.update(trace_metrics=analysis.metrics_from_series(trace), comparison=cmp,
                  agree=cmp["agree"], lag_ticks=lag, common_ticks=can_s.n,
                  log_ticks=log.series.n, trace_ticks=trace.n)
    return report


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def format_report(report: dict, verbose: bool = False) -> str:
    m = report["can_metrics"]
    c = m["can"]
    out = [f"can.log of {report['run_dir']}: {c['frames']} frames, {c['malformed']} malformed "
           f"lines skipped, {c['unknown_id']} unknown ids, {c['undecodable']} undecodable, "
           f"ALIVE gaps {sum(c['alive_gaps'].values())}, "
           f"bus load {_fmt(c['bus_load_500k'])} of 500 kbit/s"]
    out.append(f"  ticks {m['ticks']}, speed command {_fmt(m['speed_command_mps'])} m/s, "
               f"stance foot speed {_fmt(m['stance_foot_speed_mps'])} m/s")
    out.append("  steps " + " ".join(f"{k}={v}" for k, v in m["steps_per_leg"].items()))
    out.append(f"  swing {_fmt(m['mean_swing_duration_s'])} s, stance "
               f"{_fmt(m['mean_stance_duration_s'])} s, duty {_fmt(m['mean_duty_factor'])}")
    out.append("  gait " + " ".join(f"{k}={v:.3f}" for k, v in m["gait_fractions"].items())
               + f", tripod coordination strength {_fmt(m['tripod_coordination_strength'])}")
    if report.get("tick_clocks"):
        tcl = report["tick_clocks"]
        out += tickclock.format_clocks({n: tickclock.NodeClock(**c) for n, c in tcl["nodes"].items()},
                                       tcl["reference"])
    cmp = report.get("comparison")
    if cmp is None:
        out.append("no trace.csv: nothing to compare")
        return "\n".join(out)
    n_ok = sum(ch["agree"] for ch in cmp["checks"])
    out.append(f"against trace.csv ({report['common_ticks']} common ticks, lag "
               f"{report['lag_ticks']}): {n_ok}/{len(cmp['checks'])} checks agree -> "
               + ("AGREE" if cmp["agree"] else "DISAGREE"))
    for ch in cmp["checks"]:
        if verbose or not ch["agree"]:
            out.append(f"  {'ok ' if ch['agree'] else 'BAD'} {ch['metric']}: can {_fmt(ch['can'])}"
                       f" trace {_fmt(ch['trace'])} (diff {_fmt(ch['diff'])}, tol "
                       f"{_fmt(ch['tol'])})")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    """python -m walknet_sim.canlog RUN_DIR [-v]: exit 0 when log and trace agree."""
    args = list(sys.argv[1:] if argv is None else argv)
    verbose = "-v" in args
    args = [a for a in args if a != "-v"]
    if len(args) != 1:
        print("usage: python -m walknet_sim.canlog RUN_DIR [-v]", file=sys.stderr)
        return 2
    try:
        rep = analyze_run(args[0])
    except LogError as e:
        print(f"walknet_sim.canlog: {e}", file=sys.stderr)
        return 2
    print(format_report(rep, verbose))
    return 0 if rep["agree"] in (True, None) else 1


if __name__ == "__main__":
    sys.exit(main())
