"""Time for an asynchronous run: one clock per node, the event queue, the bus in time.

Six real leg boards do not tick together. Each has its own oscillator (the Blue Pill's 8 MHz
crystal is within about +-50 ppm; the internal RC oscillator a board falls back to is +-1 %
at 25 C and -2 % .. +2.5 % over temperature, STM32F103 datasheet DS5319), was powered up at
its own moment, and starts each 10 ms tick a little late when its main loop was busy. This
module models exactly that, and nothing global reaches a node through it:

  - global time is one integer in microseconds (`t_us`), the plant's and the bus's;
  - node n's oscillator runs fast by drift_n (ppm): its local clock reads
    (t_us - phase_n) x (1 + drift_n) microseconds; tick k starts when the local clock reads
    k x period (10 ms for a leg, 20 ms for the body node's BODY_COMMAND), plus a jitter drawn
    per tick, uniformly in [0, jitter_us] (the main loop started late);
  - the node's `now_ms` at that tick is its own local time in ms, so every timer and every
    staleness check in the firmware runs on the node's clock, as on a board;
  - a frame a node sends at t enters arbitration; when the bus is free, the lowest id among
    the frames pending wins (CAN: dominant bits win), the wire is busy for its bits at
    500 kbit/s (protocol.frame_bits: worst-case stuffing and the interframe space), each
    receiver has it in its receive queue at its end-of-frame time and takes it at its own
    next tick; a node's newer frame of the same id replaces one that still waits (its
    mailbox is refilled with the newer state);
  - can.log stamps every frame with its end-of-frame time in microseconds.

What it does not model: the time a node needs to compute its tick (about 0.1 ms on the
Cortex-M3, docs/boards.md; its frames go out at the tick's start), clock drift that changes
during a run (temperature), bit-level events (stuff bits of the actual payload, error
counters other than the faults' own), and receive FIFO overruns (docs/timing.md).

`lockstep` (every node at phase 0, no drift, no jitter, every frame delivered exactly one
tick later) is the loop of simulation.py that every earlier result came from; it stays for
bit-exact comparisons (host against board, QEMU, golden vectors).

Determinism: every draw comes from random.Random generators seeded from the [timing] seed
with string seeds (independent of PYTHONHASHSEED), one generator per node, so the same
scenario gives the same times, the same frames and the same can.log byte for byte.
"""

from __future__ import annotations

import collections
import heapq
import random
from dataclasses import dataclass
from typing import Any, Optional, Union

from . import protocol, simbus

NODES = ("L1", "L2", "L3", "R1", "R2", "R3", "BODY")
"""The nodes of the time model, in the order of the seven-value keys (phase_ms, drift_ppm)."""
LEG_PERIOD_US = 10_000
"""A leg's control period (wn_config_t.movement.control_period_ms = 10)."""
BODY_PERIOD_US = 20_000
"""The body node's BODY_COMMAND cycle (GenMsgCycleTime of BODY_COMMAND in the DBC)."""
MODES = ("async", "lockstep")
DRIFT_MAX_PPM = 50_000.0
"""The largest drift a [timing] table may ask for (5 %: past any oscillator of a working board)."""
BITRATE = simbus.BITRATE
ERROR_FRAME_BITS = simbus.ERROR_FRAME_BITS
REALISTIC = {"phase_ms": "random", "drift_ppm": 50.0, "jitter_us": 200.0}
"""The default: random power-up phases, crystals (+-50 ppm), 200 us of main-loop jitter."""
STRESS = {"phase_ms": "random", "drift_ppm": 20_000.0, "jitter_us": 1000.0}
"""The internal RC oscillator over temperature (+-2 %) and 1 ms of jitter."""


class TimingError(ValueError):
    """A [timing] table that cannot be run; the message names the key."""


@dataclass
class Timing:
    """The [timing] table of a scenario."""

    mode: str = "async"
    seed: int = 1
    phase_ms: Union[str, list[float]] = "random"   # "random" or seven values in [0, period)
    drift_ppm: Union[float, list[float]] = 50.0    # a bound (uniform in +-bound) or seven values
    jitter_us: float = 200.0                       # each tick starts up to this much late


