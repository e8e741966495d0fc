"""Six emulated leg boards on the emulated wire, joined to a python-can bus in real time, so
that any python-can client (walknet-flash, udsoncan, candump-like loggers) talks to the very
images `make flash` writes (tests/board/test_flash_board.py, the update end to end).

One thread runs the boards millisecond by millisecond: at the start of each ms the frames
that arrived on the python-can bus join the wire as one outside node (canwire.External: in
order, one at a time, with automatic retransmission, arbitrating with the boards), then every
board runs its ms, then the wire carries that ms (500 bit times); every frame a board
completes on the wire goes to the python-can bus. The thread keeps emulated time from running
ahead of wall time (it sleeps until the wall clock reaches the next ms) and records how far
behind it falls (behind_s, behind_max_s) when the emulation is slower than real time; the
client's timeouts (ISO-TP N_Bs, UDS P2) then see the boards answer that much later.
An outside frame joins the wire at the emulated ms of its python-can timestamp (the wall
time it was sent, on the rig's clock) less the rig's lag at that moment, never earlier: while
the rig is behind, the frames a client sent 20 ms apart stay 20 ms apart on the wire instead
of arriving as one burst that no real bus would carry, and a client's answer comes as soon
after the board's frame as the client took, not that plus the lag (a tester that seems
silent for seconds would run out the bootloader's S3 timer in the middle of an update). Every FIFO overrun is recorded with the frame it lost and the
frames in the FIFOs (overruns), so a test that finds one can say which frames met.

The legs' sensors are those of a standing robot: joint angles (0, 0.3, -1.2) rad through each
leg's calibration into ADC counts, the foot switch closed (test_board_walk.py's standing()).

    with BoardRig(build_dir, channel="x") as rig:       # build_dir: build/stm32f103 (default)
        cli.main(["write", bin, "--legs", "all", "--interface", "virtual", "--channel", "x"])
        rig.flash_bytes("L1", 0x08002000, 1024), rig.board("L1").fpec.ops, rig.frames, ...
"""
from __future__ import annotations

import collections
import itertools
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional

import can

from ..firmware import LEGS, Firmware
from ..kernelbus import without_own_echo
from .bxcan import Frame
from .canwire import Wire
from .network import BoardLeg

STANDING_Q_RAD = (0.0, 0.3, -1.2)
_channels = itertools.count()


@dataclass
class WireFrame:
    """A frame completed on the wire: the board ms it started in, its sender, the frame."""
    ms: int
    sender: str
    frame: Frame


