"""python-can wiring of the six firmware leg nodes (firmware.LegNode) and the body node.

Each node has its own python-can Bus on one shared channel (interface "virtual" by
default; any python-can interface by name, e.g. "socketcan" with channel "vcan0"), so a
sniffer Bus on that channel sees exactly the frames that the legs exchange.

Timing is the caller's: every call takes the simulation time, frames are stamped with it
(virtual buses are opened with preserve_timestamps=True) and the Sniffer restamps what it
logs with the time it is given, so the same run gives a byte-identical can.log whatever the
wall clock did. No threads: the sniffer is drained synchronously (no can.Notifier to stop).

One tick of LegNetwork.tick(): every node first takes the frames pending on its Bus (those
sent in earlier ticks) and steps; only then do all nodes send, so no leg sees a frame of
the same tick and the result does not depend on the order of the legs.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping, Optional, Sequence

import can

from . import kernelbus, protocol
from .firmware import FRAME_RECORD, LEGS, Firmware, LegNode

DEFAULT_INTERFACE = "virtual"
DEFAULT_CHANNEL = "walknet"


def open_bus(interface: str = DEFAULT_INTERFACE, channel: str = DEFAULT_CHANNEL, **kwargs) -> can.BusABC:
    """One node's Bus, any python-can interface by name (the simulator's lockstep
    "walknet-sim" is one of them). virtual: unbounded queue (a bounded one blocks the
    *sender*) and the sender's timestamp (simulation time) kept. lockstep=True (what
    LegNetwork asks for): on a kernel interface (socketcan) the Bus is wrapped so that a
    node's drain waits for the frames the others sent (kernelbus.py, docs/socketcan.md).
    On udp_multicast, whose sockets get their own frames back, those echoes are dropped
    (kernelbus.OwnEchoFilter): no leg takes its own frame for a rogue's."""
    lockstep = kwargs.pop("lockstep", False)
    if interface == "virtual":
        kwargs.setdefault("preserve_timestamps", True)
        kwargs.setdefault("receive_own_messages", False)
    bus = kernelbus.without_own_echo(can.Bus(interface=interface, channel=channel, **kwargs), interface)
    return kernelbus.wrap(bus, interface, channel) if lockstep else bus


class NodeFrame(can.Message):
    """A python-can Message that also carries its packed record for the firmware's fast
    path (host_api.h), made once by the sender: on the lockstep bus every receiver gets
    this same object and feeds the record as it is. Any other Message (a foreign sender,
    or the copies python-can's virtual bus makes) is packed on arrival instead."""

    __slots__ = ("record",)


def message(can_id: int, data: bytes, now_ms: int) -> NodeFrame:
    msg = NodeFrame(arbitration_id=can_id, data=data, is_extended_id=False, timestamp=now_ms / 1000.0)
    msg.record = FRAME_RECORD.pack(can_id, 0, len(data), data)
    return msg


def _pack(msg: can.Message) -> bytes:
    """The packed record of a received frame (host_api.h layout)."""
    record = getattr(msg, "record", None)
    if record is not None:
        return record
    flags = (1 if msg.is_extended_id else 0) | (2 if msg.is_remote_frame else 0)
    data = b"" if msg.is_remote_frame else bytes(msg.data[:msg.dlc])
    return FRAME_RECORD.pack(msg.arbitration_id, flags, msg.dlc if msg.is_remote_frame else len(data), data)


def _pending(bus: can.BusABC) -> list[can.Message]:
    """Every frame waiting on a Bus, oldest first (one call on the lockstep bus)."""
    drain = getattr(bus, "drain", None)
    if drain is not None:
        return drain()
    out = []
    while (msg := bus.recv(timeout=0)) is not None:
        out.append(msg)
    return out


