"""Register models of the STM32F103 peripherals that a leg board touches (RM0008 Rev 21,
PM0056 for SysTick and SCB), other than bxCAN (bxcan.py).

Only registers with side effects are behind Python callbacks (Unicorn mmio_map); blocks
whose registers are plain storage (TIM4, AFIO, FLASH ACR) are RAM that the harness reads.
Each class has read(off) / write(off, value) with word offsets from its base, and reset().
"""
from __future__ import annotations


class BoardStop(Exception):
    """Raised inside the model to end a run early (watchdog, system reset)."""


class Rcc:
    """RCC (RM0008 7.3): HSE/PLL ready bits follow their enables, SWS follows SW (once the
    source is ready), the enable registers are storage, RCC_CSR keeps the reset flags."""
    BASE = 0x40021000

    def __init__(self):
        self.csr_flags = (1 << 26) | (1 << 27)  # PINRSTF + PORRSTF after power-on
        self.reset()

    def reset(self) -> None:
        self.cr = 0x00000083  # HSION + HSIRDY, HSITRIM = 16
        self.cfgr = 0
        self.regs = {0x08: 0, 0x0C: 0, 0x10: 0, 0x14: 0x14, 0x18: 0, 0x1C: 0, 0x20: 0}
        self.lsi_on = False

    def read(self, off: int) -> int:
        if off == 0x00:
            v = self.cr & ~((1 << 1) | (1 << 17) | (1 << 25))
            if self.cr & 1:
                v |= 1 << 1                          # HSIRDY
            if self.cr & (1 << 16):
                v |= 1 << 17                         # HSERDY (8 MHz crystal present)
            if self.cr & (1 << 24) and (not (self.cfgr >> 16) & 1 or self.cr & (1 << 16)):
                v |= 1 << 25                         # PLLRDY once its source runs
            return v
        if off == 0x04:
            return (self.cfgr & ~0xC) | (self._sws() << 2)
        if off == 0x24:
            return self.csr_flags | (2 if self.lsi_on else 0) | (1 if self.lsi_on else 0)
        return self.regs.get(off, 0)

    def write(self, off: int, v: int) -> None:
        if off == 0x00:
            self.cr = v & 0x010D00F9 | (self.cr & 0)  # HSION HSITRIM HSEON HSEBYP CSSON PLLON
        elif off == 0x04:
            self.cfgr = v & 0x07FFFFF3
        elif off == 0x24:
            self.lsi_on = bool(v & 1)
            if v & (1 << 24):                        # RMVF clears the reset flags
                self.csr_flags = 0
        elif off in self.regs:
            self.regs[off] = v

    def _sws(self) -> int:
        sw = self.cfgr & 3
        r = self.read(0)
        if sw == 1 and r & (1 << 17):
            return 1
        if sw == 2 and r & (1 << 25):
            return 2
        return 0 if sw != 0 or r & 2 else 0

    def sysclk_hz(self) -> int:
        sws = self._sws()
        if sws == 0:
            return 8_000_000
        if sws == 1:
            return 8_000_000
        src = 8_000_000 if (self.cfgr >> 16) & 1 else 4_000_000     # HSE, or HSI / 2
        if (self.cfgr >> 16) & 1 and (self.cfgr >> 17) & 1:
            src //= 2                                                 # PLLXTPRE: HSE / 2
        mul = min(((self.cfgr >> 18) & 0xF) + 2, 16)
        return src * mul

    def hclk_hz(self) -> int:
        hpre = (self.cfgr >> 4) & 0xF
        div = 1 if hpre < 8 else (2, 4, 8, 16, 64, 128, 256, 512)[hpre - 8]
        return self.sysclk_hz() // div

    def pclk1_hz(self) -> int:
        p = (self.cfgr >> 8) & 7
        return self.hclk_hz() // (1 if p < 4 else (2, 4, 8, 16)[p - 4])

    def apb1_enabled(self, bit: int) -> bool:
        return bool((self.regs[0x1C] >> bit) & 1)

    def apb2_enabled(self, bit: int) -> bool:
        return bool((self.regs[0x18] >> bit) & 1)