class BoardRig:
    def __init__(self, build_dir: Optional[Path] = None, channel: Optional[str] = None,
                 interface: str = "virtual", legs: Iterable[str] = LEGS, flash: Optional[dict] = None,
                 fw: Optional[Firmware] = None, keep_frames: bool = True, **bus_kwargs):
        self.channel = channel or f"board-rig-{next(_channels)}"
        self.fw = fw or Firmware()
        self.wire = Wire(on_frame=self._on_wire_frame)
        self.outside = self.wire.external("python-can")
        self.legs = {leg: BoardLeg(leg, self.fw, self.wire, build_dir, flash=(flash or {}).get(leg))
                     for leg in legs}
        q16 = [int(round(q * 65536)) for q in STANDING_Q_RAD]
        for nb in self.legs.values():
            nb.set_inputs(q16, True)
        self.bus = without_own_echo(can.Bus(interface=interface, channel=self.channel, **bus_kwargs), interface)
        self.keep_frames = keep_frames
        self.frames: list[WireFrame] = []
        self.ms = 0
        self.behind_s = 0.0        # how far emulated time is behind wall time now
        self.behind_max_s = 0.0
        self.lock = threading.Lock()    # held while a ms runs: readers see whole ms
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.error: Optional[BaseException] = None
        self._pending: collections.deque = collections.deque()   # (due ms, Frame) not on the wire yet
        self._last_due = 0                      # due ms of the last outside frame
        self._t0_epoch = time.time()            # wall time (python-can's timestamps) of ms 0
        self.overruns: list[tuple] = []    # (ms, leg, pc, lost frame ids, FIFO frame ids)
        self._ovr = {leg: 0 for leg in self.legs}

    # -- the bridge ----------------------------------------------------------------------------
    def _on_wire_frame(self, f: Frame, sender: str, t0_bits: int) -> None:
        if self.keep_frames:
            self.frames.append(WireFrame(t0_bits // 500, sender, f))
        if sender != self.outside.name:
            self.bus.send(can.Message(arbitration_id=f.can_id, data=f.data, is_extended_id=f.extended,
                                      is_remote_frame=f.rtr))

    def step(self) -> None:
        """One ms: outside frames onto the wire, every board's ms, the wire's ms."""
        m = self.ms + 1
        with self.lock:
            while True:
                msg = self.bus.recv(0)
                if msg is None:
                    break
                if not msg.is_error_frame:
                    # the wall time it was sent, less the rig's lag: the client answered frames
                    # that reached it that much late, so on the boards' clock it answered that
                    # much earlier (else a lag of seconds would pass as a silent tester and run
                    # out the bootloader's S3 timer mid-update)
                    due = (int((msg.timestamp - self._t0_epoch) * 1000.0) - int(self.behind_s * 1000.0)
                           if msg.timestamp else m)
                    due = self._last_due = max(due, self._last_due)   # the order they were sent
                    self._pending.append((due, Frame(msg.arbitration_id, bytes(msg.data[:msg.dlc]),
                                                     msg.is_extended_id, msg.is_remote_frame)))
            while self._pending and self._pending[0][0] <= m:
                self.outside.queue.append(self._pending.popleft()[1])
            for nb in self.legs.values():
                nb.board.run_until(m)
            self.wire.window(m)
            self.ms = m
            for leg, nb in self.legs.items():
                cell = nb.board.can
                n, last = cell.stats["rx_overrun"], self._ovr[leg]
                self._ovr[leg] = n            # (a reset clears the cell's counters)
                if n > last:
                    self.overruns.append((m, leg, nb.board.pc, [hex(i) for i in cell.lost_ids[-(n - last):]],
                                          [[hex(f.can_id) for f, _i in q] for q in cell.fifo]))

    def _run(self) -> None:
        t0 = time.monotonic() - self.ms / 1000.0
        self._t0_epoch = time.time() - self.ms / 1000.0
        try:
            while not self._stop.is_set():
                self.step()
                ahead = self.ms / 1000.0 - (time.monotonic() - t0)
                if ahead > 0:
                    self.behind_s = 0.0
                    time.sleep(ahead)
                else:
                    self.behind_s = -ahead
                    self.behind_max_s = max(self.behind_max_s, self.behind_s)
        except BaseException as e:  # a board the model refuses: the test must see it
            self.error = e

    def start(self) -> "BoardRig":
        self._thread = threading.Thread(target=self._run, name="board-rig", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self.bus.shutdown()
        if self.error is not None:
            raise RuntimeError(f"board rig stopped at ms {self.ms}: {self.error}") from self.error

    def __enter__(self) -> "BoardRig":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- what tests read -------------------------------------------------------------------------
    def board(self, leg: str):
        return self.legs[leg].board

    def flash_bytes(self, leg: str, addr: int, n: int) -> bytes:
        with self.lock:
            return self.legs[leg].board.flash_bytes(addr, n)

    def flash_dump(self, leg: str) -> bytes:
        from .stm32 import FLASH_BASE, FLASH_SIZE
        return self.flash_bytes(leg, FLASH_BASE, FLASH_SIZE)

    def can_stats(self) -> dict:
        """Each leg's bxCAN counters over all its resets (rx_overrun: frames lost to a full FIFO)."""
        with self.lock:
            return {leg: nb.board.can_stats_total() for leg, nb in self.legs.items()}