class NodeBus:
    """A firmware leg node on its own Bus."""

    def __init__(self, node: LegNode, bus: can.BusABC):
        self.node, self.bus = node, bus
        self.pending: list[tuple[int, bytes]] = []
        self.sent = 0
        # The last tick's output record (wn_host_out_t words, host_api.h); node.out_fields
        # names them, for the host library and the emulated board alike.
        self.out: list[int] = [0] * max(sl.stop for sl in node.out_fields.values())
        self._targets = node.out_fields["joint_target"]

    def receive_all(self, now_ms: int) -> int:
        msgs = _pending(self.bus)
        if msgs:
            self.node.receive_packed(b"".join([_pack(m) for m in msgs]), len(msgs), now_ms)
        return len(msgs)

    def step(self, now_ms: int, joint_angles: Sequence[float], ground_contact: bool) -> list[float]:
        q = joint_angles
        self.step_q16(now_ms, round(q[0] * 65536.0), round(q[1] * 65536.0), round(q[2] * 65536.0),
                      1 if ground_contact else 0)
        return [w / 65536.0 for w in self.out[self._targets]]

    def step_q16(self, now_ms: int, q0: int, q1: int, q2: int, gc: int) -> None:
        """The tick with the joint angles already in Q16 (the simulator converts all legs at
        once); the outputs are in self.out (wn_host_out_t words)."""
        self.receive_all(now_ms)
        self.out, self.pending = self.node.step_packed(now_ms, q0, q1, q2, gc)

    def reset(self, now_ms: int) -> None:
        """The board's MCU restarts (faults.py): its CAN controller's receive FIFO and the
        frames it had not sent are gone, the node starts again as wn_node_init leaves it."""
        _pending(self.bus)
        self.pending = []
        self.node.reset(now_ms)

    def send_pending(self, now_ms: int, stamp_s: Optional[float] = None) -> None:
        """Send this tick's frames, stamped with now_ms (or stamp_s: the global time of an
        asynchronous run, where now_ms is the node's own clock)."""
        for can_id, data in self.pending:
            msg = message(can_id, data, now_ms)
            if stamp_s is not None:
                msg.timestamp = stamp_s
            self.bus.send(msg)
            self.sent += 1
        self.pending = []

    def shutdown(self) -> None:
        self.bus.shutdown()


class Sniffer:
    """A separate Bus that records every frame; can.Logger writes it (.log = candump -L)."""

    def __init__(self, interface: str = DEFAULT_INTERFACE, channel: str = DEFAULT_CHANNEL,
                 log_path: Optional[Path] = None, log_channel: Optional[str] = None,
                 keep: bool = True, **kwargs):
        self.keep = keep  # keep every frame in .frames (tests); a long run only logs
        self.count = 0    # frames seen, and their bits on the wire (worst-case stuffing)
        self.bits = 0
        self.bus = open_bus(interface, channel, **kwargs)
        self.frames: list[can.Message] = []
        self.logger = can.Logger(str(log_path)) if log_path else None
        self.log_channel = log_channel or channel  # the interface name written in the log

    def poll(self, now_ms: Optional[int] = None) -> list[can.Message]:
        """Take every frame pending; stamp it with now_ms (sim time) if given."""
        got = _pending(self.bus)
        log = self.logger.on_message_received if self.logger else None
        self.count += len(got)
        for msg in got:
            self.bits += protocol.frame_bits(msg.dlc, extended=msg.is_extended_id)
            if now_ms is not None:
                msg.timestamp = now_ms / 1000.0
            msg.channel = self.log_channel
            # candump -L's R/T: a kernel bus marks frames of local sockets T (sent here); the
            # log says what the sniffer saw, R on every bus (docs/socketcan.md)
            msg.is_rx = True
            if log:
                log(msg)
        if self.keep:
            self.frames.extend(got)
        return got

    def close(self) -> None:
        if self.logger:
            self.logger.stop()
            self.logger = None
        self.bus.shutdown()