def _number(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TimingError(f"scenario key '{key}': expected a number, got {v!r}")
    if v != v or v in (float("inf"), float("-inf")):
        raise TimingError(f"scenario key '{key}': expected a finite number, got {v!r}")
    return float(v)


def _seven(key: str, v: Any) -> list[float]:
    if not isinstance(v, list) or len(v) != len(NODES):
        raise TimingError(f"scenario key '{key}': expected one number or seven "
                          f"({', '.join(NODES)}), got {v!r}")
    return [_number(f"{key}[{i}]", x) for i, x in enumerate(v)]


def period_us(node: str) -> int:
    return BODY_PERIOD_US if node == "BODY" else LEG_PERIOD_US


def parse(table: Any) -> Timing:
    """A [timing] table as a Timing, every value checked (TimingError names the key)."""
    if not isinstance(table, dict):
        raise TimingError("scenario key 'timing': expected a table")
    t = Timing()
    known = ("drift_ppm", "jitter_us", "mode", "phase_ms", "seed")
    for key, v in table.items():
        where = f"timing.{key}"
        if key not in known:
            raise TimingError(f"unknown scenario key '{where}' (known here: {', '.join(known)})")
        if key == "mode":
            if v not in MODES:
                raise TimingError(f"scenario key '{where}': one of {', '.join(MODES)}, got {v!r}")
            t.mode = v
        elif key == "seed":
            if isinstance(v, bool) or not isinstance(v, int):
                raise TimingError(f"scenario key '{where}': expected an integer, got {v!r}")
            t.seed = v
        elif key == "phase_ms":
            t.phase_ms = v if v == "random" else _seven(where, v) if isinstance(v, list) else \
                _raise(f"scenario key '{where}': \"random\" or seven numbers ({', '.join(NODES)}), got {v!r}")
        elif key == "drift_ppm":
            t.drift_ppm = _seven(where, v) if isinstance(v, list) else _number(where, v)
        else:
            t.jitter_us = _number(where, v)
    check(t)
    return t


def _raise(msg: str):
    raise TimingError(msg)


def check(t: Timing) -> None:
    """Refuse what no board can do (TimingError names the key)."""
    if t.mode not in MODES:
        raise TimingError(f"scenario key 'timing.mode': one of {', '.join(MODES)}, got {t.mode!r}")
    drifts = t.drift_ppm if isinstance(t.drift_ppm, list) else [t.drift_ppm]
    for i, d in enumerate(drifts):
        key = f"timing.drift_ppm[{i}]" if isinstance(t.drift_ppm, list) else "timing.drift_ppm"
        if not -DRIFT_MAX_PPM <= d <= DRIFT_MAX_PPM:
            raise TimingError(f"scenario key '{key}': from {-DRIFT_MAX_PPM:g} to {DRIFT_MAX_PPM:g} ppm, got {d:g}")
    if not isinstance(t.drift_ppm, list) and t.drift_ppm < 0:
        raise TimingError(f"scenario key 'timing.drift_ppm': a bound (>= 0; each node's drift is drawn "
                          f"within +-bound) or seven values, got {t.drift_ppm:g}")
    if t.jitter_us < 0:
        raise TimingError(f"scenario key 'timing.jitter_us': must be >= 0, got {t.jitter_us:g}")
    if t.jitter_us >= LEG_PERIOD_US:
        raise TimingError(f"scenario key 'timing.jitter_us': less than a whole period "
                          f"({LEG_PERIOD_US} us), got {t.jitter_us:g}")
    if isinstance(t.phase_ms, list):
        for i, (node, p) in enumerate(zip(NODES, t.phase_ms)):
            top = period_us(node) / 1000.0
            if not 0.0 <= p < top:
                raise TimingError(f"scenario key 'timing.phase_ms[{i}]': {node}'s phase in [0, {top:g}) ms, got {p:g}")


def to_table(t: Timing) -> dict[str, Any]:
    return {"mode": t.mode, "seed": t.seed, "phase_ms": t.phase_ms, "drift_ppm": t.drift_ppm,
            "jitter_us": t.jitter_us}


# -------------------------------------------------------------------------------------------
# Clocks
# -------------------------------------------------------------------------------------------

PPB = 1_000_000_000


class NodeClock:
    """One node's oscillator: when its ticks start in global time, and what it reads then.

    Integer arithmetic throughout (drift in parts per billion), so a tick's time does not
    depend on floating-point rounding."""

    def __init__(self, name: str, period: int, phase_us: int, drift_ppm: float, jitter_us: int,
                 rng: random.Random):
        self.name, self.period = name, int(period)
        self.phase_us, self.jitter_us = int(phase_us), int(jitter_us)
        self.drift_ppb = int(round(drift_ppm * 1000.0))
        self.drift_ppm = self.drift_ppb / 1000.0
        self._rate = PPB + self.drift_ppb  # local ns per global us, x 1000
        self._rng = rng
        self.k = 0           # the next tick's number
        self.ticks = 0       # ticks started so far
        self.max_jitter_us = 0

    def global_us_of_local(self, local_us: int) -> int:
        """The first global microsecond at which the local clock reads local_us."""
        return self.phase_us + -((-local_us * PPB) // self._rate)  # ceil division

    def local_us(self, t_us: int) -> int:
        return ((t_us - self.phase_us) * self._rate) // PPB

    def local_ms(self, t_us: int) -> int:
        """What the node's ms counter reads at global time t_us (0 before power-up)."""
        return max(0, self.local_us(t_us)) // 1000

    def next_tick(self) -> tuple[int, int]:
        """(global us, local now_ms) of the next tick, and advance to the one after."""
        local = self.k * self.period
        j = self._rng.randint(0, self.jitter_us) if self.jitter_us else 0
        if j > self.max_jitter_us:
            self.max_jitter_us = j
        t = self.global_us_of_local(local + j)
        self.k += 1
        self.ticks += 1
        return t, (local + j) // 1000

    def mean_period_us(self) -> float:
        """The tick period in global time (period / (1 + drift))."""
        return self.period * PPB / self._rate

    def report(self) -> dict[str, Any]:
        return {"phase_us": self.phase_us, "drift_ppm": self.drift_ppm,
                "period_us": round(self.mean_period_us(), 3), "jitter_us": self.jitter_us,
                "max_jitter_us": self.max_jitter_us, "ticks": self.ticks}


def make_clocks(t: Timing) -> dict[str, NodeClock]:
    """The seven clocks of a [timing] table (mode async), drawn from its seed."""
    draw = random.Random(f"walknet-timing:{t.seed}:clocks")
    clocks = {}
    for i, node in enumerate(NODES):
        period = period_us(node)
        phase = draw.randrange(period) if t.phase_ms == "random" else int(round(t.phase_ms[i] * 1000.0))
        phase = min(phase, period - 1)
        if isinstance(t.drift_ppm, list):
            drift = t.drift_ppm[i]
        else:
            drift = draw.uniform(-t.drift_ppm, t.drift_ppm) if t.drift_ppm else 0.0
        clocks[node] = NodeClock(node, period, phase, drift, int(round(t.jitter_us)),
                                 random.Random(f"walknet-timing:{t.seed}:jitter:{node}"))
    return clocks


class EventQueue:
    """The ticks of every node in global time order. Equal times: the node listed first
    goes first (a fixed order; the frames of ticks at one microsecond arbitrate together,
    so the order does not decide which frame wins)."""

    def __init__(self):
        self._heap: list[tuple[int, int, int, Any]] = []
        self._seq = 0

    def push(self, t_us: int, prio: int, item: Any) -> None:
        self._seq += 1
        heapq.heappush(self._heap, (t_us, prio, self._seq, item))

    def peek_time(self) -> Optional[int]:
        return self._heap[0][0] if self._heap else None

    def pop(self) -> tuple[int, int, Any]:
        t, prio, _, item = heapq.heappop(self._heap)
        return t, prio, item

    def __len__(self) -> int:
        return len(self._heap)


# -------------------------------------------------------------------------------------------
# The bus in time
# -------------------------------------------------------------------------------------------

class _OnWire:
    __slots__ = ("p", "start_us", "end_us", "corrupted")

    def __init__(self, p: "simbus._Pending", start_us: int, end_us: int, corrupted: bool):
        self.p, self.start_us, self.end_us, self.corrupted = p, start_us, end_us, corrupted


class TimedArbiter(simbus.MailboxArbiter):
    """CAN arbitration and bus time in microseconds on one walknet-sim channel.

    The loop sets `now_us` before each event and calls advance(t_us) before it: frames
    whose end of frame is at or before t_us reach their receivers (stamped with that time),
    and arbitration runs for every moment before t_us at which the bus is free and a frame
    waits. Arbitration at the current microsecond waits for advance() past it, so frames
    sent by several nodes in one microsecond compete. The same hooks as simbus.Arbiter
    (faults.FaultInjector) drop, delay, destroy or lose frames; `budget(ms, bits) == 0`
    holds the bus (a burst)."""

    def __init__(self, channel: str, period_ms: int = 10, hooks: Any = None, bitrate: int = BITRATE):
        super().__init__(channel, period_ms, bitrate, hooks)
        self.us_per_bit = 1_000_000 // bitrate
        self.on_wire: Optional[_OnWire] = None
        self.free_us = 0          # the bus is idle from here on
        self.now_us = 0           # the loop sets it before each event
        self._window_us = period_ms * 1000
        self._window_bits: dict[int, int] = collections.Counter()
        self.stats.update(max_latency_us=0, mean_latency_us=0.0)
        self._latency_sum = 0

    def _queued_now(self) -> int:
        return self.now_us

    def _send_ms(self, msg: Any) -> int:
        return self.now_us // 1000

    # -- the wire ------------------------------------------------------------------------------
    def advance(self, t_us: int) -> None:
        """Run the bus up to t_us (module docstring)."""
        while True:
            w = self.on_wire
            if w is not None:
                if w.end_us > t_us:
                    return
                self.on_wire = None
                self.free_us = w.end_us
                self._finish(w)
                continue
            pending = self.pending
            if not pending:
                return
            first = pending[0].queued
            for q in pending:
                if q.queued < first:
                    first = q.queued
            start = first if first > self.free_us else self.free_us
            if start >= t_us:
                return
            hooks = self.hooks
            if hooks is not None and hooks.budget(start // 1000, 1) == 0:
                self.free_us = (start // 1000 + 1) * 1000  # a burst: nothing goes out this ms
                continue
            p = None  # arbitration: the lowest id among the frames waiting at start (then send order)
            for q in pending:
                if q.queued <= start and (p is None or (q.can_id, q.seq) < (p.can_id, p.seq)):
                    p = q
            pending.remove(p)  # on the wire: no longer in its mailbox to be replaced
            corrupted = hooks is not None and hooks.corrupted(p.sender, start // 1000)
            bits = p.bits + (ERROR_FRAME_BITS if corrupted else 0)
            self.on_wire = _OnWire(p, start, start + bits * self.us_per_bit, corrupted)
            self._window_bits[start // self._window_us] += bits
            self.stats["bits"] += bits

    def _finish(self, w: _OnWire) -> None:
        p = w.p
        hooks = self.hooks
        self.now_ms = w.end_us // 1000
        if w.corrupted:  # destroyed: an error frame, the controller retransmits it
            self.stats["error_frames"] += 1
            if hooks.on_error(p.sender, self.now_ms):  # bus-off: its mailboxes are lost
                self.flush_sender(p.sender)
            else:
                self.pending.append(p)
            return
        latency = w.start_us - p.queued
        self._latency_sum += latency
        self.stats["frames"] += 1
        if latency > self.stats["max_latency_us"]:
            self.stats["max_latency_us"] = latency
        if latency >= self._window_us:
            self.stats["waited"] += 1
        msg = p.msg
        msg.timestamp = w.end_us / 1_000_000
        sender_bus = self.buses.get(p.sender)
        for peer in simbus._channels.get(self.channel, ()):  # every node's attachment
            if peer is sender_bus and not peer._receive_own:
                continue
            if hooks is not None and not hooks.on_receive(self.names.get(id(peer), ""), p.sender, msg):
                continue
            peer._queue.append(msg)

    def finish_stats(self) -> None:
        n = self.stats["frames"]
        self.stats["mean_latency_us"] = round(self._latency_sum / n, 1) if n else 0.0
        if self._window_bits:
            self.stats["max_tick_load"] = max(self._window_bits.values()) / self.bits_per_tick
            self.stats["saturated_ticks"] = sum(1 for b in self._window_bits.values()
                                                if b >= self.bits_per_tick - 270 // self.us_per_bit)
