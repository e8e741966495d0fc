"""Faults on the simulated bus and in the leg boards (issue 9, docs/faults.md).

A scenario lists its faults as [[fault]] tables (or `walknet-sim run --fault KIND:k=v,...`):

    fault_seed = 1          # the one seed of every random draw below
    [[fault]]
    kind = "loss"           # loss | burst | delay | reset | silent | deaf | babble | rogue | bus_off
    p = 0.10                # loss: probability per frame and receiving node
    leg = "R2"              # the node concerned, "BODY" for the body node (loss: only frames to
                            # this receiver, when given; rogue: the leg whose id it claims)
    t_s = 5.0               # start, s (default 0)
    duration_s = 2.0        # s (default: to the end of the run; a reset is instantaneous)
    ticks = 3               # delay, control ticks
    rate_hz = 2000          # babble, frames per second

What each kind does (all of it happens on the lockstep bus, simbus.Arbiter, which this
module drives through its hooks; a leg's firmware is never told):
  loss     each frame is lost to each receiving node with probability p (to `leg` only, if
           given): a frame lost to one node still reaches the others and the log. The
           sniffer (can.log) is a perfect listener and loses nothing.
  burst    the bus is unusable: no bit goes out; frames wait in their mailboxes, a newer
           frame of the same id supersedes the waiting one, so the newest state goes out
           when the burst is over and the frames of the burst are lost.
  delay    `leg`'s frames reach the bus `ticks` control ticks after it sent them (in order;
           when the window ends the held frames go out at once).
  reset    `leg`'s MCU restarts at t_s: wn_node_init on the same struct (all state lost),
           its receive FIFO and mailboxes emptied; it starts again from its sensors and the
           frames it hears.
  silent   `leg`'s transmitter is dead: it runs and hears, nothing it sends reaches the bus.
  deaf     `leg`'s receiver is dead: it sends, it hears nothing.
  babble   a broken node floods the bus with rate_hz frames of id BABBLE_ID (8 seeded random
           bytes each): it wins arbitration over everything but EMERGENCY_STOP (0x001-0x007).
  rogue    a second board configured as `leg` (a firmware node of that leg, on the bench:
           its sensors read the rest posture, it hears the bus) sends that leg's frames.
  bus_off  from t_s every frame `leg` sends is destroyed by an error frame and retransmitted;
           each error adds 8 to its transmit error counter, at 256 it goes bus-off (sends
           nothing); at t_s + duration_s it recovers (128 x 11 recessive bits, well inside a
           tick) with the counter at 0.
Determinism: every draw comes from random.Random generators seeded by the scenario's
fault_seed (string seeds, independent of PYTHONHASHSEED), in a fixed order (frames in send
order, receivers in the order their Bus was opened), so a run is byte for byte repeatable.
"""
from __future__ import annotations

import collections
import random
from dataclasses import dataclass, fields
from typing import Any, Optional

from .firmware import LEGS
from .scenario import ScenarioError, _check_type

KINDS = ("loss", "burst", "delay", "reset", "silent", "deaf", "babble", "rogue", "bus_off")
BODY = "BODY"
NODES = (*LEGS, BODY)
BABBLE_ID = 0x008
"""The babbler's id: function 0 (the emergency stops' range), node 8 (no such node). It beats
BODY_COMMAND (0x017) and every leg frame, and loses to every EMERGENCY_STOP (0x001-0x007)."""
TEC_BUS_OFF = 256
"""CAN: a transmit error counter above 255 puts the controller bus-off."""
TEC_PER_ERROR = 8

# Keys each kind takes besides kind, t_s and (except reset) duration_s: (required, optional)
_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "loss": (("p",), ("leg",)),
    "burst": ((), ()),
    "delay": (("leg", "ticks"), ()),
    "reset": (("leg",), ()),
    "silent": (("leg",), ()),
    "deaf": (("leg",), ()),
    "babble": (("rate_hz",), ()),
    "rogue": (("leg",), ()),
    "bus_off": (("leg",), ()),
}
# Which nodes `leg` may name: the body node has no firmware to reset, hears nothing the
# harness uses, and a rogue body is not a leg's id.
_LEG_ONLY = {"reset", "deaf", "rogue"}
TICKS_MAX = 100
RATE_MAX_HZ = 20_000.0


