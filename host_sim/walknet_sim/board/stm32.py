"""One emulated STM32F103CB: a Cortex-M3 in Unicorn running the board image from its reset
vector, with the peripheral models of periph.py and bxcan.py behind Unicorn mmio_map.

Memory (RM0008 3.3, Table 3): flash 128 KB at 0x08000000, aliased at 0 (BOOT0 = 0);
system memory with the flash size and the 96-bit unique id (0x1FFFF7E0, 0x1FFFF7E8);
SRAM 20 KB; the peripheral pages the port uses. Plain storage (TIM2..4, AFIO/EXTI, PWR,
BKP, DBGMCU, the NVIC priority registers) is RAM without hooks; RCC, GPIO A/B/C, ADC1,
IWDG, CAN1, the flash interface (FPEC, flash.py) and the SCS page (SysTick, SCB) go through
callbacks. Any other access stops the board with the address named (BoardError): nothing
is silently unmodelled.

The flash is executable memory that the bus cannot write: a CPU store to it reaches the
FPEC model (a write-protection hook), which programs, ignores or refuses it as the chip
would. Unicorn completes a store the hook lets through; where the FPEC keeps the old
content (PGERR, PG = 0, locked) the model puts it back at the next peripheral access, the
next flash store or when the run returns, whichever comes first, so that code reading the
flash back after the manual's BSY poll (an FLASH_SR read) sees what the chip holds. Code
that read the cell back without touching any peripheral first would see the refused value
(a run cannot be stopped inside a store hook without losing Unicorn's PC). Changed
flash bytes drop Unicorn's translated code there (both the 0x08000000 and the 0 alias).
An operation stalls the CPU for its duration (flash.py): the board's time advances by it,
and a board stalled past the granted ms waits out the following grants.

Power (tests): Fpec.cut_after(n) cuts the power at an operation; the board is then off
(no CPU, the CAN cell reset, so off the bus) until power_on().

Time: the harness grants time (run_until(ms)); SysTick turns it into COUNTFLAG reads
(periph.Scs). If the CPU runs the granted time's worth of cycles (72 per us) without
reading SYST_CSR, the time has passed all the same (a hung loop): the watchdog counts it.
"""
from __future__ import annotations

import ctypes
import threading
import time
from pathlib import Path
from typing import Callable, Optional

from unicorn import UC_ARCH_ARM, UC_ERR_FETCH_PROT, UC_HOOK_MEM_INVALID, UC_MODE_MCLASS, UC_MODE_THUMB, Uc, UcError
from unicorn.arm_const import UC_ARM_REG_LR, UC_ARM_REG_PC, UC_ARM_REG_SP, UC_ARM_REG_XPSR, UC_ARM_REG_R0

from unicorn import UC_MEM_WRITE_PROT
from unicorn.arm_const import UC_ARM_REG_BASEPRI, UC_ARM_REG_CONTROL, UC_ARM_REG_FAULTMASK, UC_ARM_REG_PRIMASK
from unicorn.unicorn_py3.unicorn import MMIO_READ_CFUNC, MMIO_WRITE_CFUNC, uclib

from .bxcan import BxCan
from .flash import Fpec, FlashBusError, PowerCut
from .periph import Adc, BoardStop, Gpio, Iwdg, Rcc, Scs

FLASH_BASE, FLASH_SIZE = 0x08000000, 128 * 1024
SRAM_BASE, SRAM_SIZE = 0x20000000, 20 * 1024
SYSMEM_BASE = 0x1FFFF000
UID_ADDR, FSIZE_ADDR = 0x1FFFF7E8, 0x1FFFF7E0
CAN1_BASE = 0x40006400
TIM4_BASE = 0x40000800
SYST_CSR = 0xE000E010
CYCLES_PER_US = 72
RAM_PAGES = [(0x40000000, 0xC00, "TIM2-4"), (0x40006C00, 0x800, "BKP+PWR"), (0x40010000, 0x800, "AFIO+EXTI"),
             (0xE000E400, 0x800, "NVIC"), (0xE0042000, 0x400, "DBGMCU")]
STOP_ADDR = 0xFFFFFFF0  # never executed: the fixed "until" of every emu_start


