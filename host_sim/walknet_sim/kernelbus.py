"""Lockstep over a real kernel bus (python-can `socketcan` on vcan0, can0): docs/socketcan.md.

The simulator's tick (bus.py, simulation.py) assumes that when a node steps it has every frame
sent in earlier ticks. On the in-process buses (walknet-sim, virtual) a send is delivered at
once; through the kernel a frame reaches the other sockets a little later (vcan: through the
network stack's receive path, microseconds to milliseconds under load). LockstepBus wraps one
node's python-can Bus and keeps the promise: every bus on a channel shares a Ledger of how many
frames were sent through it, and drain() (what bus.py calls for a node and the sniffer) waits,
for at most `wait_s`, until it has received every frame the *other* buses of the channel sent
before. What does not come in time is counted in `late` (and written off, so that one lost
frame costs one timeout, not one per tick); the simulator reports the sum in summary.json
(`bus_late_frames`) and a test asserts it is zero on vcan0.

The ledger counts frames, it does not match them: the simulator must be the only sender on the
channel (a foreign frame would be taken for one of ours). Listening processes (candump,
walknet-sim sniff) are fine.

python-can's `udp_multicast` (a bus across processes without root, for the live view of
docs/simulator.md) hands every socket its own frames back (IP multicast loopback; its
receive_own_messages=False does not prevent it), where SocketCAN and the in-process buses do
not. A leg that got its own frames would count each one as an id conflict (DIAGNOSTICS
DROP_OWN_ID, the signature of a rogue node). OwnEchoFilter (without_own_echo) drops them: every
bus opened by bus.open_bus, the flash rigs and walknet-flash on such an interface remembers what
it sent and drops the first frame that comes back equal to it.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Any, Optional

import can

DEFAULT_WAIT_S = 0.5
"""Bound of the wait for the frames of the previous tick, s (a vcan0 frame takes well under 1 ms)."""
IN_PROCESS = ("walknet-sim", "virtual")
"""Interfaces that deliver a send before it returns: no ledger needed."""
ECHOES_OWN = ("udp_multicast",)
"""Interfaces whose buses receive their own frames: OwnEchoFilter drops them."""
ECHO_HORIZON_S = 2.0
"""A sent frame whose echo has not come back within this is forgotten (UDP may lose it)."""


class OwnEchoFilter(can.BusABC):
    """A python-can Bus around another that drops the echoes of its own sends: each send is
    remembered (id, extended, data) and the first received frame equal to a remembered one
    is taken for its echo and dropped (`echoes` counts them). On a bus where every node has
    its own ids (the legs, the body, a tester's request ids) nobody else sends such a frame."""

    def __init__(self, bus: can.BusABC, horizon_s: float = ECHO_HORIZON_S):
        self.bus = bus
        self.horizon_s = horizon_s
        self.echoes = 0
        self._own: collections.deque = collections.deque()
        self._own_lock = threading.Lock()
        self.channel_info = f"{getattr(bus, 'channel_info', bus)} without own echoes"
        super().__init__(channel=getattr(bus, "channel", None))

    @staticmethod
    def _key(msg: can.Message) -> tuple:
        return msg.arbitration_id, bool(msg.is_extended_id), bytes(msg.data[:msg.dlc])

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        with self._own_lock:
            self._own.append((time.monotonic(), self._key(msg)))
        self.bus.send(msg, timeout)

    def _is_echo(self, msg: can.Message) -> bool:
        key = self._key(msg)
        with self._own_lock:
            limit = time.monotonic() - self.horizon_s
            while self._own and self._own[0][0] < limit:
                self._own.popleft()
            for i, (_, k) in enumerate(self._own):
                if k == key:
                    del self._own[i]
                    self.echoes += 1
                    return True
        return False

    def _recv_internal(self, timeout: Optional[float]):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            msg = self.bus.recv(left)
            if msg is None:
                return None, False
            if not self._is_echo(msg):
                return msg, False
            if deadline is not None and time.monotonic() >= deadline:
                return None, False

    def shutdown(self) -> None:
        super().shutdown()
        self.bus.shutdown()


def without_own_echo(bus: can.BusABC, interface: str) -> can.BusABC:
    """The Bus itself, or an OwnEchoFilter around it on an interface that echoes (ECHOES_OWN)."""
    return OwnEchoFilter(bus) if interface in ECHOES_OWN else bus


class Ledger:
    """Frames sent through the LockstepBuses of one channel in this process."""

    def __init__(self) -> None:
        self.sent = 0
        self.buses = 0


_ledgers: dict[str, Ledger] = {}
_lock = threading.Lock()


class LockstepBus:
    """One node's Bus on a kernel interface, with drain() that waits for the other nodes' frames."""

    def __init__(self, bus: can.BusABC, channel: str, wait_s: float = DEFAULT_WAIT_S):
        self.bus = bus
        self.channel = str(channel)
        self.wait_s = wait_s
        self.own = 0       # frames this bus sent
        self.received = 0  # frames this bus received
        self.late = 0      # frames of others that had not arrived when the wait ended
        with _lock:
            self.ledger = _ledgers.setdefault(self.channel, Ledger())
            self.ledger.buses += 1
        self._open = True

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        self.bus.send(msg, timeout)
        self.own += 1
        self.ledger.sent += 1

    def missing(self) -> int:
        """Frames of the other buses not received (nor written off) yet."""
        return self.ledger.sent - self.own - self.received - self.late

    def drain(self) -> list[can.Message]:
        out = []
        while (msg := self.bus.recv(timeout=0)) is not None:
            out.append(msg)
        self.received += len(out)
        if self.missing() > 0:
            deadline = time.monotonic() + self.wait_s
            while self.missing() > 0:
                left = deadline - time.monotonic()
                msg = self.bus.recv(timeout=left) if left > 0 else None
                if msg is None:
                    self.late += self.missing()
                    break
                out.append(msg)
                self.received += 1
        return out

    def recv(self, timeout: Optional[float] = None) -> Optional[can.Message]:
        msg = self.bus.recv(timeout)
        if msg is not None:
            self.received += 1
        return msg

    def shutdown(self) -> None:
        if self._open:
            self._open = False
            with _lock:
                self.ledger.buses -= 1
                if self.ledger.buses == 0 and _ledgers.get(self.channel) is self.ledger:
                    del _ledgers[self.channel]
            self.bus.shutdown()

    def __getattr__(self, name: str) -> Any:  # channel_info, state, filters ... of the real bus
        if name == "bus":  # not set yet (a failed __init__): no recursion
            raise AttributeError(name)
        return getattr(self.bus, name)


def wrap(bus: can.BusABC, interface: str, channel: str, wait_s: float = DEFAULT_WAIT_S):
    """The Bus itself for an in-process interface, else a LockstepBus around it."""
    if interface in IN_PROCESS:
        return bus
    return LockstepBus(bus, channel, wait_s)


def late_frames(buses) -> int:
    """Sum of `late` over buses (0 for the in-process ones)."""
    return sum(getattr(b, "late", 0) for b in buses)
