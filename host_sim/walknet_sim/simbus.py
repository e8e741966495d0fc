"""A lockstep in-process CAN bus as a python-can interface ("walknet-sim").

python-can's `virtual` interface deep-copies every frame for every receiver and
stamps it with wall-clock time unless told otherwise; with seven nodes at 100 Hz
that alone costs more than the physics. This interface has the same semantics as
`virtual` for a simulation in one process (every Bus on a channel sees the frames
of the others, in send order, no arbitration, no timing) but shares one immutable
Message among the receivers and keeps the sender's timestamp, which is the
simulation time. Receivers must not mutate received messages.

The package registers it as a python-can interface (entry point "can.interface" in
host_sim/pyproject.toml), so can.Bus(interface="walknet-sim", channel=...) opens it like any
other backend and python-can tools list it in can.VALID_INTERFACES.
"""

from __future__ import annotations

import collections
import threading
from typing import Any, Optional

import can
from can import BusABC, Message

_channels: dict[str, list["SimBus"]] = {}
_lock = threading.Lock()

INTERFACE_NAME = "walknet-sim"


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
        for peer in self._peers:
            if peer is not self or self._receive_own:
                peer._queue.append(msg)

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
        super().shutdown()
