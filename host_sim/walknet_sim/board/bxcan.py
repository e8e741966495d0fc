"""bxCAN register model (RM0008 section 24, "Controller area network"), one CAN1 cell.

What is modelled, as the manual describes it (section numbers of RM0008 Rev 21):
  - operating modes (24.4): sleep after reset (MCR.SLEEP = 1, MSR.SLAK = 1), initialisation
    (MCR.INRQ -> MSR.INAK), normal; BTR is writable only in initialisation mode; the cell
    takes part on the bus only in normal mode (not sleeping, not initialising, not bus-off);
  - three transmit mailboxes (24.7.1): TXRQ in TIxR requests, TSR.TMEx / RQCPx / TXOKx /
    ALSTx / TERRx / ABRQx / CODE / LOWx; transmit priority by identifier (TXFP = 0, equal
    identifiers: lower mailbox number) or by request order (TXFP = 1); NART (no automatic
    retransmission); writing 1 to RQCPx clears the status bits of that mailbox;
  - two receive FIFOs of three mailboxes (24.7.5): FMP, FULL, FOVR (rc_w1), RFOM releases
    the output mailbox; when full, a new frame overwrites the last one (RFLM = 0) or is
    discarded (RFLM = 1) and FOVR is set;
  - 14 filter banks (24.7.4): FM1R (mask/list), FS1R (16/32-bit), FFA1R (FIFO), FA1R
    (active), FiR1/FiR2; FMR.FINIT = 1 stops reception; the filter match index (FMI)
    numbered per FIFO over the banks in order (a bank gives 1, 2 or 4 numbers, active or
    not); priority of several matches: 32-bit before 16-bit, list before mask, then the
    lower filter number (24.7.4 "Filter match index" / "Filter priority rules");
  - error management (24.7.6): TEC/REC as ISO 11898-1 counts them (+8 per transmit error,
    -1 per successful frame, REC +1 / -1), EWGF (>= 96), EPVF (> 127), BOFF (TEC > 255);
    leaving bus-off after 128 occurrences of 11 consecutive recessive bits, automatically
    with ABOM = 1, else after software enters and leaves initialisation mode;
  - ESR.LEC, the last error code.
Not modelled: time-triggered mode (TTCM, the TIME stamps stay 0), loop-back and silent
modes, interrupts (the port polls), the CAN2 cell and sleep wake-up on bus activity.

Bus side (used by canwire.py): participating(), tx_candidate(), tx_result(), receive().
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

# register offsets from CAN1 base (RM0008 24.9.5)
MCR, MSR, TSR, RF0R, RF1R, IER, ESR, BTR = 0x000, 0x004, 0x008, 0x00C, 0x010, 0x014, 0x018, 0x01C
TX_BASE, RX_BASE = 0x180, 0x1B0
FMR, FM1R, FS1R, FFA1R, FA1R = 0x200, 0x204, 0x20C, 0x214, 0x21C
FB_BASE, N_BANKS = 0x240, 14

MCR_INRQ, MCR_SLEEP, MCR_TXFP, MCR_RFLM, MCR_NART, MCR_AWUM, MCR_ABOM = 1, 2, 4, 8, 16, 32, 64
MCR_RESET = 1 << 15
MSR_INAK, MSR_SLAK = 1, 2
RF_FULL, RF_FOVR, RF_RFOM = 1 << 3, 1 << 4, 1 << 5
ESR_EWGF, ESR_EPVF, ESR_BOFF = 1, 2, 4
LEC_BIT_DOMINANT, LEC_ACK = 5, 3

BUS_OFF_RECOVERY_BITS = 128 * 11
"""RM0008 24.7.6: bus-off ends after 128 occurrences of 11 consecutive recessive bits."""


@dataclass
class Frame:
    """A CAN frame as the wire carries it."""
    can_id: int
    data: bytes
    extended: bool = False
    rtr: bool = False

    @property
    def dlc(self) -> int:
        return len(self.data)

    def ir_word(self) -> int:
        """The identifier word as TIxR/RIxR and the 32-bit filters lay it out (24.9.3)."""
        if self.extended:
            return (self.can_id << 3) | 4 | (2 if self.rtr else 0)
        return (self.can_id << 21) | (2 if self.rtr else 0)

    def filter16(self) -> int:
        """The 16-bit filter layout (24.7.4 Figure 230): STID[10:0] RTR IDE EXID[17:15]."""
        if self.extended:
            stid, exid_hi = self.can_id >> 18, (self.can_id >> 15) & 7
            return (stid << 5) | (0x10 if self.rtr else 0) | 8 | exid_hi
        return (self.can_id << 5) | (0x10 if self.rtr else 0)

    def arbitration_bits(self) -> str:
        """The arbitration field as it goes on the wire: the lower string wins (dominant 0)."""
        key = (self.can_id, self.extended, self.rtr)
        a = _arb_cache.get(key)
        if a is None:
            r = "1" if self.rtr else "0"
            if self.extended:
                b = format(self.can_id, "029b")
                a = b[:11] + "11" + b[11:] + r
            else:
                a = format(self.can_id, "011b") + r + "0"
            if len(_arb_cache) < 4096:
                _arb_cache[key] = a
        return a


_arb_cache: dict[tuple, str] = {}   # (can_id, extended, rtr) -> arbitration field


def _image_groups() -> dict[int, tuple[int, ...]]:
    """Registers read together (offsets): a register image fills the whole group at the first
    read of one of them: the status the driver polls every ms, and each FIFO's output mailbox."""
    status = (TSR, RF0R, RF1R, ESR)
    groups = {o: status for o in status}
    for fifo in (RX_BASE, RX_BASE + 16):
        mailbox = tuple(fifo + w for w in range(0, 16, 4))
        groups.update({o: mailbox for o in mailbox})
    return groups


