"""A lockstep in-process CAN bus as a python-can interface ("walknet-sim").

python-can's `virtual` interface deep-copies every frame for every receiver and
stamps it with wall-clock time unless told otherwise; with seven nodes at 100 Hz
that alone costs more than the physics. This interface has the same semantics as
`virtual` for a simulation in one process (every Bus on a channel sees the frames
of the others, in send order) but shares one immutable Message among the receivers
and keeps the sender's timestamp, which is the simulation time. Receivers must not
mutate received messages.

Arbitration and bus time (Arbiter, issue 9). A channel may have an Arbiter attached
(attach_arbiter; the simulator attaches one to every run on this interface). Then a
send only queues the frame in its sender's transmit mailboxes, and end_tick(now_ms),
called once per control tick after every node has sent, puts on the wire what one tick
of a 500 kbit/s bus can carry:
  - the frame with the lowest id among all pending frames wins arbitration (CAN: a
    dominant bit beats a recessive one, id 0x000 is the most urgent); a sender offers
    its lowest-id pending frame, as a controller with mailbox priority by identifier
    (bxCAN TXFP = 0) does; equal ids are taken in send order;
  - every frame costs protocol.frame_bits(dlc) bits (the DBC's count: worst-case bit
    stuffing, interframe space included), the tick has bitrate x period bits; the first
    frame that does not fit in what is left of the tick, and every frame after it, waits
    for the next tick (what is left of a tick is lost: at most one frame time, 270 us);
  - a waiting periodic frame is superseded by its sender's next frame with the same id
    (the mailbox is aborted and refilled with the newer state), and counted as dropped;
  - the frames that go out in a tick reach the receivers in send order, not in
    arbitration order: in a lockstep tick every node reads them all before it steps, so
    only the set matters, and without contention (the whole tick fits, as in a fault-free
    run at 19 % load) the can.log is byte for byte the one without an arbiter.
A `hooks` object (faults.FaultInjector) may drop frames at the sender, delay them,
destroy them on the wire (error frames) or lose them at one receiver; without hooks the
arbiter only models bus time.

The package registers it as a python-can interface (entry point "can.interface" in
host_sim/pyproject.toml), so can.Bus(interface="walknet-sim", channel=...) opens it like any
other backend and python-can tools list it in can.VALID_INTERFACES.
"""

from __future__ import annotations

import collections
import heapq
import threading
from typing import Any, Optional

import can
from can import BusABC, Message

from . import protocol

_channels: dict[str, list["SimBus"]] = {}
_arbiters: dict[str, "Arbiter"] = {}
_lock = threading.Lock()

INTERFACE_NAME = "walknet-sim"
BITRATE = 500_000
"""bit/s of the simulated bus (the protocol's bus load is stated at 500 kbit/s)."""
ERROR_FRAME_BITS = 23
"""An error frame: 6 flag + up to 6 echoed flag + 8 delimiter bits + 3 interframe space."""


class SimBus(BusABC):
    """One node's attachment to a shared in-process channel."""

    def __init__(self, channel: Any = "walknet", receive_own_messages: bool = False, **kwargs: Any) -> None:
        super().__init__(channel=channel, **kwargs)
        self.channel_info = f"walknet-sim channel {channel}"
        self._channel_name = str(channel)
        self._queue: collections.deque[Message] = collections.deque()
        self._receive_own = receive_own_messages
        self._open = True
        with _lock:
            self._peers = _channels.setdefault(self._channel_name, [])
            self._peers.append(self)

    def send(self, msg: Message, timeout: Optional[float] = None) -> None:
        if not self._open:
            raise can.CanOperationError("bus is shut down")
        msg.channel = self._channel_name
        arbiter = _arbiters.get(self._channel_name)
        if arbiter is not None:
            arbiter.submit(self, msg)
            return
        self._broadcast(msg)

    def _broadcast(self, msg: Message) -> None:
        for peer in self._peers:
            if peer is not self or self._receive_own:
                peer._queue.append(msg)

    def end_tick(self, now_ms: int) -> None:
        """The end of a control tick: the channel's arbiter (if any) puts on the wire what
        fits into the tick. Without an arbiter every send was delivered at once."""
        arbiter = _arbiters.get(self._channel_name)
        if arbiter is not None:
            arbiter.end_tick(now_ms)

    def _recv_internal(self, timeout: Optional[float]) -> tuple[Optional[Message], bool]:
        if self._queue:
            return self._queue.popleft(), False
        return None, False

    def drain(self) -> list[Message]:
        """All pending frames at once, in arrival order (faster than recv() in a loop)."""
        q = self._queue
        out = list(q)
        q.clear()
        return out

    def shutdown(self) -> None:
        if self._open:
            self._open = False
            with _lock:
                self._peers.remove(self)
                if not self._peers:
                    _channels.pop(self._channel_name, None)
                    _arbiters.pop(self._channel_name, None)
        super().shutdown()


