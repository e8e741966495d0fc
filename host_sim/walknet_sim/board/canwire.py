"""The CAN wire between the emulated boards' bxCAN cells (and outside senders).

Bit-timed at 500 kbit/s (BTR 0x00050008 at 36 MHz): 500 bit times per ms. A frame takes
its exact length on the wire: SOF to CRC with the stuff bits that this frame needs
(ISO 11898-1: a stuff bit after five equal bits), CRC delimiter, ACK slot and delimiter,
seven EOF bits, then three bits of intermission. When the bus is free, every node that
has a frame offers it; the lowest arbitration field wins (dominant 0), the others retry
when the bus is free again (automatic retransmission) or give up (NART). A completed frame
reaches every other participating cell (filters, FIFOs, overrun) at the end of its EOF.

Faults for tests and fault scenarios: inject_tx_errors(cell, n) makes the next n transmit
attempts of that cell fail with a bit error (the frame is destroyed after its data field,
an error frame follows), as a broken transceiver or a short would.

Time runs in windows of 1 ms (window(ms)); the boards run their ms between windows. An
asynchronous run, where each board's ms comes from its own clock, runs the wire to any bit
time (run_to): up to each board's ms before the board runs it.
"""
from __future__ import annotations

import re
from typing import Callable, Optional

from .bxcan import LEC_BIT_DOMINANT, BxCan, Frame

BITS_PER_MS = 500
US_PER_BIT = 1000 // BITS_PER_MS
INTERMISSION = 3
ERROR_FRAME_BITS = 6 + 8  # error flag + delimiter (superposition of flags ignored)


def _crc15_bitwise(bits: str) -> int:
    crc = 0
    for b in bits:
        nxt = int(b) ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    return crc


_CRC15_TABLE = [_crc15_bitwise(format(i, "08b")) for i in range(256)]


def _crc15(bits: str) -> int:
    """The CAN CRC-15 (polynomial 0x4599) of a bit string: the bits before the last whole
    bytes one by one, then a byte at a time (the frame's CRC is computed for every new
    frame, and LEG_STATE's data change every tick)."""
    head = len(bits) % 8
    crc = 0
    for b in bits[:head]:
        nxt = int(b) ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    t = _CRC15_TABLE
    for i in range(head, len(bits), 8):
        crc = ((crc << 8) & 0x7FFF) ^ t[((crc >> 7) ^ int(bits[i:i + 8], 2)) & 0xFF]
    return crc


_LONG_RUNS = re.compile(r"0{4,}|1{4,}")


def _stuff_bits(body: str) -> int:
    """The stuff bits of SOF..CRC: one after five equal bits, and the stuff bit (the
    complement) counts as the first bit of the next run. A run of n equal bits that starts
    right after such a stuff bit is 1 + n long for the rule; a run of N gets N // 5 stuff
    bits and ends with one if N is a multiple of 5. Runs shorter than 4 never get one (and
    pass none on), so only the runs of 4 and more are looked at."""
    stuffed, carry_at = 0, -1        # where the run after a final stuff bit starts
    for m in _LONG_RUNS.finditer(body):
        start, end = m.span()
        n = end - start + (1 if start == carry_at else 0)
        stuffed += n // 5
        carry_at = end if n >= 5 and n % 5 == 0 else -1
    return stuffed


_len_cache: dict[tuple, int] = {}


def frame_bits(f: Frame) -> int:
    """Exact bits on the wire from SOF to the end of EOF (without intermission)."""
    key = (f.can_id, f.extended, f.rtr, f.data)
    n = _len_cache.get(key)
    if n is not None:
        return n
    dlc = format(len(f.data), "04b")
    data = "".join(format(b, "08b") for b in f.data)
    r = "1" if f.rtr else "0"
    if f.extended:
        b = format(f.can_id, "029b")
        head = "0" + b[:11] + "11" + b[11:] + r + "00" + dlc
    else:
        head = "0" + format(f.can_id, "011b") + r + "0" + "0" + dlc
    body = head + ("" if f.rtr else data)
    body += format(_crc15(body), "015b")
    n = len(body) + _stuff_bits(body) + 1 + 2 + 7  # CRC delimiter, ACK slot + delimiter, EOF
    if len(_len_cache) < 4096:
        _len_cache[key] = n
    return n


class External:
    """A sender that is not an emulated board (the body node on the python-can channel):
    a queue of frames sent in order, one at a time, with automatic retransmission."""

    def __init__(self, name: str):
        self.name = name
        self.queue: list[Frame] = []