class _Watch:
    """One thread for every board: stops an emu_start that runs longer than STUCK_WALL_S of
    wall time (a loop that never reads SysTick again). The exact alternative, Unicorn's
    instruction count (Board.exact_budget), costs 2.4x in speed, because it hooks every
    instruction. A run stopped so is treated as stuck for the whole grant, so the board's
    model time, and so the watchdog, stay deterministic; only the CPU state inside the stuck
    loop depends on when it was stopped."""
    STUCK_WALL_S = 2.0

    def __init__(self):
        self._board = None
        self._t0 = 0.0
        self._lock = threading.Lock()
        self._thread = None

    def arm(self, board) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="board-watch", daemon=True)
            self._thread.start()
        self._t0 = time.monotonic()
        self._board = board

    def disarm(self) -> None:
        self._board = None

    def _loop(self) -> None:
        while True:
            time.sleep(0.05)
            b = self._board
            if b is not None and time.monotonic() - self._t0 > self.STUCK_WALL_S:
                with self._lock:
                    if self._board is b:
                        b._stop_reason = b._stop_reason or "stuck"
                        b.uc.emu_stop()


_WATCH = _Watch()


class _MmioImage(ctypes.Structure):
    """wn_mmio_image_t of mmio_image.c: a page's register words, which of them are valid, and
    the Python read that fills them."""
    _fields_ = [("word", ctypes.c_uint32 * 256), ("valid", ctypes.c_uint8 * 256), ("fallback", MMIO_READ_CFUNC),
                ("write_fallback", MMIO_WRITE_CFUNC)]


class _SysTick(ctypes.Structure):
    """wn_systick_t of mmio_image.c: SYST_CSR and the granted ms left, as the board holds them."""
    _fields_ = [("csr", ctypes.c_uint32), ("left", ctypes.c_int32), ("idle", ctypes.c_uint8),
                ("fallback", MMIO_READ_CFUNC), ("emu_stop", ctypes.c_void_p)]


def _mmio_image_lib():
    """build/host/libwnmmio.so (mk/board_emu.mk), or None: then every read calls Python."""
    from .. import paths
    path = paths.BUILD / "host" / "libwnmmio.so"
    if not path.exists():
        return None
    lib = ctypes.CDLL(str(path))
    return (ctypes.cast(lib.wn_mmio_image_read, MMIO_READ_CFUNC), lib, ctypes.cast(lib.wn_systick_read, MMIO_READ_CFUNC),
            ctypes.cast(lib.wn_gpio_image_write, MMIO_WRITE_CFUNC))


_IMAGE_READ = None


class BoardError(RuntimeError):
    """The board did something the model refuses (named address, clock, fault)."""


def load_elf_segments(path: Path) -> list[tuple[int, bytes]]:
    """The PT_LOAD segments of an ELF32 little-endian file at their physical addresses,
    as a probe programs them (what `make flash` writes)."""
    import struct
    raw = Path(path).read_bytes()
    if raw[:4] != b"\x7fELF" or raw[4] != 1 or raw[5] != 1:
        raise BoardError(f"{path}: not an ELF32 little-endian file")
    e_phoff, = struct.unpack_from("<I", raw, 28)
    e_phentsize, e_phnum = struct.unpack_from("<HH", raw, 42)
    segs = []
    for i in range(e_phnum):
        p_type, p_offset, _vaddr, p_paddr, p_filesz, _memsz, _flags, _align = \
            struct.unpack_from("<IIIIIIII", raw, e_phoff + i * e_phentsize)
        if p_type == 1 and p_filesz:
            segs.append((p_paddr, raw[p_offset:p_offset + p_filesz]))
    return segs