def attach_arbiter(channel: str, arbiter: "Arbiter") -> None:
    """Give a channel arbitration and bus time (until its last Bus is shut down)."""
    with _lock:
        _arbiters[str(channel)] = arbiter


class _Pending:
    """A frame in its sender's transmit mailboxes; queued: when it entered them (the tick on
    the lockstep bus, the microsecond on the bus in time)."""

    __slots__ = ("can_id", "seq", "sender", "msg", "queued", "bits")

    def __init__(self, can_id: int, seq: int, sender: str, msg: Message, queued: int, bits: int):
        self.can_id, self.seq, self.sender, self.msg, self.queued, self.bits = can_id, seq, sender, msg, queued, bits

    def __lt__(self, other: "_Pending") -> bool:  # arbitration: lower id first, then send order
        return (self.can_id, self.seq) < (other.can_id, other.seq)


class MailboxArbiter:
    """What the lockstep bus (Arbiter) and the bus in time (timing.TimedArbiter) share: the
    names of the nodes, every sender's transmit mailboxes (a sender's newer frame with the id
    of one that has waited replaces it), the hooks of faults.FaultInjector, the stats."""

    def __init__(self, channel: str, period_ms: int, bitrate: int = BITRATE, hooks: Any = None):
        self.channel = str(channel)
        self.period_ms = period_ms
        self.bits_per_tick = bitrate * period_ms // 1000
        self.hooks = hooks
        self.names: dict[int, str] = {}     # id(bus) -> node name ("L1", "BODY", "sniffer", ...)
        self.buses: dict[str, SimBus] = {}
        self.pending: list[_Pending] = []
        self.seq = 0
        self.now_ms = 0
        # what the bus did: frames and bits that went out, frames that waited a tick or more,
        # frames superseded in their mailbox, error frames, the busiest tick
        self.stats = {"frames": 0, "bits": 0, "waited": 0, "superseded": 0, "error_frames": 0,
                      "max_tick_load": 0.0, "saturated_ticks": 0}
        self.superseded_by: dict[str, int] = collections.Counter()

    def _queued_now(self) -> int:
        """When a frame queued now entered its mailbox (what tells a waiting frame)."""
        raise NotImplementedError

    def _send_ms(self, msg: Message) -> int:
        """The ms at which a frame is sent, for the hooks' time windows."""
        raise NotImplementedError

    def name(self, bus: SimBus, name: str) -> None:
        self.names[id(bus)] = name
        self.buses[name] = bus

    def name_of(self, bus: SimBus) -> str:
        name = self.names.get(id(bus))
        if name is None:  # a Bus nobody named (a test's, a tool's): known by its id
            name = f"bus{len(self.buses)}"
            self.name(bus, name)
        return name

    def submit(self, bus: SimBus, msg: Message) -> None:
        sender = self.name_of(bus)
        self.seq += 1
        hooks = self.hooks
        if hooks is not None and not hooks.on_send(sender, msg, self.seq, self._send_ms(msg)):
            return  # dropped at the sender (dead transceiver, bus-off) or held (delay)
        self.enqueue(sender, msg, self.seq)

    def enqueue(self, sender: str, msg: Message, seq: int) -> None:
        """Into the sender's mailboxes (also the way delayed frames come back)."""
        now = self._queued_now()
        can_id = msg.arbitration_id
        for i, p in enumerate(self.pending):  # a few frames: a scan is cheaper than an index
            if p.sender == sender and p.can_id == can_id and p.queued < now:
                del self.pending[i]  # the newer state replaces the one that waited
                self.stats["superseded"] += 1
                self.superseded_by[sender] += 1
                break
        self.pending.append(_Pending(can_id, seq, sender, msg, now,
                                     protocol.frame_bits(msg.dlc, extended=msg.is_extended_id)))

    def flush_sender(self, sender: str) -> int:
        """Forget every pending frame of a sender (its controller reset or went bus-off)."""
        kept = [p for p in self.pending if p.sender != sender]
        n = len(self.pending) - len(kept)
        self.pending = kept
        return n