class Gpio:
    """One GPIO port (RM0008 9.2): CRL/CRH storage, IDR from the pins (inputs from the
    harness; outputs read back their ODR level), ODR, BSRR/BRR set/reset ODR bits.
    Reads have no side effects; changed() is called at every change of state (as in
    bxcan.BxCan: the board may serve reads from a register image)."""

    changed = staticmethod(lambda: None)
    IMAGE_AFTER_WRITE = (0x0C,)   # ODR, for the writes to BSRR/BRR that change nothing (stm32.py)

    def __init__(self, name: str, base: int):
        self.name, self.BASE = name, base
        self.pins_in = 0       # levels the outside world drives on the pins in .driven
        self.driven = 0
        self.reset()

    def reset(self) -> None:
        self.changed()
        self.crl = self.crh = 0x44444444  # floating inputs
        self.odr = 0
        self.lckr = 0

    def mode(self, pin: int) -> int:
        return ((self.crl if pin < 8 else self.crh) >> (4 * (pin % 8))) & 0xF

    def is_output(self, pin: int) -> bool:
        return self.mode(pin) & 3 != 0

    def idr(self) -> int:
        # per pin: output -> ODR level; driven from outside -> that level; input with
        # pull (CNF = 10) -> the pull that ODR selects; floating/analog undriven -> 0
        if self._masks_of != (self.crl, self.crh):   # read every ms: the masks only when CRL/CRH change
            out_mask = pull_mask = 0
            for pin in range(16):
                m = ((self.crl if pin < 8 else self.crh) >> (4 * (pin % 8))) & 0xF
                if m & 3:
                    out_mask |= 1 << pin
                elif m == 0x8:
                    pull_mask |= 1 << pin
            self._masks_of, self._masks = (self.crl, self.crh), (out_mask, pull_mask)
        out_mask, pull_mask = self._masks
        ext = self.driven & ~out_mask
        return ((self.odr & out_mask) | (self.pins_in & ext) | (self.odr & pull_mask & ~ext & ~out_mask)) & 0xFFFF

    _masks_of = None

    def drive(self, pin: int, level: int | None) -> None:
        """The outside world drives pin to level (0/1), or lets it float (None)."""
        before = (self.driven, self.pins_in)
        if level is None:
            self.driven &= ~(1 << pin)
        else:
            self.driven |= 1 << pin
            self.pins_in = (self.pins_in & ~(1 << pin)) | ((level & 1) << pin)
        if (self.driven, self.pins_in) != before:
            self.changed()

    def read(self, off: int) -> int:
        if off == 0x08:
            return self.idr()
        return {0x00: self.crl, 0x04: self.crh, 0x0C: self.odr, 0x18: self.lckr}.get(off, 0)

    def write(self, off: int, v: int) -> None:
        before = (self.crl, self.crh, self.odr, self.lckr)
        if off == 0x00:
            self.crl = v
        elif off == 0x04:
            self.crh = v
        elif off == 0x0C:
            self.odr = v & 0xFFFF
        elif off == 0x10:
            self.odr = ((self.odr & ~(v >> 16)) | (v & 0xFFFF)) & 0xFFFF  # BSx wins over BRx
        elif off == 0x14:
            self.odr &= ~v & 0xFFFF
        elif off == 0x18:
            self.lckr = v
        if (self.crl, self.crh, self.odr, self.lckr) != before:   # (the LED is set every ms)
            self.changed()