class Board:
    """One leg board. flash_images: (address, bytes) pieces written into flash."""

    def __init__(self, flash_images: list[tuple[int, bytes]], uid: bytes = bytes(range(12)), name: str = "board"):
        self.name = name
        self.uc = uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
        self._flash = ctypes.create_string_buffer(b"\xff" * FLASH_SIZE, FLASH_SIZE)
        uc.mem_map_ptr(FLASH_BASE, FLASH_SIZE, 5, ctypes.addressof(self._flash))
        uc.mem_map_ptr(0, FLASH_SIZE, 5, ctypes.addressof(self._flash))   # boot alias
        for addr, data in flash_images:
            if not (FLASH_BASE <= addr and addr + len(data) <= FLASH_BASE + FLASH_SIZE):
                raise BoardError(f"{name}: image piece at 0x{addr:08x} (+{len(data)}) is outside the flash")
            ctypes.memmove(ctypes.addressof(self._flash) + addr - FLASH_BASE, data, len(data))
        uc.mem_map(SYSMEM_BASE, 0x1000, 1)
        uc.mem_write(FSIZE_ADDR, (128).to_bytes(2, "little"))
        uc.mem_write(UID_ADDR, uid[:12])
        uc.mem_map(SRAM_BASE, SRAM_SIZE, 3)   # read/write; executable from the first fetch there (run_until)
        self._pages = {}      # the storage pages in host memory, so that the harness reads TIM4 directly
        for base, size, _n in RAM_PAGES:
            buf = self._pages[base] = ctypes.create_string_buffer(size)
            uc.mem_map_ptr(base, size, 3, ctypes.addressof(buf))
        self._tim4 = ctypes.addressof(self._pages[0x40000000]) + TIM4_BASE - 0x40000000
        self._pwm_key = self._pwm = None
        self._ram_exec = False
        self.rcc, self.adc, self.iwdg, self.scs, self.can = Rcc(), Adc(), Iwdg(), Scs(), BxCan()
        self.fpec = Fpec(self._flash, stall=self._stall, changed=self._flash_changed)
        self.gpio = {p: Gpio(p, b) for p, b in (("A", 0x40010800), ("B", 0x40010C00), ("C", 0x40011000))}
        self._mmio_refs: list = []
        self._image_drops: list = []
        self._pc_reg = ctypes.c_uint32()
        self._pc_ref = ctypes.byref(self._pc_reg)
        self._images: list[tuple[_MmioImage, object]] = []   # (image, model)
        for model in (self.rcc, self.adc, self.iwdg, self.fpec):
            self._mmio(model.BASE, 0x400, model)
        for base, model in [(g.BASE, g) for g in self.gpio.values()] + [(CAN1_BASE, self.can)]:
            self._mmio(base, 0x400, model, image=True)   # reads without side effects: an image
        for page in (0x000, 0xC00):
            self._scs_page(page)
        # The invalid-access hook covers everything but the plain RAM (SRAM and the storage
        # pages), which cannot be accessed invalidly (SRAM fetches: run_until): Unicorn 2.1 takes
        # the slow path (notdirty_write, a TB look-up) for every store to a page that a memory
        # hook covers or that is executable, which was a third of the emulator's time.
        lo = 0
        for base, size in sorted([(SRAM_BASE, SRAM_SIZE)] + [(b, n) for b, n, _name in RAM_PAGES]):
            if base > lo:
                uc.hook_add(UC_HOOK_MEM_INVALID, self._invalid, None, lo, base - 1)
            lo = base + size
        uc.hook_add(UC_HOOK_MEM_INVALID, self._invalid, None, lo, 0xFFFFFFFF)
        uc.ctl_exits_enabled(True)
        uc.ctl_set_exits([STOP_ADDR])
        self.ms = 0                # the board's SysTick ms since power-on (model time)
        self.grant_until = 0
        self.resets = 0            # watchdog / system resets
        self.reset_reasons: list[tuple[int, str]] = []
        self.on_ms: list[Callable[["Board"], None]] = []   # called for each consumed ms
        self.on_reset: list[Callable[["Board", str], None]] = []   # at each reset, before the CPU starts
        self._stop_reason: Optional[str] = None
        self._idle = False
        self.exact_budget = False  # True: Unicorn's instruction count bounds every run (slower)
        self.powered = True
        self._stall_us = 0.0       # the part of a ms that flash operations have used so far
        self._undo: list[tuple[int, bytes]] = []   # flash bytes to put back after a store
        self._dirty: list[tuple[int, int]] = []    # flash ranges changed during this run
        self._replay = None        # (pc, access, held): the store a stall stopped, run again
        self.can_stats_lives: list[dict] = []      # the CAN cell's counters before each reset
        self.cpu_reset()

    # -- memory-mapped models -----------------------------------------------------------------
    # Every register access of the firmware to a modelled block is one call of these (about
    # ten per board and ms), so they are registered with Unicorn's C API directly
    # (_mmio_map_raw) instead of through uc.mmio_map, whose three Python frames per access
    # around them cost more than the models themselves. An exception in one is handled as
    # the binding's own callbacks handle it (_hook_failed): kept, the run stopped, raised by
    # emu_start.
    def _mmio_map_raw(self, base: int, size: int, rd, wr) -> None:
        r, w = MMIO_READ_CFUNC(rd), MMIO_WRITE_CFUNC(wr)
        self._mmio_refs.append((r, w))       # alive as long as the board
        status = uclib.uc_mmio_map(self.uc._uch, base, size, r, None, w, None)
        if status != 0:
            raise UcError(status)

    def _hook_failed(self, e: BaseException) -> int:
        if self.uc._hook_exception is None:
            self.uc._hook_exception = e
        self.uc.emu_stop()
        return 0

    def _mmio(self, base: int, size: int, model, image: bool = False) -> None:
        """image: the model's reads have no side effects and it calls model.changed() before
        every change of its state (bxcan.BxCan, periph.Gpio); its registers are then read from
        a register image in C (mmio_image.c) once read, until the model changes."""
        global _IMAGE_READ
        read, write = model.read, model.write
        groups = getattr(model, "IMAGE_GROUPS", {})
        img = None
        if image:
            if _IMAGE_READ is None:
                _IMAGE_READ = _mmio_image_lib() or False
            if _IMAGE_READ:
                img = _MmioImage()
                self._images.append((img, model))
                valid, word = img.valid, img.word
                drop = ctypes.addressof(img) + _MmioImage.valid.offset
                live = [False]

                def changed():
                    if live[0]:
                        live[0] = False
                        ctypes.memset(drop, 0, 256)
                model.changed = changed
                self._image_drops.append(changed)
        after_write = getattr(model, "IMAGE_AFTER_WRITE", ()) if img is not None else ()

        def rd(_h, off, size, _ud):
            try:
                if self._undo:
                    self._settle()
                try:
                    v = read(off & ~3) & 0xFFFFFFFF
                    if img is not None and not self._undo and self._replay is None:
                        word[off >> 2] = v
                        valid[off >> 2] = 1
                        live[0] = True
                        for o in groups.get(off & ~3, ()):   # the registers read with it
                            word[o >> 2] = read(o) & 0xFFFFFFFF
                            valid[o >> 2] = 1
                    return (v >> (8 * (off & 3))) & ((1 << (8 * size)) - 1)
                except BoardStop as e:
                    return self._stop(str(e)) or 0
            except BaseException as e:
                return self._hook_failed(e)

        def wr(_h, off, size, value, _ud):
            try:
                if self._undo:
                    self._settle()
                if self._replay is not None and self._replayed(("mmio", base + off, value)):
                    return
                try:
                    write(off & ~3, (value << (8 * (off & 3))) & 0xFFFFFFFF)
                except BoardStop as e:
                    self._stop(str(e))
                except PowerCut as e:           # an erase started by FLASH_CR.STRT
                    self.power_off(str(e))
                if self._stop_reason == "stall":
                    self._replay = (None, ("mmio", base + off, value), None)   # pc: when stopped
                    self._drop_images()     # (no write may be passed over in C while it is pending)
                elif after_write and not self._undo and self._replay is None:
                    for o in after_write:   # what the C write needs to know (wn_gpio_image_write)
                        word[o >> 2] = read(o) & 0xFFFFFFFF
                        valid[o >> 2] = 1
                        live[0] = True
            except BaseException as e:
                self._hook_failed(e)
        if img is None:
            self._mmio_map_raw(base, size, rd, wr)
            return
        img.fallback = MMIO_READ_CFUNC(rd)
        w = img.write_fallback = MMIO_WRITE_CFUNC(wr)
        self._mmio_refs.append((img, w))
        cw = _IMAGE_READ[3] if after_write and len(_IMAGE_READ) > 3 else w
        status = uclib.uc_mmio_map(self.uc._uch, base, size, _IMAGE_READ[0], ctypes.byref(img), cw, ctypes.byref(img))
        if status != 0:
            raise UcError(status)

    def _drop_images(self) -> None:
        for changed in self._image_drops:
            changed()

    def _scs_page(self, page: int) -> None:
        scs = self.scs

        def rd(_h, off, size, _ud):
            try:
                off += page
                if off & ~3 == 0x10:
                    return self._systick_csr()
                return (scs.read(off & ~3) >> (8 * (off & 3))) & ((1 << (8 * size)) - 1)
            except BaseException as e:
                return self._hook_failed(e)

        def wr(_h, off, size, value, _ud):
            try:
                try:
                    scs.write((off + page) & ~3, (value << (8 * (off & 3))) & 0xFFFFFFFF)
                except BoardStop as e:
                    self._stop(str(e))
                if st is not None:
                    st.csr = scs.csr
            except BaseException as e:
                self._hook_failed(e)
        global _IMAGE_READ
        if _IMAGE_READ is None:
            _IMAGE_READ = _mmio_image_lib() or False
        st = None
        if page == 0 and _IMAGE_READ and len(_IMAGE_READ) > 2:
            # the idle SysTick reads in C (mmio_image.c); self._systick keeps it in step
            st = self._systick = _SysTick()
            st.fallback = MMIO_READ_CFUNC(rd)
            st.emu_stop = ctypes.cast(uclib.uc_emu_stop, ctypes.c_void_p)
            w = MMIO_WRITE_CFUNC(wr)
            self._mmio_refs.append((st, w))
            status = uclib.uc_mmio_map(self.uc._uch, 0xE000E000, 0x400, _IMAGE_READ[2], ctypes.byref(st), w, None)
            if status != 0:
                raise UcError(status)
            return
        self._mmio_map_raw(0xE000E000 + page, 0x400, rd, wr)

    _systick: Optional[_SysTick] = None

    def _invalid(self, uc, access, address, size, value, _ud):
        if access == UC_MEM_WRITE_PROT and (address < FLASH_SIZE or FLASH_BASE <= address < FLASH_BASE + FLASH_SIZE):
            return self._flash_write(address, size, value)
        self._stop(f"fault: access to unmodelled address 0x{address:08x} (size {size}, type {access}) "
                   f"at pc 0x{uc.reg_read(UC_ARM_REG_PC):08x}")
        return False

    def _stop(self, reason: str) -> None:
        if self._stop_reason is None:
            self._stop_reason = reason
        self.uc.emu_stop()

    # -- the flash behind the FPEC ----------------------------------------------------------------
    def _flash_write(self, address: int, size: int, value: int) -> bool:
        """A CPU store to the flash: True lets Unicorn complete it (then put right by _settle
        where the FPEC kept other bytes), False ends the run (bus error, power cut)."""
        if self._undo:
            self._settle()
        off = address if address < FLASH_SIZE else address - FLASH_BASE
        key = ("flash", address, value)
        if self._replay is not None and self._replay[1] == key:
            held = self._replay[2]
            self._replay = None
            if held != (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little"):
                self._undo.append((off, held))
                self._drop_images()
            return True
        try:
            held = self.fpec.cpu_write(address, size, value)
        except FlashBusError as e:
            self._stop(f"fault: bus error: {e}")
            return False
        except PowerCut as e:
            self.power_off(str(e))
            return False
        if held != (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little"):
            self._undo.append((off, held))   # put back at the next peripheral access
            self._drop_images()              # (which must reach Python to do it)
        if self._stop_reason == "stall":
            self._replay = (None, key, held)
            self._drop_images()
        return True

    def _replayed(self, key) -> bool:
        """Unicorn stopped inside a store hook resumes by executing that store again: the
        access that started a flash operation (and stopped the run for its stall) must not
        start it twice. True if this access is that replay (then it is skipped)."""
        r, self._replay = self._replay, None
        return r[1] == key

    def _settle(self) -> None:
        undo, self._undo = self._undo, []
        for off, data in undo:
            ctypes.memmove(ctypes.addressof(self._flash) + off, data, len(data))
            self._flash_changed(off, len(data))

    def _flash_changed(self, off: int, n: int) -> None:
        """Flash bytes changed: Unicorn's code translated from them must go. Dropping it from
        inside a hook crashes Unicorn 2.1, so it is done when the run returns (every ms at
        the latest, and at every reset): code just programmed is run from a later run."""
        self._dirty.append((off, n))

    def _drop_dirty_code(self) -> None:
        dirty, self._dirty = self._dirty, []
        for off, n in dirty:
            for base in (FLASH_BASE, 0):
                self.uc.ctl_remove_cache(base + off, base + off + n)

    def _stall(self, us: float) -> None:
        """The CPU waits for the flash for `us` (flash.py): the board's time runs on."""
        self._stall_us += us
        while self._stall_us >= 1000.0:
            self._stall_us -= 1000.0
            self._advance_ms()
        if self.ms > self.grant_until:
            self._stop("stall")

    def flash_bytes(self, addr: int, n: int) -> bytes:
        """The flash content (what a probe would read back) from addr (0x08000000-based)."""
        if not (FLASH_BASE <= addr and addr + n <= FLASH_BASE + FLASH_SIZE):
            raise BoardError(f"0x{addr:08x} (+{n}) is outside the flash")
        return ctypes.string_at(ctypes.addressof(self._flash) + addr - FLASH_BASE, n)

    def power_off(self, why: str = "power off") -> None:
        """The supply goes: the CPU stops where it is, the CAN cell leaves the bus."""
        self.powered = False
        self.power_off_reason = why
        self._stop("power off")
        self.can_stats_lives.append(dict(self.can.stats))
        self.can.reset()

    def power_on(self) -> None:
        """Power-on reset (RM0008 7.1.2): RAM content is lost (the model clears it), the chip
        resets with PORRSTF and PINRSTF, the CPU starts from the reset vector."""
        self.uc.mem_write(SRAM_BASE, b"\0" * SRAM_SIZE)
        self.powered = True
        self._stall_us = 0.0
        self.fpec.cut_at = None
        self.system_reset("power-on")
        self.rcc.csr_flags = (1 << 26) | (1 << 27)

    # -- SysTick: the harness's time grant ------------------------------------------------------
    def systick_period_us(self) -> float:
        clk = self.rcc.hclk_hz() if self.scs.csr & 4 else self.rcc.hclk_hz() / 8
        return (self.scs.rvr + 1) * 1e6 / clk

    def _systick_csr(self) -> int:
        csr = self.scs.csr
        if not csr & 1:
            return csr
        if self.ms >= self.grant_until:
            self._idle = True
            uclib.uc_emu_stop(self.uc._uch)   # (uc.emu_stop without the binding's layer)
            return csr
        # the period depends on these registers only (systick_period_us): checked when one changed
        key = (csr & 4, self.scs.rvr, self.rcc.cfgr, self.rcc.cr)
        if key != self._period_key:
            p = self.systick_period_us()
            if abs(p - 1000.0) > 1e-6:
                self._stop(f"SysTick period is {p:.3f} us (LOAD {self.scs.rvr}, HCLK {self.rcc.hclk_hz()} Hz): "
                           "the model grants whole ms")
                return csr
            self._period_key = key
        self._advance_ms()
        return csr | (1 << 16)

    _period_key = None   # the registers of the last SysTick period found to be 1 ms

    def _advance_ms(self) -> None:
        self.ms += 1
        if self._systick is not None:
            self._systick.left = self.grant_until - self.ms
        for f in self.on_ms:
            f(self)
        if self.iwdg.elapse(1000):
            self._stop("IWDG")

    # -- reset and run --------------------------------------------------------------------------
    def cpu_reset(self) -> None:
        """Core reset from the vector table at 0 (the flash alias): SP and PC from words 0
        and 1, Thumb state. RAM keeps its content, as on silicon."""
        sp = int.from_bytes(self.uc.mem_read(0, 4), "little")
        pc = int.from_bytes(self.uc.mem_read(4, 4), "little")
        if pc == 0xFFFFFFFF or not pc & 1:
            raise BoardError(f"{self.name}: no valid reset vector (0x{pc:08x}): flash empty or not Thumb code")
        self.uc.reg_write(UC_ARM_REG_SP, sp)
        self.uc.reg_write(UC_ARM_REG_LR, 0xFFFFFFFF)
        self.uc.reg_write(UC_ARM_REG_XPSR, 0x01000000)
        for reg in (UC_ARM_REG_CONTROL, UC_ARM_REG_PRIMASK, UC_ARM_REG_FAULTMASK, UC_ARM_REG_BASEPRI):
            self.uc.reg_write(reg, 0)   # thread mode on MSP, interrupts unmasked (PM0056 2.1.3)
        self.pc = pc & ~1

    def system_reset(self, reason: str) -> None:
        """A reset of the whole chip but its RAM (RM0008 7.1): "IWDG", "SYSRESETREQ" or "pin"
        (and "power-on" from power_on). The flash keeps its content; the FPEC locks again."""
        self.resets += 1
        self.reset_reasons.append((self.ms, reason))
        if self.powered and reason != "power-on":
            self.can_stats_lives.append(dict(self.can.stats))
        self._settle()
        self._drop_dirty_code()
        for m in (self.adc, self.iwdg, self.scs, self.can, self.fpec, *self.gpio.values()):
            m.reset()
        self.rcc.reset()
        self.rcc.csr_flags |= {"IWDG": 1 << 29, "SYSRESETREQ": 1 << 28}.get(reason, 0)
        self.rcc.csr_flags |= 1 << 26  # PINRSTF: the pin, and the pulse of every internal reset
        for base, size, _n in RAM_PAGES:
            self.uc.mem_write(base, b"\0" * size)
        for f in self.on_reset:
            f(self, reason)
        self.cpu_reset()

    def run_until(self, ms: int) -> None:
        """Run until the board has consumed its SysTick ms up to `ms` and is idle."""
        if not self.powered:
            self.ms = max(self.ms, ms)   # time passes; nothing runs, no watchdog counts
            return
        if self.ms > ms:
            return                       # stalled by a flash operation past this ms
        self.grant_until = ms
        st = self._systick
        while True:
            self._idle = False
            self._stop_reason = None
            if st is not None:
                st.idle, st.left, st.csr = 0, self.grant_until - self.ms, self.scs.csr
            if self._replay is not None and self._replay[0] != self.pc:
                self._replay = None  # resumed elsewhere (a reset): nothing is replayed
            try:
                if self.exact_budget:
                    self._emu_start(max(1, (self.grant_until - self.ms + 1)) * 1000 * CYCLES_PER_US)
                else:
                    _WATCH.arm(self)
                    try:
                        self._emu_start(0)
                    finally:
                        _WATCH.disarm()
            except UcError as e:
                pc = self._read_pc()
                if (e.errno == UC_ERR_FETCH_PROT and self._stop_reason is None and not self._ram_exec
                        and SRAM_BASE <= pc < SRAM_BASE + SRAM_SIZE):
                    # code in RAM (the chip runs it): SRAM executable from now on, at the cost
                    # of the slow stores there (__init__), and the run goes on from that fetch
                    self._ram_exec = True
                    self.uc.mem_protect(SRAM_BASE, SRAM_SIZE, 7)
                    self._stop_reason = "ram code"
                elif self._stop_reason is None:
                    self._stop_reason = f"fault: {e} at pc 0x{pc:08x}"
            self.pc = self._read_pc()
            if st is not None and st.idle:
                self._idle = True
            if self._replay is not None and self._replay[0] is None:
                self._replay = (self.pc, *self._replay[1:])   # the store it resumes with
            if self._undo:
                self._settle()
            if self._dirty:
                self._drop_dirty_code()
            reason = self._stop_reason
            if self._idle and reason is None:
                return
            if reason == "power off":
                self.ms = max(self.ms, ms)
                return
            if reason == "stall":
                return
            if reason == "ram code":
                continue
            if reason in ("IWDG", "SYSRESETREQ"):
                self.system_reset(reason)
                continue
            if reason == "stuck":
                reason = None
            if reason is not None and not reason.startswith("fault"):
                raise BoardError(f"{self.name}: {reason}")
            # A fault (on silicon: the HardFault handler's loop), or the cycle budget of the
            # granted time used up without an idle SysTick read (a stuck loop): the time
            # passes without the firmware, and the watchdog counts it.
            if not self.hang_until(self.grant_until, reason or "no SysTick read for the granted time"):
                return

    def _emu_start(self, count: int) -> None:
        """uc.emu_start(self.pc | 1, STOP_ADDR, count=count), without the binding's layer
        (the same steps: a hook's exception is raised after the run)."""
        uc = self.uc
        uc._hook_exception = None
        status = uclib.uc_emu_start(uc._uch, self.pc | 1, STOP_ADDR, 0, count)
        if status != 0:
            raise UcError(status)
        if uc._hook_exception is not None:
            raise uc._hook_exception

    def _read_pc(self) -> int:
        """uc.reg_read(UC_ARM_REG_PC) without the binding's layers (once per run)."""
        status = uclib.uc_reg_read(self.uc._uch, UC_ARM_REG_PC, self._pc_ref)
        if status != 0:
            raise UcError(status)
        return self._pc_reg.value

    last_hang: Optional[str] = None

    def hang_until(self, ms: int, why: str) -> bool:
        """The CPU does not reach its loop: ms pass without SysTick reads (watchdog counts).
        True if the watchdog reset the board meanwhile (it then runs again from reset)."""
        self.last_hang = why
        while self.ms < ms:
            self.ms += 1
            for f in self.on_ms:
                f(self)
            if self.iwdg.elapse(1000):
                self.system_reset("IWDG")
                return True
        return False

    def can_stats_total(self) -> dict:
        """The CAN cell's counters summed over every reset (a reset clears the cell's own)."""
        tot = dict(self.can.stats)
        for life in self.can_stats_lives:
            for k, v in life.items():
                tot[k] = tot.get(k, 0) + v
        return tot

    # -- what the harness reads -----------------------------------------------------------------
    def read_word(self, addr: int) -> int:
        return int.from_bytes(self.uc.mem_read(addr, 4), "little")

    def pwm_pulses_us(self) -> list[int]:
        """Pulse width of TIM4 CH1..CH3 (PB6, PB7, PB8) in us, 0 = no pulses: the timer
        (RM0008 15.3.9 PWM mode) must run, the channel be enabled in PWM mode 1 and its pin
        be an alternate-function output, with TIM4 and GPIOB clocked."""
        raw = ctypes.string_at(self._tim4, 0x40)
        rcc, gpio = self.rcc, self.gpio["B"]
        key = (raw, rcc.cfgr, rcc.cr, rcc.regs[0x18], rcc.regs[0x1C], gpio.crl, gpio.crh)
        if key != self._pwm_key:    # read after every tick: computed when something changed
            self._pwm_key, self._pwm = key, self._pwm_pulses(raw)
        return list(self._pwm)

    def _pwm_pulses(self, raw: bytes) -> list[int]:
        w = lambda o: int.from_bytes(raw[o:o + 4], "little")  # noqa: E731
        cr1, ccmr1, ccmr2, ccer, psc, arr = w(0x00), w(0x18), w(0x1C), w(0x20), w(0x28), w(0x2C)
        if not (cr1 & 1) or not self.rcc.apb1_enabled(2) or not self.rcc.apb2_enabled(3):
            return [0, 0, 0]
        tim_clk = self.rcc.pclk1_hz() * (1 if ((self.rcc.cfgr >> 8) & 7) < 4 else 2)  # x2 if APB1 divided
        tick_us = (psc + 1) * 1e6 / tim_clk
        gpio = self.gpio["B"]
        out = []
        for ch, pin in ((0, 6), (1, 7), (2, 8)):
            mode = ((ccmr1 if ch < 2 else ccmr2) >> (8 * (ch % 2) + 4)) & 7
            enabled = (ccer >> (4 * ch)) & 1
            pin_af = gpio.mode(pin) & 3 and gpio.mode(pin) >> 2 in (2, 3)
            ccr = min(w(0x34 + 4 * ch), arr + 1)
            out.append(int(round(ccr * tick_us)) if enabled and mode == 6 and pin_af else 0)
        return out

    def pwm_period_us(self) -> float:
        raw = ctypes.string_at(self._tim4, 0x30)
        psc, arr = int.from_bytes(raw[0x28:0x2C], "little"), int.from_bytes(raw[0x2C:0x30], "little")
        tim_clk = self.rcc.pclk1_hz() * (1 if ((self.rcc.cfgr >> 8) & 7) < 4 else 2)
        return (psc + 1) * (arr + 1) * 1e6 / tim_clk

    def led_on(self) -> bool:
        """PC13, active low (Blue Pill)."""
        g = self.gpio["C"]
        return g.is_output(13) and not (g.odr >> 13) & 1
