"""kernelbus.LockstepBus without a kernel: a fake interface that delivers each frame a set
time after it was sent (as vcan does through the network stack), so that the waiting, the
late count and the write-off can be checked on any host. The real bus is check 3 of the VM
test (docs/socketcan.md)."""
import itertools
import threading
import time

import can

from walknet_sim import kernelbus

_chan = itertools.count()


class DelayedBus:
    """One socket on a fake kernel bus: a frame reaches the others `delay_s` after its send;
    `lose` drops the next n frames this bus sends (never delivered)."""

    def __init__(self, wire: list, delay_s: float):
        self.wire, self.delay_s, self.read, self.lose = wire, delay_s, 0, 0
        self.lock = threading.Lock()

    def send(self, msg, timeout=None):
        if self.lose:
            self.lose -= 1
            return
        self.wire.append((time.monotonic() + self.delay_s, self, msg))

    def recv(self, timeout=None):
        deadline = time.monotonic() + (timeout or 0.0)
        while True:
            mine = [w for w in self.wire if w[1] is not self]
            if self.read < len(mine) and mine[self.read][0] <= time.monotonic():
                self.read += 1
                return mine[self.read - 1][2]
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.001)

    def shutdown(self):
        pass


def pair(delay_s, wait_s=0.5):
    wire, ch = [], f"fake-{next(_chan)}"
    a = kernelbus.LockstepBus(DelayedBus(wire, delay_s), ch, wait_s)
    b = kernelbus.LockstepBus(DelayedBus(wire, delay_s), ch, wait_s)
    return a, b


def frame(i):
    return can.Message(arbitration_id=0x21, data=[i], is_extended_id=False)


def test_drain_waits_for_the_frames_the_others_sent():
    a, b = pair(delay_s=0.05)
    for i in range(3):
        a.send(frame(i))
    t0 = time.monotonic()
    got = b.drain()
    assert [m.data[0] for m in got] == [0, 1, 2]  # all three, although none had arrived yet
    assert 0.04 <= time.monotonic() - t0 < 0.4
    assert b.late == 0 and a.drain() == []  # a's own frames are not waited for


def test_in_process_interfaces_are_not_wrapped():
    bus = can.Bus(interface="virtual", channel=f"kb-{next(_chan)}")
    try:
        assert kernelbus.wrap(bus, "virtual", "x") is bus
    finally:
        bus.shutdown()


def test_a_lost_frame_is_counted_late_once_and_not_waited_for_again():
    a, b = pair(delay_s=0.0, wait_s=0.1)
    a.bus.lose = 1
    a.send(frame(0))  # lost on the wire
    a.send(frame(1))
    t0 = time.monotonic()
    got = b.drain()
    assert [m.data[0] for m in got] == [1] and b.late == 1
    assert 0.09 <= time.monotonic() - t0 < 0.5
    a.send(frame(2))
    t0 = time.monotonic()
    assert [m.data[0] for m in b.drain()] == [2] and b.late == 1
    assert time.monotonic() - t0 < 0.09  # the written-off frame costs no second timeout
    assert kernelbus.late_frames([a, b]) == 1
    a.shutdown()
    b.shutdown()