@dataclass
class Fault:
    kind: str = "loss"
    p: Optional[float] = None
    leg: Optional[str] = None
    t_s: float = 0.0
    duration_s: Optional[float] = None
    ticks: Optional[int] = None
    rate_hz: Optional[float] = None

    def window_ms(self) -> tuple[int, Optional[int]]:
        """[start, end) in ms; end None = to the end of the run."""
        t0 = int(round(self.t_s * 1000.0))
        return t0, (None if self.duration_s is None else t0 + int(round(self.duration_s * 1000.0)))

    def label(self) -> str:
        parts = [f"{k}={getattr(self, k)}" for k in ("p", "leg", "ticks", "rate_hz") if getattr(self, k) is not None]
        parts.append(f"t_s={self.t_s:g}")
        if self.duration_s is not None:
            parts.append(f"duration_s={self.duration_s:g}")
        return f"{self.kind}:" + ",".join(parts)


_TYPES = {"kind": str, "p": float, "leg": str, "t_s": float, "duration_s": float, "ticks": int, "rate_hz": float}


def parse_tables(value: Any, run_s: Optional[float] = None) -> list[Fault]:
    """The [[fault]] array of a scenario, validated (ScenarioError names the key)."""
    if not isinstance(value, list):
        raise ScenarioError("scenario key 'fault': expected an array of tables ([[fault]])")
    return [parse_table(item, i) for i, item in enumerate(value)]


def parse_table(item: Any, i: int) -> Fault:
    where = f"fault[{i}]"
    if not isinstance(item, dict):
        raise ScenarioError(f"scenario key '{where}': expected a table")
    kind = item.get("kind")
    if kind not in KINDS:
        raise ScenarioError(f"scenario key '{where}.kind': one of {', '.join(KINDS)}, got {kind!r}")
    required, optional = _KEYS[kind]
    allowed = {"kind", "t_s", *required, *optional} | (set() if kind == "reset" else {"duration_s"})
    f = Fault(kind=kind)
    for key, v in item.items():
        if v is None and key in _TYPES:  # null (the scenario.json of earlier versions): left out
            continue
        if key not in allowed:
            raise ScenarioError(f"unknown scenario key '{where}.{key}' (known for kind '{kind}': "
                                f"{', '.join(sorted(allowed))})")
        setattr(f, key, _check_type(f"{where}.{key}", v, _TYPES[key]))
    for key in required:
        if getattr(f, key) is None:
            raise ScenarioError(f"scenario key '{where}.{key}': required for kind '{kind}'")
    _check_values(f, where)
    return f


def _check_values(f: Fault, where: str) -> None:
    if f.p is not None and not 0.0 < f.p <= 1.0:
        raise ScenarioError(f"scenario key '{where}.p': a probability in (0, 1], got {f.p}")
    if f.leg is not None:
        names = LEGS if f.kind in _LEG_ONLY else NODES
        if f.leg not in names:
            raise ScenarioError(f"scenario key '{where}.leg': one of {', '.join(names)} for kind "
                                f"'{f.kind}', got {f.leg!r}")
    if f.t_s < 0.0:
        raise ScenarioError(f"scenario key '{where}.t_s': must be >= 0, got {f.t_s}")
    if f.duration_s is not None and not f.duration_s > 0.0:
        raise ScenarioError(f"scenario key '{where}.duration_s': must be > 0, got {f.duration_s}")
    if f.ticks is not None and not 1 <= f.ticks <= TICKS_MAX:
        raise ScenarioError(f"scenario key '{where}.ticks': from 1 to {TICKS_MAX}, got {f.ticks}")
    if f.rate_hz is not None and not 0.0 < f.rate_hz <= RATE_MAX_HZ:
        raise ScenarioError(f"scenario key '{where}.rate_hz': from 0 to {RATE_MAX_HZ:g} frames/s, got {f.rate_hz}")