def frame_from_ir(tir: int, tdtr: int, tdlr: int, tdhr: int) -> Frame:
    ide, rtr = bool(tir & 4), bool(tir & 2)
    can_id = (tir >> 3) & 0x1FFFFFFF if ide else (tir >> 21) & 0x7FF
    dlc = min(tdtr & 0xF, 8)  # a DLC of 9..15 sends 8 bytes (ISO 11898-1)
    raw = (tdlr & 0xFFFFFFFF).to_bytes(4, "little") + (tdhr & 0xFFFFFFFF).to_bytes(4, "little")
    return Frame(can_id, b"" if rtr else raw[:dlc], ide, rtr)


class BxCan:
    """The CAN1 registers and their behaviour; read/write take word offsets from the base.

    Reads have no side effects, so the board may serve them from a register image (stm32.py):
    every method that changes what a register reads calls changed() first, which drops it."""

    changed = staticmethod(lambda: None)   # set by the board that serves reads from an image
    IMAGE_GROUPS = None   # below the class

    def __init__(self, name: str = "can1"):
        self.name = name
        self.reset()

    # -- reset values (24.9.2, 24.9.4) --------------------------------------------------------
    def reset(self) -> None:
        self.changed()
        self.mcr = 0x00010002
        self.ier = 0
        self.btr = 0x01230000
        self.inak, self.slak = False, True
        self.tx = [[0, 0, 0, 0] for _ in range(3)]   # TIR TDTR TDLR TDHR
        self.tx_pending = [False] * 3
        self._txf: list[Optional[Frame]] = [None] * 3  # mailbox_frame of each mailbox, until it is written
        self.tx_order = [0] * 3                       # request order (TXFP = 1)
        self.tx_seq = 0
        self.tsr_status = [0] * 3                     # RQCP TXOK ALST TERR bits (0..3) per mailbox
        self.fifo: list[list[tuple[Frame, int]]] = [[], []]   # (frame, FMI)
        self.fovr = [False, False]
        self.fmr = 0x2A1C0E01
        self.fm1r = self.fs1r = self.ffa1r = self.fa1r = 0
        self.fr = [[0, 0] for _ in range(N_BANKS)]
        self.tec = self.rec = 0
        self.lec = 0
        self.boff = False
        self.recovery_bits = 0            # recessive bits seen towards leaving bus-off
        self.recovery_armed = False       # ABOM = 0: software has left init mode since bus-off
        # statistics for tests and the docs (not registers)
        self.stats = dict(tx_ok=0, tx_err=0, rx_ok=0, rx_overrun=0, rx_filtered=0, bus_off=0)
        self.lost_ids: list[int] = []     # the id of each frame an overrun lost (the first 1000)

    # -- register interface -------------------------------------------------------------------
    def read(self, off: int) -> int:
        # the status registers that the driver polls every ms first
        if off == RF0R or off == RF1R:
            i = (off - RF0R) // 4
            n = len(self.fifo[i])
            return n | (RF_FULL if n == 3 else 0) | (RF_FOVR if self.fovr[i] else 0)
        if off == TSR:
            return self._tsr()
        if off == ESR:
            return self._esr()
        if off == MCR:
            return self.mcr
        if off == MSR:
            return (MSR_INAK if self.inak else 0) | (MSR_SLAK if self.slak else 0) | (1 << 11) | (1 << 10)
        if off == IER:
            return self.ier
        if off == BTR:
            return self.btr
        if TX_BASE <= off < TX_BASE + 0x30:
            mb, reg = divmod(off - TX_BASE, 16)
            v = self.tx[mb][reg // 4]
            if reg == 0:
                v = (v & ~1) | (1 if self.tx_pending[mb] else 0)
            return v
        if RX_BASE <= off < RX_BASE + 0x20:
            i, reg = divmod(off - RX_BASE, 16)
            if not self.fifo[i]:
                return 0
            f, fmi = self.fifo[i][0]
            raw = f.data.ljust(8, b"\0")
            return (f.ir_word(), (fmi << 8) | f.dlc, int.from_bytes(raw[:4], "little"),
                    int.from_bytes(raw[4:], "little"))[reg // 4]
        if off == FMR:
            return self.fmr
        if off == FM1R:
            return self.fm1r
        if off == FS1R:
            return self.fs1r
        if off == FFA1R:
            return self.ffa1r
        if off == FA1R:
            return self.fa1r
        if FB_BASE <= off < FB_BASE + 8 * N_BANKS:
            b, r = divmod(off - FB_BASE, 8)
            return self.fr[b][r // 4]
        return 0

    def write(self, off: int, v: int) -> None:
        self.changed()
        v &= 0xFFFFFFFF
        if off == MCR:
            if v & MCR_RESET:  # software master reset (24.9.2): back to sleep mode
                self.reset()
                return
            was_init = self.inak
            self.mcr = v & 0x000100FF
            self._mode()
            if was_init and not self.inak and self.boff and not (self.mcr & MCR_ABOM):
                self.recovery_armed = True  # 24.7.6: recovery starts after leaving init
        elif off == MSR:
            pass  # ERRI/WKUI/SLAKI are rc_w1 interrupt flags: no interrupts modelled
        elif off == TSR:
            for mb in range(3):
                if v & (1 << (8 * mb)):          # RQCPx: clears RQCP, TXOK, ALST, TERR
                    self.tsr_status[mb] = 0
                if v & (1 << (8 * mb + 7)) and self.tx_pending[mb]:   # ABRQx
                    self.tx_pending[mb] = False
                    self.tsr_status[mb] = 1      # RQCP set, TXOK clear: aborted
        elif off in (RF0R, RF1R):
            i = (off - RF0R) // 4
            if v & RF_FOVR:
                self.fovr[i] = False
            if v & RF_RFOM and self.fifo[i]:
                self.fifo[i].pop(0)
        elif off == IER:
            self.ier = v
        elif off == ESR:
            self.lec = (v >> 4) & 7  # LEC is the only writable field
        elif off == BTR:
            if self.inak:  # 24.9.2: "can only be accessed by software when in init mode"
                self.btr = v & 0xC37F03FF
        elif TX_BASE <= off < TX_BASE + 0x30:
            mb, reg = divmod(off - TX_BASE, 16)
            if self.tx_pending[mb]:
                return  # 24.7.1: a mailbox that is not empty cannot be written
            self.tx[mb][reg // 4] = v
            self._txf[mb] = None
            if reg == 0 and v & 1:
                self.tx_pending[mb] = True
                self.tsr_status[mb] = 0  # RQCP cleared by a new request
                self.tx_seq += 1
                self.tx_order[mb] = self.tx_seq
        elif off == FMR:
            self.fmr = (self.fmr & ~1) | (v & 1)
        elif off in (FM1R, FS1R, FFA1R):
            if self.fmr & 1:  # writable in filter init mode only (24.9.5)
                setattr(self, {FM1R: "fm1r", FS1R: "fs1r", FFA1R: "ffa1r"}[off], v & 0x3FFF)
        elif off == FA1R:
            self.fa1r = v & 0x3FFF
        elif FB_BASE <= off < FB_BASE + 8 * N_BANKS:
            b, r = divmod(off - FB_BASE, 8)
            if (self.fmr & 1) or not (self.fa1r >> b) & 1:  # FINIT or bank inactive
                self.fr[b][r // 4] = v

    def _mode(self) -> None:
        """MCR.INRQ / SLEEP -> MSR.INAK / SLAK. Entering init waits for the current bus
        activity and leaving it for 11 recessive bits on the real cell; here at once."""
        if self.mcr & MCR_INRQ:
            self.inak, self.slak = True, False
        elif self.mcr & MCR_SLEEP:
            self.inak, self.slak = False, True
        else:
            self.inak = self.slak = False

    def _tsr(self) -> int:
        p = self.tx_pending
        if not (p[0] or p[1] or p[2]):   # all empty: TME0..2, CODE 0, no LOW bits
            st = self.tsr_status
            return (st[0] & 0xF) | (st[1] & 0xF) << 8 | (st[2] & 0xF) << 16 | 7 << 26
        v = 0
        empty = [mb for mb in range(3) if not self.tx_pending[mb]]
        for mb in range(3):
            v |= (self.tsr_status[mb] & 0xF) << (8 * mb)
            if not self.tx_pending[mb]:
                v |= 1 << (26 + mb)
        if empty:
            code = empty[0]
        else:
            code = self._lowest_priority()
        v |= code << 24
        if not empty:
            v |= 1 << (29 + self._lowest_priority())
        return v

    def _priority_key(self, mb: int):
        if self.mcr & MCR_TXFP:
            return (self.tx_order[mb], mb)
        f = self.mailbox_frame(mb)
        return (f.arbitration_bits(), mb)

    def _lowest_priority(self) -> int:
        pend = [mb for mb in range(3) if self.tx_pending[mb]]
        return max(pend, key=self._priority_key) if pend else 0

    def _esr(self) -> int:
        v = (self.rec & 0xFF) << 24 | (min(self.tec, 255) & 0xFF) << 16 | self.lec << 4
        if self.boff:
            v |= ESR_BOFF
        if self.tec > 127 or self.rec > 127:
            v |= ESR_EPVF
        if self.tec >= 96 or self.rec >= 96:
            v |= ESR_EWGF
        return v

    # -- filters (24.7.4) ---------------------------------------------------------------------
    def filter_match(self, f: Frame) -> Optional[tuple[int, int]]:
        """(fifo, FMI) of the highest-priority matching filter, or None (frame dropped)."""
        key = (self.fm1r, self.fs1r, self.ffa1r, self.fa1r, f.ir_word())
        if self._match_key != key[:4] or self._match_fr != self.fr:
            self._match_cache = {}
            self._match_key, self._match_fr = key[:4], [list(b) for b in self.fr]
        hit = self._match_cache.get(key[4], 0)
        if hit == 0:
            hit = self._match_cache[key[4]] = self._filter_match(f)
        return hit

    _match_key = None
    _match_fr = None

    def _filter_match(self, f: Frame) -> Optional[tuple[int, int]]:
        best = None  # (priority key, fifo, fmi)
        numbers = [0, 0]
        w32, w16 = f.ir_word(), f.filter16()
        for b in range(N_BANKS):
            fifo = (self.ffa1r >> b) & 1
            scale32 = (self.fs1r >> b) & 1
            listmode = (self.fm1r >> b) & 1
            r1, r2 = self.fr[b]
            active = (self.fa1r >> b) & 1
            if scale32:
                cands = [(r1, None), (r2, None)] if listmode else [(r1, r2)]
                width = 0
            else:
                if listmode:
                    cands = [(r1 & 0xFFFF, None), (r1 >> 16, None), (r2 & 0xFFFF, None), (r2 >> 16, None)]
                else:
                    cands = [(r1 & 0xFFFF, r1 >> 16), (r2 & 0xFFFF, r2 >> 16)]
                width = 1
            for ident, mask in cands:
                fmi = numbers[fifo]
                numbers[fifo] += 1
                if not active:
                    continue
                word = w32 if scale32 else w16
                if mask is None:
                    ok = (word & ~1 & 0xFFFFFFFF) == (ident & ~1 & 0xFFFFFFFF) if scale32 else word == ident
                else:
                    ok = ((word ^ ident) & mask & (0xFFFFFFFE if scale32 else 0xFFFF)) == 0
                if ok:
                    key = (width, 0 if mask is None else 1, fmi)
                    if best is None or key < best[0]:
                        best = (key, fifo, fmi)
        return None if best is None else (best[1], best[2])

    # -- bus side -----------------------------------------------------------------------------
    def participating(self) -> bool:
        return not self.inak and not self.slak and not self.boff

    def mailbox_frame(self, mb: int) -> Frame:
        f = self._txf[mb]
        if f is None:
            f = self._txf[mb] = frame_from_ir(*self.tx[mb])
        return f

    def tx_candidate(self) -> Optional[int]:
        """The mailbox this cell offers to the bus now, or None."""
        p = self.tx_pending
        if not (p[0] or p[1] or p[2]) or not self.participating():
            return None
        pend = [mb for mb in range(3) if self.tx_pending[mb]]
        return min(pend, key=self._priority_key) if pend else None

    def tx_result(self, mb: int, ok: bool, lost_arbitration: bool = False, lec: int = LEC_BIT_DOMINANT) -> None:
        """The end of a transmission attempt of mailbox mb (24.7.1, 24.7.6)."""
        if ok:
            self.changed()
            self.tx_pending[mb] = False
            self.tsr_status[mb] = 0b0011  # RQCP + TXOK
            self.tec = max(0, self.tec - 1)
            self.stats["tx_ok"] += 1
            return
        if lost_arbitration:
            if self.mcr & MCR_NART:
                self.changed()
                self.tx_pending[mb] = False
                self.tsr_status[mb] = 0b0101  # RQCP + ALST
            return                        # (retried: nothing a register shows changes)
        self.changed()
        self.lec = lec
        self.stats["tx_err"] += 1
        if not (lec == LEC_ACK and self.tec > 127):  # ISO 11898-1: no ACK while passive: no +8
            self.tec += 8
        if self.mcr & MCR_NART:
            self.tx_pending[mb] = False
            self.tsr_status[mb] = 0b1001  # RQCP + TERR
        else:
            self.tsr_status[mb] = 0b1000  # TERR; retried automatically
        if self.tec > 255:
            self.boff = True
            self.recovery_bits = 0
            self.recovery_armed = bool(self.mcr & MCR_ABOM)
            self.stats["bus_off"] += 1

    def recessive_bits(self, n: int) -> None:
        """n bit times of the bus in which this cell counts recessive-bit sequences towards
        leaving bus-off (an idle bus, or the 11 recessive bits that end each frame)."""
        if self.boff and (self.recovery_armed or self.mcr & MCR_ABOM):
            self.changed()
            self.recovery_bits += n
            if self.recovery_bits >= BUS_OFF_RECOVERY_BITS:
                self.boff = False
                self.tec = self.rec = 0
                self.recovery_bits = 0
                self.recovery_armed = False

    def receive(self, f: Frame) -> str:
        """A frame seen on the bus: 'accepted', 'filtered', 'overrun' or 'off'."""
        if not self.participating():
            return "off"
        if self.rec > 0:
            self.changed()
            self.rec = self.rec - 1 if self.rec <= 127 else 120
        if self.fmr & 1:
            return "filtered"  # filter init mode: reception deactivated
        m = self.filter_match(f)
        if m is None:
            self.stats["rx_filtered"] += 1   # (no register shows it)
            return "filtered"
        self.changed()
        fifo, fmi = m
        q = self.fifo[fifo]
        if len(q) >= 3:
            self.fovr[fifo] = True
            self.stats["rx_overrun"] += 1
            if len(self.lost_ids) < 1000:
                self.lost_ids.append(f.can_id if self.mcr & MCR_RFLM else q[-1][0].can_id)
            if not (self.mcr & MCR_RFLM):
                q[-1] = (f, fmi)  # the last message is overwritten
            return "overrun"
        q.append((f, fmi))
        self.stats["rx_ok"] += 1
        return "accepted"


BxCan.IMAGE_GROUPS = _image_groups()