class Wire:
    def __init__(self, on_frame: Optional[Callable[[Frame, str, int], None]] = None):
        self.cells: list[tuple[str, BxCan]] = []
        self.externals: list[External] = []
        self.t = 0                   # bus time, bit times
        self.busy_until = 0          # end of the current frame + intermission
        self.current = None          # (end_bit_time, sender, frame, ok)
        self.on_frame = on_frame     # (frame, sender name, start bit time) of each good frame
        self.tx_errors: dict[str, int] = {}
        self.frames = 0
        self.bits = 0
        self.last_end = 0            # the end of EOF of the last good frame (for on_frame)

    def attach(self, name: str, cell: BxCan) -> None:
        self.cells.append((name, cell))

    def external(self, name: str) -> External:
        e = External(name)
        self.externals.append(e)
        return e

    def inject_tx_errors(self, name: str, n: int) -> None:
        self.tx_errors[name] = self.tx_errors.get(name, 0) + n

    def window(self, ms: int) -> None:
        """Run the bus over [ms, ms + 1) ms (the lockstep harness: the boards run between)."""
        self.t = max(self.t, ms * BITS_PER_MS)
        self.run_to((ms + 1) * BITS_PER_MS)

    def run_to(self, end: int) -> None:
        """Run the bus up to bit time `end` (an asynchronous run: the boards run their ms at
        times of their own clocks, and the wire runs up to each of them first). Every frame
        whose EOF ends at or before `end` reaches the other cells; arbitration happens at
        every free bit time before `end` at which a cell or an outside sender has a frame.
        Only the wire changes the cells while it runs, so a bus idle at `end` stays idle up to
        there; a frame loaded at `end` arbitrates from `end` on."""
        while True:
            if self.current is not None:
                fin = self.current[0]
                if fin > end:
                    break
                self._complete()
                self.t = max(self.t, fin)
                continue
            start = max(self.t, self.busy_until)
            if start >= end:
                break
            if not self._start(start):
                idle = end - start
                for _n, c in self.cells:
                    if c.boff:               # recessive_bits counts only towards leaving bus-off
                        c.recessive_bits(idle)
                self.t = end
                break
        self.t = max(self.t, min(end, self.busy_until))

    def _start(self, t: int) -> bool:
        """Arbitration at bit time t; False if nobody has anything to send."""
        offers = []  # (arbitration bits, order, sender name, cell or External, mailbox, frame)
        for i, (name, cell) in enumerate(self.cells):
            p = cell.tx_pending
            if not (p[0] or p[1] or p[2]):   # nothing to offer (tx_candidate's first test)
                continue
            mb = cell.tx_candidate()
            if mb is not None:
                f = cell.mailbox_frame(mb)
                offers.append((f.arbitration_bits(), i, name, cell, mb, f))
        for j, e in enumerate(self.externals):
            if e.queue:
                f = e.queue[0]
                offers.append((f.arbitration_bits(), 100 + j, e.name, e, None, f))
        if not offers:
            return False
        offers.sort(key=lambda o: (o[0], o[1]))
        win = offers[0]
        for o in offers[1:]:
            if o[0] == win[0]:  # two nodes with the same id: a bit error for both (ISO 11898-1)
                pass
            if isinstance(o[3], BxCan):
                o[3].tx_result(o[4], ok=False, lost_arbitration=True)
        name, sender, mb, f = win[2], win[3], win[4], win[5]
        n = frame_bits(f)
        ok = True
        if self.tx_errors.get(name, 0) > 0:
            self.tx_errors[name] -= 1
            ok = False
            n = n - 10 + ERROR_FRAME_BITS  # destroyed before the CRC delimiter, error frame
        self.current = (t + n, name, sender, mb, f, ok, t)
        self.busy_until = t + n + INTERMISSION
        return True

    def _complete(self) -> None:
        fin, name, sender, mb, f, ok, t0 = self.current
        self.current = None
        if isinstance(sender, BxCan):
            sender.tx_result(mb, ok=ok, lec=LEC_BIT_DOMINANT)
        elif ok:
            sender.queue.pop(0)
        for other, cell in self.cells:
            if ok and cell is not sender:
                cell.receive(f)
            if cell.boff:
                cell.recessive_bits(11)  # the recessive end of a frame (ACK delimiter + EOF + IFS)
        if ok:
            self.frames += 1
            self.bits += fin - t0
            self.last_end = fin
            if self.on_frame is not None:
                self.on_frame(f, name, t0)