def check_run(faults: list[Fault], duration_s: float, interface: str) -> None:
    """What can only be checked against the rest of the scenario."""
    if faults and interface != "walknet-sim":
        raise ScenarioError(f"scenario key 'fault': faults need the lockstep bus (bus.interface = "
                            f"'walknet-sim'), got {interface!r}")
    for i, f in enumerate(faults):
        if f.t_s >= duration_s:
            raise ScenarioError(f"scenario key 'fault[{i}].t_s': {f.t_s} s is not inside the run "
                                f"({duration_s} s)")


def _cli_value(text: str) -> Any:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_cli(spec: str) -> dict[str, Any]:
    """`--fault loss:p=0.1` / `--fault reset:leg=R2,t_s=5` as the table it stands for."""
    kind, _, rest = spec.partition(":")
    table: dict[str, Any] = {"kind": kind.strip()}
    for part in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = part.partition("=")
        if not eq or not key.strip():
            raise ScenarioError(f"--fault {spec!r}: expected KIND:key=value,key=value, got {part!r}")
        table[key.strip()] = _cli_value(value.strip())
    return table


def to_tables(faults: list[Fault]) -> list[dict[str, Any]]:
    return [{k.name: getattr(f, k.name) for k in fields(f) if getattr(f, k.name) is not None} for f in faults]


# -------------------------------------------------------------------------------------------
# The run-time side: hooks of simbus.Arbiter
# -------------------------------------------------------------------------------------------

class _Window:
    def __init__(self, f: Fault):
        self.fault = f
        self.t0, self.t1 = f.window_ms()

    def active(self, now_ms: int) -> bool:
        return now_ms >= self.t0 and (self.t1 is None or now_ms < self.t1)


