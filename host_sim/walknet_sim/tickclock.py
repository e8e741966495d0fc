"""Each node's tick clock, measured from the frames of a CAN log (candump -L can.log).

Every leg sends LEG_STATE_<leg> once per control tick (id 0x20 + node: 0x21 L1 .. 0x26 R3,
10 ms, can_protocol/walknet.dbc) and the body node BODY_COMMAND (0x017) once per 20 ms. The
stamps of one node's frames therefore lie on a line, t_k = t_0 + P * k, plus each frame's
jitter; this module fits that line per node and reports, for the seven nodes L1 L2 L3 R1 R2
R3 BODY:

  frames         frames of the node's cyclic message in the log.
  ticks          ticks spanned from its first frame to its last (last index + 1).
  missing, gaps  ticks in that span without a frame, and in how many runs they come
                 (one lost frame: missing 1, gaps 1; five in a row: missing 5, gaps 1).
  duplicates     frames that fell on a tick that already had one (0 when the counter is used).
  period_us      the node's tick period in microseconds: the least-squares slope of its
                 frames' times against their tick index.
  drift_ppm      (nominal / period_us - 1) * 1e6, the nominal period being the DBC's cycle
                 time (10 000 us for a leg, 20 000 us for the body). Positive: the node's
                 clock runs fast (its ticks come closer together than nominal), the sign of
                 the simulator's [timing] drift_ppm (timing.py). It is drift
                 against the clock that stamped the log (the simulation's time, the kernel's
                 or an adapter's), which has its own error.
  phase_us       where the node's ticks fall within its period, relative to the reference
                 instant T_ref: the time from T_ref to the node's next tick on its fitted line,
                 (t_0 - T_ref) mod period_us, in [0, period_us). T_ref (the `reference`
                 argument) is the fitted tick 0 of a node ("L1", the default: L1 has phase 0
                 and every other node says how far after L1 it ticks), the first frame of the
                 log ("first"), 0 s of the log's clock ("absolute": the fitted first frame's
                 time modulo the nominal period, the node's phase on the log clock's grid), or
                 a time in seconds. The body's phase is within its own 20 ms period. With
                 drift the phase between two nodes changes over time: it is the phase at
                 T_ref (choose T_ref within the log).
  jitter_sd_us   standard deviation of the residuals, the frames' times minus the fitted line
                 (us; population sd, the residuals of a least-squares fit have mean 0).
  jitter_max_us  the largest residual in magnitude (us).

Indexing (which tick a frame belongs to): by the frames' rolling counter where they have one
(LEG_STATE's 4-bit ALIVE, BODY_COMMAND's 4-bit COUNTER, +1 per tick at the sender, lost frames
included): the counter's step from the previous frame is the number of ticks between them.
So a missing frame leaves a hole and the index after it is still right, and a frame any
amount late, or frames bunched up by a starved machine (under emulation a tick 10-40 ms late
followed by quick ones, and stalls of a quarter second, are common), stay on their own ticks.
Only a gap of 16 nominal periods or more could hide whole turns of the counter (16 lost
frames in a row, or a node held up that long): when the node's other intervals keep the
schedule (a bus, the simulator) the time says how many turns were lost; when they are
irregular themselves (a starved VM: intervals of 0 to 80 ms, hold-ups of a quarter second
followed by bursts), the gap is taken for a hold-up and no tick counted as missing. Without a counter (use_counter=False, or a frame too short to hold it) the
time alone decides: each frame's time since the node's first frame is rounded to the line
fitted so far (the nominal period before there is one), which follows any realistic drift
and is right while the jitter stays below half a period; beyond that frames land on a
neighbouring tick and show as duplicates and missing ticks.

What the stamps mean decides what the phase means: the simulator's lockstep can.log stamps
every frame of a tick with the tick's start (all nodes at one phase, no jitter, no drift); a
kernel log (candump -L on vcan) has the time the kernel handled the frame; an end-of-frame
stamp lags the start of transmission by the frame's length on the wire (about 0.25 ms for an
8-byte LEG_STATE at 500 kbit/s, 0.15 ms for the 3-byte BODY_COMMAND), so two legs' relative
phase is unaffected but the body's is shifted by that difference.

    clocks = clocks_from_log("out/run/can.log")          # {node: NodeClock}
    print("\\n".join(format_clocks(clocks)))
    timing_table(clocks, seed=1)   # the simulator's [timing] table of these clocks
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterable, Optional, Union

import numpy as np

from . import protocol

NODES = protocol.LEGS + ("BODY",)
Reference = Union[str, float]


@dataclass
class NodeClock:
    node: str
    frame_id: int
    nominal_us: float
    frames: int
    ticks: int
    missing: int
    gaps: int
    duplicates: int
    indexed_by: str                  # "counter" or "time"
    t0_s: Optional[float]            # the fitted time of tick 0 (the node's first frame), s
    period_us: Optional[float]
    drift_ppm: Optional[float]
    phase_us: Optional[float]
    jitter_sd_us: Optional[float]
    jitter_max_us: Optional[float]

    @property
    def phase_ms(self) -> Optional[float]:
        return None if self.phase_us is None else self.phase_us / 1000.0

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class _Msg:
    node: str
    frame_id: int
    nominal_us: float
    counter_start: int               # bit position of the rolling counter (little endian)
    counter_bits: int


def node_messages(db=None) -> dict[int, _Msg]:
    """frame id -> the cyclic message each node sends once per tick, from the DBC."""
    db = db or protocol.load_dbc()
    out = {}
    for node in NODES:
        name, counter = ("BODY_COMMAND", "COUNTER") if node == "BODY" else (f"LEG_STATE_{node}", "ALIVE")
        m = db.get_message_by_name(name)
        sig = m.get_signal_by_name(counter)
        if sig.byte_order != "little_endian" or sig.is_signed:  # pragma: no cover - the DBC says so
            raise ValueError(f"{name}.{counter}: expected an unsigned little-endian counter")
        out[m.frame_id] = _Msg(node, m.frame_id, float(m.cycle_time) * 1000.0, sig.start, sig.length)
    return out


def _fields(m) -> Optional[tuple[float, int, bytes]]:
    """(time s, id, data) of a python-can Message or a canlog.Frame; None for an extended,
    remote or error frame (the protocol's cyclic frames are none of those)."""
    if hasattr(m, "arbitration_id"):
        if m.is_extended_id or m.is_remote_frame or m.is_error_frame:
            return None
        return float(m.timestamp), int(m.arbitration_id), bytes(m.data)
    if getattr(m, "extended", False):
        return None
    return float(m.t), int(m.can_id), bytes(m.data)


def _counter(msg: _Msg, data: bytes) -> Optional[int]:
    need = (msg.counter_start + msg.counter_bits + 7) // 8
    if len(data) < need:
        return None
    return (int.from_bytes(data[:need], "little") >> msg.counter_start) & ((1 << msg.counter_bits) - 1)


def _fit(k: np.ndarray, t_us: np.ndarray) -> tuple[float, float]:
    """Least-squares line t = a + p * k: (a, p)."""
    kc = k - k.mean()
    p = float(np.dot(kc, t_us - t_us.mean()) / np.dot(kc, kc))
    return float(t_us.mean() - p * k.mean()), p


def _index_by_counter(t_us: np.ndarray, nominal_us: float, counters: list[int], modulo: int) -> np.ndarray:
    """The tick index of each frame from its rolling counter: the counter's step from the
    previous frame is the number of ticks between them, lateness and bunching aside.

    Only a gap long enough to hide whole turns of the counter (`modulo` nominal periods or
    more) is ambiguous: `modulo` lost frames of a node that kept its schedule, or a node that
    was held up and then caught up (absolute deadlines: a burst of quick ticks), as a starved
    machine does. The node's other intervals decide: when they keep the schedule (their median
    distance from counter step x nominal period is under a quarter period) the time says how
    many turns were lost; when they are irregular themselves, the gap is taken for a hold-up."""
    n = len(t_us)
    k = np.zeros(n, dtype=np.int64)
    turns = np.zeros(n, dtype=np.int64)
    off = []
    for i in range(1, n):
        d = (counters[i] - counters[i - 1]) % modulo
        dt = t_us[i] - t_us[i - 1]
        k[i] = k[i - 1] + d
        turns[i] = max(0, int(round((dt / nominal_us - d) / modulo)))
        if not turns[i]:
            off.append(abs(dt - d * nominal_us))
    if turns.any() and off and float(np.median(off)) < nominal_us / 4:
        k += np.cumsum(turns) * modulo
    return k


def _index_by_time(t_us: np.ndarray, nominal_us: float) -> np.ndarray:
    """The tick index of each frame (t_us relative to the first frame, sorted) by time alone:
    rounded to the line fitted so far (running sums; the nominal period before there is one)."""
    n = len(t_us)
    k = np.zeros(n, dtype=np.int64)
    s_k = s_t = s_kk = s_kt = 0.0
    a, p = 0.0, nominal_us
    for i in range(n):
        if i >= 2 and i % 8 == 0:  # refit every few frames from the running sums
            den = i * s_kk - s_k * s_k
            if den > 0:
                p = (i * s_kt - s_k * s_t) / den
                a = (s_t - p * s_k) / i
        ki = int(round((t_us[i] - a) / p)) if i else 0
        k[i] = ki
        s_k += ki
        s_t += t_us[i]
        s_kk += ki * ki
        s_kt += ki * t_us[i]
    return k


def _one(msg: _Msg, times: list[float], data: list[bytes], use_counter: bool) -> dict:
    order = np.argsort(np.asarray(times), kind="stable")
    t = np.asarray(times, dtype=np.float64)[order]
    t_first = float(t[0])
    t_us = (t - t_first) * 1e6
    counters = None
    if use_counter:
        c = [_counter(msg, data[i]) for i in order]
        if all(x is not None for x in c):
            counters = c
    if counters is not None:
        k = _index_by_counter(t_us, msg.nominal_us, counters, 1 << msg.counter_bits)
    else:
        k = _index_by_time(t_us, msg.nominal_us)
    uniq = np.unique(k)
    k = k - uniq[0]  # a frame early enough to index below the first one starts the count
    uniq = uniq - uniq[0]
    ticks = int(uniq[-1]) + 1
    holes = np.diff(uniq) - 1
    out = dict(node=msg.node, frame_id=msg.frame_id, nominal_us=msg.nominal_us, frames=len(t), ticks=ticks,
               missing=int(holes.sum()), gaps=int((holes > 0).sum()), duplicates=len(t) - len(uniq),
               indexed_by="counter" if counters is not None else "time", t0_s=None, period_us=None,
               drift_ppm=None, phase_us=None, jitter_sd_us=None, jitter_max_us=None)
    if len(uniq) < 2 or len(t) < 3:
        return out
    a, p = _fit(k.astype(np.float64), t_us)
    r = t_us - (a + p * k)
    out.update(t0_s=t_first + a / 1e6, period_us=p, drift_ppm=(msg.nominal_us / p - 1.0) * 1e6,
               jitter_sd_us=float(np.std(r)), jitter_max_us=float(np.max(np.abs(r))))
    return out


def _phase(t0_s: float, t_ref_s: float, period_us: float) -> float:
    ph = math.fmod((t0_s - t_ref_s) * 1e6, period_us)
    if ph < 0:
        ph += period_us
    # a node at the reference's own phase must say 0, not 9999.999999 (float rounding)
    if ph < 1e-3 or period_us - ph < 1e-3:
        ph = 0.0
    return ph


def tick_clocks(frames: Iterable, reference: Reference = "L1", use_counter: bool = True,
                db=None) -> dict[str, NodeClock]:
    """The tick clock of every node that sent its cyclic message in `frames` (python-can
    Messages, e.g. from can.LogReader, or canlog.Frames), in NODES order. See the module
    docstring for the figures and `reference`; a reference node that is not in the log leaves
    every phase None."""
    msgs = node_messages(db)
    times: dict[int, list[float]] = {}
    data: dict[int, list[bytes]] = {}
    t_first = None
    for m in frames:
        f = _fields(m)
        if f is None:
            continue
        t, fid, d = f
        t_first = t if t_first is None or t < t_first else t_first
        if fid in msgs:
            times.setdefault(fid, []).append(t)
            data.setdefault(fid, []).append(d)
    raw = {msgs[fid].node: _one(msgs[fid], times[fid], data[fid], use_counter) for fid in times}
    if isinstance(reference, str) and reference in NODES:
        t_ref = raw[reference]["t0_s"] if reference in raw else None
    elif reference == "first":
        t_ref = t_first
    elif reference == "absolute":
        t_ref = 0.0
    elif isinstance(reference, (int, float)) and not isinstance(reference, bool):
        t_ref = float(reference)
    else:
        raise ValueError(f"reference {reference!r}: a node ({', '.join(NODES)}), 'first', 'absolute' or a time in s")
    out = {}
    for node in NODES:
        if node not in raw:
            continue
        c = raw[node]
        if t_ref is not None and c["t0_s"] is not None:
            # "absolute" is 0 s of the log's clock, far outside the log: there the slope's
            # error times thousands of periods would decide, so the nominal period is used
            c["phase_us"] = _phase(c["t0_s"], t_ref, c["nominal_us"] if reference == "absolute" else c["period_us"])
        out[node] = NodeClock(**c)
    return out


def clocks_from_log(path: Union[str, Path], reference: Reference = "L1", use_counter: bool = True,
                    db=None) -> dict[str, NodeClock]:
    """tick_clocks of a candump -L log file (or any log python-can's LogReader reads)."""
    import can

    return tick_clocks(can.LogReader(str(path)), reference, use_counter, db)


def as_dict(clocks: dict[str, NodeClock], reference: Reference = "L1") -> dict:
    """JSON-ready: {"reference": ..., "nodes": {node: figures}}."""
    return {"reference": reference, "nodes": {n: c.as_dict() for n, c in clocks.items()}}


def _f(v: Optional[float], fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def format_clocks(clocks: dict[str, NodeClock], reference: Reference = "L1") -> list[str]:
    """One line per node: period, drift, phase, jitter, frames and gaps."""
    ref = reference if isinstance(reference, str) else f"t = {reference} s"
    out = [f"tick clocks (period and jitter in us, drift in ppm of the nominal period, phase in ms after {ref}):"]
    for n, c in clocks.items():
        out.append(f"  {n:<4} period {_f(c.period_us, '9.2f')} drift {_f(c.drift_ppm, '+8.1f')} "
                   f"phase {_f(c.phase_ms, '7.3f')} jitter sd {_f(c.jitter_sd_us, '7.1f')} "
                   f"max {_f(c.jitter_max_us, '7.1f')}  frames {c.frames}/{c.ticks}, "
                   f"{c.missing} missing in {c.gaps} gaps" + (f", {c.duplicates} duplicates" if c.duplicates else ""))
    return out


def timing_table(clocks: dict[str, NodeClock], seed: int = 1) -> dict[str, Any]:
    """The simulator's scenario table [timing] that gives its nodes these clocks:

        mode = "async", seed = N,
        phase_ms  = [L1, L2, L3, R1, R2, R3, BODY]   the phases above (relative to whatever
                                                      `reference` was), each in [0, nominal
                                                      period): 10 ms for a leg, 20 for the body
        drift_ppm = [seven values]                    the drifts above
        jitter_us = X                                 one figure for every node: the
                                                      simulator's jitter is uniform in
                                                      [0, X], whose sd is X / sqrt(12), so
                                                      X = sqrt(12) x the root mean square
                                                      of the seven jitter_sd_us

    Raises ValueError when a node is missing or has too few frames for a line."""
    bad = [n for n in NODES if n not in clocks or clocks[n].period_us is None or clocks[n].phase_us is None]
    if bad:
        raise ValueError(f"no tick clock for {', '.join(bad)}: too few frames of its cyclic message, "
                         "or no frame of the reference node")
    phase = []
    for n in NODES:
        c = clocks[n]
        ph = round(math.fmod(c.phase_us, c.nominal_us) / 1000.0, 3)
        phase.append(0.0 if ph >= c.nominal_us / 1000.0 else ph)  # rounding must not reach the period
    sd = [clocks[n].jitter_sd_us for n in NODES]
    return {"mode": "async", "seed": int(seed), "phase_ms": phase,
            "drift_ppm": [round(clocks[n].drift_ppm, 1) for n in NODES],
            "jitter_us": round(math.sqrt(12.0 * sum(x * x for x in sd) / len(sd)), 1)}


def timing_toml(table: dict[str, Any]) -> str:
    """The [timing] table as TOML text, for a scenario file."""
    def v(x):
        if isinstance(x, str):
            return f'"{x}"'
        if isinstance(x, list):
            return "[" + ", ".join(v(e) for e in x) + "]"
        return repr(x)

    lines = ["[timing]", "# nodes L1, L2, L3, R1, R2, R3, BODY"]
    lines += [f"{k} = {v(table[k])}" for k in ("mode", "seed", "phase_ms", "drift_ppm", "jitter_us")]
    return "\n".join(lines) + "\n"