class BodyNode:
    """The body (harness) node: BODY_COMMAND at its cycle time, EMERGENCY_STOP on demand."""

    def __init__(self, bus: can.BusABC, db=None):
        self.bus = bus
        self.db = db or protocol.load_dbc()
        self.counter = 0
        self.cmd_msg = self.db.get_message_by_name("BODY_COMMAND")
        self.next_ms: Optional[int] = None
        self._encoded: dict[tuple, bytes] = {}  # (walk, speed, counter) -> payload, by cantools

    def send_command(self, now_ms: int, walk: bool, speed: float, stamp_s: Optional[float] = None) -> None:
        key = (int(walk), speed, self.counter)
        data = self._encoded.get(key)
        if data is None:  # a steady command repeats 16 payloads: encode each once
            data = self._encoded[key] = self.cmd_msg.encode({"WALK": key[0], "SPEED": speed,
                                                             "COUNTER": self.counter})
        self.counter = (self.counter + 1) & 0x0F
        msg = message(self.cmd_msg.frame_id, data, now_ms)
        if stamp_s is not None:
            msg.timestamp = stamp_s
        self.bus.send(msg)

    def maybe_send_command(self, now_ms: int, walk: bool, speed: float) -> bool:
        """Send if the cycle time (GenMsgCycleTime) has come."""
        if self.next_ms is None or now_ms >= self.next_ms:
            self.send_command(now_ms, walk, speed)
            self.next_ms = now_ms + self.cmd_msg.cycle_time
            return True
        return False

    def emergency_stop(self, now_ms: int, stop: bool = True, reason: int = 1) -> None:
        m = self.db.get_message_by_name("EMERGENCY_STOP")
        self.bus.send(message(m.frame_id, m.encode({"STOP": int(stop), "REASON": reason}), now_ms))


class LegNetwork:
    """Six firmware legs, the body node and a sniffer on one channel."""

    def __init__(self, fw: Optional[Firmware] = None, interface: str = DEFAULT_INTERFACE,
                 channel: str = DEFAULT_CHANNEL, log_path: Optional[Path] = None,
                 legs: Iterable[str] = LEGS, now_ms: int = 0, log_channel: Optional[str] = None,
                 keep_frames: bool = True, configs: Optional[Mapping[str, object]] = None,
                 **bus_kwargs):
        # configs: leg -> wn_config_t (cffi) to use instead of wn_config_default (controller.py)
        self.fw = fw or Firmware()
        bus_kwargs.setdefault("lockstep", True)  # a kernel bus waits for each tick's frames
        self.sniffer = Sniffer(interface, channel, log_path, log_channel, keep=keep_frames, **bus_kwargs)
        configs = configs or {}
        self.nodes = {leg: NodeBus(self.fw.node(leg, now_ms, configs.get(leg)),
                                   open_bus(interface, channel, **bus_kwargs))
                      for leg in legs}
        self.body = BodyNode(open_bus(interface, channel, **bus_kwargs))
        self.silenced: set[str] = set()
        self._in_order = [self.nodes[leg] for leg in LEGS if leg in self.nodes]

    def tick(self, now_ms: int, sensors: Mapping[str, tuple[Sequence[float], bool]],
             walk: bool = True, speed: float = 0.0) -> dict[str, list[float]]:
        """One control tick at now_ms; sensors[leg] = (joint angles rad, ground contact)."""
        targets = {leg: nb.step(now_ms, *sensors[leg]) for leg, nb in self.nodes.items()}
        self._exchange(now_ms, walk, speed)
        return targets

    def tick_q16(self, now_ms: int, q16: Sequence[Sequence[int]], contact: Sequence[bool],
                 walk: bool = True, speed: float = 0.0) -> None:
        """The same tick for all six legs in LEGS order, joint angles already in Q16; the
        outputs are in each NodeBus's .out (the simulator's loop)."""
        for nb, q, c in zip(self._in_order, q16, contact):
            nb.step_q16(now_ms, q[0], q[1], q[2], 1 if c else 0)
        self._exchange(now_ms, walk, speed)

    def _exchange(self, now_ms: int, walk: bool, speed: float) -> None:
        """After every node has stepped: their frames go out, the body's command, the log."""
        for leg, nb in self.nodes.items():
            if leg in self.silenced:
                nb.pending = []  # the board still runs, its transmitter is dead
            else:
                nb.send_pending(now_ms)
        self.body.maybe_send_command(now_ms, walk, speed)  # heard by the legs next tick
        end_tick = getattr(self.sniffer.bus, "end_tick", None)
        if end_tick is not None:  # the lockstep bus's arbitration and bus time (simbus.Arbiter)
            end_tick(now_ms)
        self.sniffer.poll(now_ms)

    def close(self) -> None:
        for nb in self.nodes.values():
            nb.shutdown()
        self.body.bus.shutdown()
        self.sniffer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