class FaultInjector:
    """Applies a scenario's faults to one run's LegNetwork on the lockstep bus."""

    def __init__(self, faults: list[Fault], seed: int, net, fw, period_ms: int, channel: str,
                 timed: bool = False):
        from . import simbus, timing  # the walknet-sim bus is the only one faults apply to

        self.net, self.fw, self.period_ms = net, fw, period_ms
        # timed: the bus in time of an asynchronous run (timing.TimedArbiter); on_tick is then
        # called on the run's 10 ms grid of global time, and a reset happens at the first
        # grid instant at or after its t_s, at the leg's own clock reading.
        self.timed = timed
        self.windows = [_Window(f) for f in faults]
        self.by_kind: dict[str, list[_Window]] = collections.defaultdict(list)
        for w in self.windows:
            self.by_kind[w.fault.kind].append(w)
        self.loss_rng = random.Random(f"walknet-faults:{seed}:loss")
        self.babble_rng = random.Random(f"walknet-faults:{seed}:babble")
        # Without faults the arbiter runs with no hooks: arbitration and the bit budget stay,
        # and no frame pays a Python call per receiver for a fault that is not there.
        arbiter_class = timing.TimedArbiter if timed else simbus.Arbiter
        self.arbiter = arbiter_class(channel, period_ms, hooks=self if self.windows else None)
        self.counts = {n: collections.Counter() for n in (*NODES, "BABBLE", "ROGUE")}
        self.carried = {leg: collections.Counter() for leg in LEGS}  # firmware counters before a reset
        self.tec: dict[str, int] = collections.Counter()
        self.bus_off: set[str] = set()
        self.delayed: dict[str, collections.deque] = collections.defaultdict(collections.deque)
        self.babble_credit = 0.0
        self.rogues: dict[int, Any] = {}
        self.resets_done: set[int] = set()
        a = self.arbiter
        a.name(net.sniffer.bus, "sniffer")
        for leg, nb in net.nodes.items():
            a.name(nb.bus, leg)
        a.name(net.body.bus, BODY)
        self.babbler = simbus.SimBus(channel)  # the babbling node's own attachment
        a.name(self.babbler, "BABBLE")
        for i, w in enumerate(self.windows):
            if w.fault.kind == "rogue":
                self.rogues[i] = self._make_rogue(w.fault.leg, channel)
        simbus.attach_arbiter(channel, a)

    def _make_rogue(self, leg: str, channel: str):
        from .bus import NodeBus
        from .simbus import SimBus

        nb = NodeBus(self.fw.node(leg, 0), SimBus(channel))
        self.arbiter.name(nb.bus, "ROGUE")
        g = self.fw.config(leg)["geometry"]
        nb.rogue_q16 = [round(q * 65536.0) for q in g["q_rest"]]  # a board on the bench
        nb.rogue_on = False
        return nb

    # -- which faults apply ---------------------------------------------------------------
    def _active(self, kind: str, now_ms: int, node: Optional[str] = None):
        for w in self.by_kind.get(kind, ()):
            if w.active(now_ms) and (node is None or w.fault.leg == node):
                yield w

    # -- hooks of simbus.Arbiter ----------------------------------------------------------
    def on_tick(self, now_ms: int, arbiter) -> None:
        """Before the tick's arbitration: resets due at the next tick, bus-off recovery,
        delayed frames due, the babbler's and the rogue's frames."""
        nxt = now_ms if self.timed else now_ms + self.period_ms
        for i, w in enumerate(self.windows):
            f = w.fault
            if f.kind == "reset" and i not in self.resets_done and w.t0 <= nxt:
                self.resets_done.add(i)
                self._reset(f.leg, max(w.t0, now_ms), arbiter)
        for node in list(self.bus_off):
            if not any(self._active("bus_off", now_ms, node)):
                self.bus_off.discard(node)  # recovered: 128 x 11 recessive bits, counter cleared
                self.tec[node] = 0
        for node, line in self.delayed.items():
            holding = any(self._active("delay", now_ms, node))
            while line and (not holding or line[0][0] <= now_ms):
                _, seq, msg = line.popleft()
                arbiter.enqueue(node, msg, seq)
        self._babble(now_ms, arbiter)
        for i, nb in self.rogues.items():
            self._rogue_tick(self.windows[i], nb, now_ms)

    def on_send(self, sender: str, msg, seq: int, now_ms: int) -> bool:
        """False: the frame does not reach the bus now (dropped, or held by a delay)."""
        if any(self._active("silent", now_ms, sender)) or sender in self.bus_off:
            self.counts.get(sender, self.counts["BABBLE"])["dropped"] += 1
            return False
        for w in self._active("delay", now_ms, sender):
            self.delayed[sender].append((now_ms + w.fault.ticks * self.period_ms, seq, msg))
            self.counts[sender]["delayed"] += 1
            return False
        return True

    def budget(self, now_ms: int, bits: int) -> int:
        return 0 if any(self._active("burst", now_ms)) else bits

    def corrupted(self, sender: str, now_ms: int) -> bool:
        return sender not in self.bus_off and any(self._active("bus_off", now_ms, sender))

    def on_error(self, sender: str, now_ms: int) -> bool:
        self.tec[sender] += TEC_PER_ERROR
        self.counts[sender]["error_frames"] += 1
        if self.tec[sender] >= TEC_BUS_OFF:
            self.bus_off.add(sender)
            self.counts[sender]["bus_off_events"] += 1
            return True
        return False

    def on_receive(self, receiver: str, sender: str, msg) -> bool:
        if receiver not in self.counts or receiver in ("BABBLE", "ROGUE"):
            return True  # the sniffer, the babbler and the rogue hear everything
        now = self.arbiter.now_ms
        if any(self._active("deaf", now, receiver)):
            self.counts[receiver]["lost"] += 1
            return False
        for w in self._active("loss", now):
            leg = w.fault.leg
            if (leg is None or leg == receiver) and self.loss_rng.random() < w.fault.p:
                self.counts[receiver]["lost"] += 1
                return False
        return True

    # -- the faults that act on nodes ------------------------------------------------------
    def _reset(self, leg: str, at_ms: int, arbiter) -> None:
        nb = self.net.nodes[leg]
        before = nb.node.counters()
        self.carried[leg].update({k: v for k, v in before.items()})
        arbiter.flush_sender(leg)
        self.delayed.pop(leg, None)
        clock = getattr(nb, "clock", None)  # an asynchronous run: the leg's own ms counter
        nb.reset(clock.local_ms(at_ms * 1000) if clock is not None else at_ms)
        self.counts[leg]["resets"] += 1

    def _babble(self, now_ms: int, arbiter) -> None:
        from .bus import message

        rate = sum(w.fault.rate_hz for w in self._active("babble", now_ms))
        if not rate:
            self.babble_credit = 0.0
            return
        self.babble_credit += rate * self.period_ms / 1000.0
        n = int(self.babble_credit)
        self.babble_credit -= n
        rnd = self.babble_rng
        for _ in range(n):
            self.babbler.send(message(BABBLE_ID, bytes(rnd.getrandbits(8) for _ in range(8)), now_ms))
        self.counts["BABBLE"]["sent"] += n

    def _rogue_tick(self, w: _Window, nb, now_ms: int) -> None:
        if not w.active(now_ms):
            nb.bus.drain()  # not powered: what it would hear is gone
            nb.rogue_on = False
            return
        if not nb.rogue_on:  # powered up now: boots like any board
            nb.bus.drain()
            nb.reset(now_ms)
            nb.rogue_on = True
        q = nb.rogue_q16
        nb.step_q16(now_ms, q[0], q[1], q[2], 1)
        nb.send_pending(now_ms)
        self.counts["ROGUE"]["sent"] += 1

    # -- what the run reports --------------------------------------------------------------
    def report(self) -> dict[str, Any]:
        nodes = {}
        for name in NODES:
            c = self.counts[name]
            row = {"lost": c["lost"], "dropped": c["dropped"] + self.arbiter.superseded_by.get(name, 0),
                   "delayed": c["delayed"], "error_frames": c["error_frames"],
                   "bus_off_events": c["bus_off_events"], "resets": c["resets"]}
            if name in self.net.nodes:
                fwc = collections.Counter(self.carried[name])
                fwc.update(self.net.nodes[name].node.counters())
                row.update(stale=fwc["stale_events"], alive_drops=fwc["alive"], own_id_conflicts=fwc["own_id"],
                           unknown_id_drops=fwc["unknown_id"])
            nodes[name] = row
        return {
            "applied": [dict(to_tables([w.fault])[0], label=w.fault.label()) for w in self.windows],
            "nodes": nodes,
            "babble_frames_sent": self.counts["BABBLE"]["sent"],
            "rogue_ticks": self.counts["ROGUE"]["sent"],
            "bus": dict(self.arbiter.stats, bits_per_tick=self.arbiter.bits_per_tick),
        }

    def close(self) -> None:
        self.babbler.shutdown()
        for nb in self.rogues.values():
            nb.bus.shutdown()