class Adc:
    """ADC1 (RM0008 11): ADON power-up, calibration (RSTCAL, CAL clear when done), one
    regular conversion of the channel in SQR3.SQ1 on SWSTART (with EXTTRIG and
    EXTSEL = SWSTART) or on writing ADON = 1 again while on; EOC in SR, cleared by reading
    DR. The counts of each channel come from the harness (the plant's joint angles)."""
    BASE = 0x40012400

    def __init__(self):
        self.counts = [0] * 18
        self.reset()

    def reset(self) -> None:
        self.sr = 0
        self.regs = {o: 0 for o in range(0, 0x50, 4)}
        self.dr = 0
        self.conversions = 0

    def read(self, off: int) -> int:
        if off == 0x00:
            return self.sr
        if off == 0x4C:
            self.sr &= ~2  # EOC cleared by reading DR
            return self.dr
        return self.regs.get(off, 0)

    def write(self, off: int, v: int) -> None:
        if off == 0x00:
            self.sr &= v & 0x1F  # rc_w0
            return
        if off == 0x08:
            was_on = self.regs[0x08] & 1
            v2 = v & ~((1 << 2) | (1 << 3) | (1 << 22) | (1 << 21))  # CAL/RSTCAL/SWSTART done at once
            self.regs[0x08] = v2
            if not (v & 1):
                return
            start = (was_on and v & 1 and not (v & ((1 << 2) | (1 << 3) | (1 << 22)))) or \
                    (v & (1 << 22) and v & (1 << 20) and ((v >> 17) & 7) == 7)
            if start:
                ch = self.regs[0x34] & 0x1F
                self.dr = self.counts[ch] & 0xFFF if ch < len(self.counts) else 0
                self.sr |= 2 | 0x10  # EOC + STRT
                self.conversions += 1
            return
        if off in self.regs:
            self.regs[off] = v


class Iwdg:
    """IWDG (RM0008 19): 0xCCCC starts it (it cannot be stopped), 0xAAAA reloads, 0x5555
    unlocks PR/RLR. Counts down from RLR at LSI (40 kHz) / 4 * 2^PR; the model counts the
    board's ms and resets the board when the counter would reach 0."""
    BASE = 0x40003000
    LSI_HZ = 40_000

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.running = False
        self.unlocked = False
        self.pr, self.rlr = 0, 0xFFF
        self.since_kick_us = 0
        self.kicks = 0

    def timeout_us(self) -> int:
        return (self.rlr + 1) * (4 << self.pr) * 1_000_000 // self.LSI_HZ

    def read(self, off: int) -> int:
        return {0x04: self.pr, 0x08: self.rlr, 0x0C: 0}.get(off, 0)

    def write(self, off: int, v: int) -> None:
        v &= 0xFFFF
        if off == 0x00:
            if v == 0xCCCC:
                self.running, self.since_kick_us = True, 0
            elif v == 0xAAAA:
                self.since_kick_us = 0
                self.kicks += 1
                self.unlocked = False
            elif v == 0x5555:
                self.unlocked = True
            else:
                self.unlocked = False
        elif off == 0x04 and self.unlocked:
            self.pr = v & 7
        elif off == 0x08 and self.unlocked:
            self.rlr = v & 0xFFF

    def elapse(self, us: int) -> bool:
        """Time passes; True if the watchdog fires (the board must reset)."""
        if not self.running:
            return False
        self.since_kick_us += us
        return self.since_kick_us >= self.timeout_us()


class Scs:
    """The Cortex-M3 System Control Space page 0xE000E000 (PM0056 4.4, 4.5): SysTick, and
    the NVIC and SCB registers as storage; AIRCR.SYSRESETREQ resets the board.

    SysTick follows the contract of docs/boards.md "Emulated board": the harness grants
    time in ms; a read of SYST_CSR while granted time is left returns COUNTFLAG = 1 and
    consumes one SysTick period; a read with none left returns COUNTFLAG = 0 and ends the
    run (the board is idle until the next grant)."""
    BASE = 0xE000E000

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.csr = 0
        self.rvr = 0
        self.regs: dict[int, int] = {}

    def read(self, off: int) -> int:
        if off == 0x10:
            raise AssertionError("SYST_CSR reads are handled by the board")
        if off == 0x14:
            return self.rvr
        if off == 0x18:
            return 0
        if off == 0x1C:
            return 0x40000000 | 8999  # CALIB: NOREF, TENMS for 9 MHz (HCLK / 8)
        if off == 0xD00:
            return 0x412FC231  # CPUID: Cortex-M3 r2p1 (STM32F103)
        return self.regs.get(off, 0)

    def write(self, off: int, v: int) -> None:
        if off == 0x10:
            self.csr = v & 7
        elif off == 0x14:
            self.rvr = v & 0xFFFFFF
        elif off == 0x18:
            pass  # clears the counter and COUNTFLAG
        elif off == 0xD0C and (v >> 16) == 0x05FA and v & 4:
            raise BoardStop("SYSRESETREQ")
        else:
            self.regs[off] = v