class Arbiter(MailboxArbiter):
    """Arbitration and a bit budget per control tick on one channel (module docstring)."""

    def __init__(self, channel: str, period_ms: int, bitrate: int = BITRATE, hooks: Any = None):
        super().__init__(channel, period_ms, bitrate, hooks)
        self.tick = 0  # ticks ended so far: a frame queued with a smaller number has waited

    def _queued_now(self) -> int:
        return self.tick

    def _send_ms(self, msg: Message) -> int:
        # the time of the sending tick: the sender's stamp (simulation time; the arbiter's own
        # clock only moves at end_tick)
        return int(round(msg.timestamp * 1000.0)) if msg.timestamp else self.now_ms

    def end_tick(self, now_ms: int) -> None:
        hooks = self.hooks
        self.now_ms = now_ms
        if hooks is not None:
            hooks.on_tick(now_ms, self)  # resets, babble, rogue frames, delayed frames due
        budget = self.bits_per_tick
        if hooks is not None:
            budget = hooks.budget(now_ms, budget)
        heap = self.pending
        heapq.heapify(heap)
        sent: list[_Pending] = []
        left = budget
        while heap:
            p = heap[0]
            if p.bits > left:
                break  # the bus is busy to the end of the tick: the rest waits
            heapq.heappop(heap)
            if hooks is not None and hooks.corrupted(p.sender, now_ms):
                # a transmit error: the frame and an error frame use the bus, nobody gets it,
                # the controller retransmits it (its transmit error counter rises by 8)
                left -= min(left, p.bits + ERROR_FRAME_BITS)
                self.stats["error_frames"] += 1
                if hooks.on_error(p.sender, now_ms):  # now bus-off: its mailboxes are lost
                    self.flush_sender(p.sender)
                    heapq.heapify(heap)
                else:
                    heapq.heappush(heap, p)
                continue
            left -= p.bits
            sent.append(p)
        used = budget - left if budget else 0
        self.stats["bits"] += used
        self.stats["waited"] += len(heap)
        load = used / self.bits_per_tick
        if heap:
            self.stats["saturated_ticks"] += 1
        if load > self.stats["max_tick_load"]:
            self.stats["max_tick_load"] = load
        self.pending = list(heap)
        self.tick += 1
        if not sent:
            return
        sent.sort(key=lambda p: p.seq)  # the receivers get them in send order
        self.stats["frames"] += len(sent)
        stamp = now_ms / 1000.0
        for p in sent:
            msg = p.msg
            if msg.timestamp != stamp:
                msg.timestamp = stamp  # on the wire in this tick (a frame that waited)
            sender_bus = self.buses.get(p.sender)
            for peer in _channels.get(self.channel, ()):
                if peer is sender_bus and not peer._receive_own:
                    continue
                if hooks is not None and not hooks.on_receive(self.names.get(id(peer), ""), p.sender, msg):
                    continue  # lost at this receiver
                peer._queue.append(msg)