def install(sc, net, fw, period_ms: int) -> Optional[FaultInjector]:
    """Arbitration, bus time and the scenario's faults on a run's walknet-sim bus: per tick
    (simbus.Arbiter) in lockstep, in microseconds (timing.TimedArbiter) in an asynchronous
    run. None on any other interface, which the scenario check allows only without faults."""
    if sc.bus.interface != "walknet-sim":
        return None
    return FaultInjector(list(sc.fault), sc.fault_seed, net, fw, period_ms, sc.bus.channel,
                         timed=sc.timing.mode == "async")


def observe_run(data: dict[str, Any], out_dir) -> tuple[dict[str, Any], list[dict[str, set[str]]]]:
    """Run a scenario (a dict, as in a scenario file) into out_dir and read after every tick
    (every 10 ms of the run's grid in an asynchronous run) which neighbours each leg's firmware holds valid: (summary, per tick {leg: valid
    neighbours}). It only observes, so the run is the one `walknet-sim run` makes; the fault
    tests and tools/experiment_faults.py measure detection and rejoin ticks with it."""
    from pathlib import Path

    from .scenario import from_dict
    from .simulation import Run

    r = Run(from_dict(data), Path(out_dir))
    tables: list[dict[str, set[str]]] = []
    r.on_sample = lambda k: tables.append({leg: nb.node.valid_neighbours() for leg, nb in r.net.nodes.items()})
    try:
        summary = r.run()
    finally:
        r.plant.close()
    return summary, tables
