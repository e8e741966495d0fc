"""Six emulated leg boards on the simulated bus: the second firmware backend.

Each board's flash holds what `make flash LEG=<leg>` writes (flash_images): the CAN
bootloader walknet-boot.hex, the sealed application walknet-leg-probe.hex and the config
page (a build from before the bootloader: walknet-leg.elf with its boot stub); or, with
flash= / FLASH_DUMPS, the whole flash of a board as read back (after an update over the bus).

BoardNetwork has the interface of bus.LegNetwork (tick_q16, nodes[leg].out as
wn_host_out_t words, nodes[leg].node.counters(), sniffer, close), so simulation.py drives
it as it drives the host library. One control tick at sim time t (ms):
  1. each board's inputs are set from the plant at t: ADC1 IN0..IN2 = the counts its
     potentiometers give (config page calibration, inverted), PB12 low while the foot
     touches; they are held for the tick (the plant is sampled at the control rate);
  2. the boards run ms by ms, t+1 .. t+10 of their own SysTick clock, the wire runs between
     the ms (canwire.py): frames arbitrate, reach the other cells' filters and FIFOs;
     in the last ms each board runs its control tick (D1's main.c: the tick is every 10th
     ms, so a board's clock is the sim clock + 10 ms);
  3. the body node's BODY_COMMAND (python-can, bus.BodyNode) enters the arbitration of
     that last ms; every completed frame goes to the python-can channel, stamped with the
     sim time of the tick that sent it, where the Sniffer writes can.log;
  4. the output record: joint targets = the angle each servo turns to for its TIM4 pulse
     (no pulses = the servo is limp: the harness holds the measured angle); swing, contact,
     foot x/z and PEP from the LEG_STATE frame the board loaded into a mailbox in that tick
     (what it tells the bus); AEP is not on the bus: 0.

An asynchronous run (simulation.Run._run_async_board, docs/boards.md) drives the same boards
on clocks of their own instead of tick_q16: after start_async() each board's ms runs when
the loop says (board.run_until(m)), the wire runs to any bit time (Wire.run_to) first, the
body node's frames go straight into the wire's outside queue, and every frame reaches
can.log stamped with its end-of-frame time in microseconds.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Optional, Sequence

import can

from .. import paths
from ..bus import BodyNode, Sniffer, open_bus
from ..firmware import LEGS, Firmware
from .bxcan import Frame
from .canwire import US_PER_BIT, Wire
from .config_page import ConfigPage
from .stm32 import FLASH_BASE, Board, load_elf_segments

BOARD_DIR_NAME = "stm32f103"
CONFIG_ADDR = 0x0801FC00
SWITCH_PORT, SWITCH_PIN = "B", 12
LEG_STATE_FN = 0x2


def board_uid(leg: str) -> bytes:
    """The 96-bit unique id (RM0008 30.2) each emulated leg's chip has."""
    return bytes([0x57, 0x4E, LEGS.index(leg)]) + bytes(9)


def board_dir() -> Path:
    return paths.BUILD / BOARD_DIR_NAME


FLASH_DUMPS: Optional[dict] = None
"""{leg: 128 KB of flash} to boot instead of the build's files, for a BoardNetwork made without
`flash=` (the simulator makes its own): a test that updated boards over the bus
(tests/board/test_flash_board.py) walks them with run_scenario this way."""


def image_files(leg: str, build_dir: Optional[Path] = None) -> tuple[Path, Path]:
    d = Path(build_dir or board_dir())
    elf, cfg = d / "walknet-leg.elf", d / f"config-{leg}.bin"
    for p in (elf, cfg):
        if not p.exists():
            raise FileNotFoundError(f"{p} missing: run `make BUILD={paths.BUILD} board leg-config`")
    return elf, cfg


def load_ihex(path: Path) -> list[tuple[int, bytes]]:
    """The data records of an Intel HEX file at their addresses (types 00, 01, 02, 04, 05),
    each record's checksum checked: what a probe programs from it."""
    pieces, base = [], 0
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        if not line.startswith(":"):
            raise ValueError(f"{path}:{n}: not an Intel HEX record")
        rec = bytes.fromhex(line[1:])
        if len(rec) < 5 or len(rec) != rec[0] + 5 or sum(rec) & 0xFF:
            raise ValueError(f"{path}:{n}: bad length or checksum")
        addr, kind, data = int.from_bytes(rec[1:3], "big"), rec[3], rec[4:4 + rec[0]]
        if kind == 0:
            pieces.append((base + addr, bytes(data)))
        elif kind == 1:
            break
        elif kind == 2:
            base = int.from_bytes(data, "big") << 4
        elif kind == 4:
            base = int.from_bytes(data, "big") << 16
        elif kind not in (3, 5):
            raise ValueError(f"{path}:{n}: record type {kind}")
    return pieces


def flash_images(leg: str, build_dir: Optional[Path] = None) -> tuple[list[tuple[int, bytes]], bytes]:
    """What `make flash LEG=<leg>` writes (mk/board.mk): walknet-boot.hex at 0x08000000, the
    sealed application walknet-leg-probe.hex (state VALID) from 0x08002000 and the config
    page. A build without the bootloader (before issue 8) gives walknet-leg.elf with its boot
    stub instead. Returns (flash pieces without the config page, the config page)."""
    elf, cfg = image_files(leg, build_dir)
    d = elf.parent
    boot, app = d / "walknet-boot.hex", d / "walknet-leg-probe.hex"
    if boot.exists() and app.exists():
        return load_ihex(boot) + load_ihex(app), cfg.read_bytes()
    return load_elf_segments(elf), cfg.read_bytes()


class BoardLeg:
    """One emulated board with its config page, as the harness sees it."""

    def __init__(self, leg: str, fw: Firmware, wire: Wire, build_dir: Optional[Path] = None,
                 image: Optional[list] = None, config: Optional[bytes] = None, flash: Optional[bytes] = None):
        """image + config: flash pieces and a config page; flash: a whole 128 KB flash (as read
        back from a board); neither: what `make flash` writes from build_dir (flash_images)."""
        if flash is not None:
            segs, page = [(FLASH_BASE, bytes(flash))], bytes(flash[CONFIG_ADDR - FLASH_BASE:][:0x400])
        elif image is None or config is None:
            segs, page = flash_images(leg, build_dir)
        else:
            segs, page = image, config
        self.leg, self.name = leg, leg
        self.fw = fw
        self.page = ConfigPage(page)
        self.board = Board([*segs, (CONFIG_ADDR, page)], uid=board_uid(leg), name=leg)
        wire.attach(leg, self.board.can)
        self.out_fields = fw.out_fields
        self.out = [0] * fw.out_words
        self.bus = None  # on the wire (canwire.py), not on a python-can Bus of its own
        self._of = fw.out_fields
        self._own_leg_state = 0x20 | (LEGS.index(leg) + 1)
        self._last_leg_state: Optional[bytes] = None
        self._q16 = [0, 0, 0]
        self._ffi, self._lib = fw.ffi, fw.lib
        self._state = fw.ffi.new("wn_leg_state_t *")
        self._alive = fw.ffi.new("uint8_t *")
        self.board.run_until(0)  # boot: up to the first SysTick wait

    # -- inputs, outputs --------------------------------------------------------------------------
    def set_inputs(self, q16: Sequence[int], contact: bool) -> None:
        self._q16 = list(q16)
        for j in range(3):
            self.board.adc.counts[j] = self.page.counts_of(j, q16[j] / 65536.0)
        self.board.gpio[SWITCH_PORT].drive(SWITCH_PIN, 0 if contact else None)

    def capture_tx(self) -> None:
        """The LEG_STATE this tick loaded into a mailbox (before it reaches the bus)."""
        cell = self.board.can
        for mb in range(3):
            if cell.tx_pending[mb]:
                self.on_frame(cell.mailbox_frame(mb))

    def on_frame(self, f: Frame) -> None:
        if f.can_id == self._own_leg_state and len(f.data) == 8:
            self._last_leg_state = f.data

    def set_switch(self, contact: bool) -> None:
        """The foot switch alone (the board samples it every ms; drive() is a no-op unchanged)."""
        self.board.gpio[SWITCH_PORT].drive(SWITCH_PIN, 0 if contact else None)

    def make_out(self) -> None:
        o, of = self.out, self._of
        pulses = self.board.pwm_pulses_us()
        tsl = of["joint_target"]
        for j in range(3):
            q = self.page.angle_of_pulse(j, pulses[j]) if pulses[j] else self._q16[j] / 65536.0
            o[tsl.start + j] = int(round(q * 65536.0))
        if self._last_leg_state is not None:
            if self._lib.wn_can_unpack_leg_state(self._last_leg_state, self._state, self._alive) == 0:
                s = self._state
                o[of["swing"].start] = int(s.swing)
                o[of["ground_contact"].start] = int(s.ground_contact)
                o[of["foot_x"].start] = int(s.foot_x)
                o[of["foot_z"].start] = int(s.foot_z)
                o[of["pep_x"].start] = int(s.pep_x)

    def reset(self, now_ms: int) -> None:
        """The board's MCU restarts (the reset pin; firmware.LegNode.reset's counterpart): the
        CPU from its reset vector, the peripherals reset, RAM kept; it boots at its next ms."""
        self.board.system_reset("pin")

    # -- what the board reports (counters of the summary) ----------------------------------------
    @property
    def node(self):
        return self

    def counters(self) -> dict:
        c = dict(self.board.can.stats)
        c.update(resets=self.board.resets, tec=self.board.can.tec, rec=self.board.can.rec,
                 iwdg_kicks=self.board.iwdg.kicks)
        return c


class _OutsideSender:
    """The body node's bus in an asynchronous run: its frames queue at the wire's outside
    sender, which arbitrates like any node (python-can Bus.send's signature)."""

    def __init__(self, outside):
        self.outside = outside

    def send(self, msg, timeout=None) -> None:
        self.outside.queue.append(Frame(msg.arbitration_id, bytes(msg.data[:msg.dlc]), msg.is_extended_id,
                                        msg.is_remote_frame))

    def shutdown(self) -> None:
        pass


class BoardNetwork:
    """Six emulated boards, the body node and a sniffer (the interface of bus.LegNetwork)."""

    def __init__(self, fw: Optional[Firmware] = None, interface: str = "walknet-sim",
                 channel: str = "walknet", log_path: Optional[Path] = None, legs: Iterable[str] = LEGS,
                 log_channel: Optional[str] = None, keep_frames: bool = True,
                 build_dir: Optional[Path] = None, flash: Optional[dict] = None, **bus_kwargs):
        self.fw = fw or Firmware()
        self.wire = Wire(on_frame=self._on_wire_frame)
        self.sniffer = Sniffer(interface, channel, log_path, log_channel, keep=keep_frames, **bus_kwargs)
        self.gateway = open_bus(interface, channel, **bus_kwargs)   # the wire's face on python-can
        self.body = BodyNode(open_bus(interface, channel, **bus_kwargs))
        self.outside = self.wire.external("python-can")
        flash = flash if flash is not None else FLASH_DUMPS
        self.nodes = {leg: BoardLeg(leg, self.fw, self.wire, build_dir, flash=(flash or {}).get(leg)) for leg in legs}
        self._in_order = [self.nodes[leg] for leg in LEGS if leg in self.nodes]
        self.ms = 0            # board clock: sim time + 10 ms (module docstring)
        self.silenced: set[str] = set()
        self.async_mode = False

    def start_async(self) -> None:
        """From now on the loop runs each board's ms and the wire in global time
        (simulation.Run._run_async_board): the body node sends into the wire's outside queue
        (its frames reach can.log when the wire has carried them), and every frame is logged
        with its end-of-frame time."""
        self.async_mode = True
        self.body.bus.shutdown()
        self.body.bus = _OutsideSender(self.outside)

    def wire_to(self, t_us: int) -> None:
        """An asynchronous run: the wire up to global time t_us (its bit time, rounded down)."""
        self.wire.run_to(t_us // US_PER_BIT)

    def _on_wire_frame(self, f: Frame, sender: str, t0_bits: int) -> None:
        if self.async_mode:  # every frame at its end of frame, the body's too
            for nb in self._in_order:
                if nb.name == sender:
                    nb.on_frame(f)
            self.gateway.send(can.Message(arbitration_id=f.can_id, data=f.data, is_extended_id=f.extended,
                                          is_remote_frame=f.rtr,
                                          timestamp=self.wire.last_end * US_PER_BIT / 1_000_000))
            return
        start_ms = t0_bits // 500
        stamp_ms = max(0, (start_ms - 10) // 10 * 10)   # the sim tick that sent it
        for nb in self._in_order:
            if nb.name == sender:
                nb.on_frame(f)
        if sender != "python-can":
            msg = can.Message(arbitration_id=f.can_id, data=f.data, is_extended_id=f.extended,
                              is_remote_frame=f.rtr, timestamp=stamp_ms / 1000.0)
            self.gateway.send(msg)  # the body's own frames reach the sniffer as it sends them

    def _take_outside(self) -> None:
        drain = getattr(self.gateway, "drain", None)
        msgs = drain() if drain else list(iter(lambda: self.gateway.recv(0), None))
        for m in msgs:
            self.outside.queue.append(Frame(m.arbitration_id, bytes(m.data[:m.dlc]), m.is_extended_id,
                                            m.is_remote_frame))

    def tick_q16(self, now_ms: int, q16: Sequence[Sequence[int]], contact: Sequence[bool],
                 walk: bool = True, speed: float = 0.0) -> None:
        for nb, q, c in zip(self._in_order, q16, contact):
            nb.set_inputs(q, bool(c))
        last = now_ms + 10
        for m in range(self.ms + 1, last + 1):
            for nb in self._in_order:
                nb.board.run_until(m)
            if m == last:
                for nb in self._in_order:
                    nb.capture_tx()
                self.body.maybe_send_command(now_ms, walk, speed)
                self._take_outside()
            self.wire.window(m)
        self.ms = last
        for nb in self._in_order:
            nb.make_out()
        self.sniffer.poll(None)

    def flush(self) -> None:
        """The end of a run: the wire finishes the frames the last tick sent (the boards are
        not run any more), so that can.log holds every tick's frames as a host run's does.
        An asynchronous run ends where its time ends (the loop ran the wire up to there)."""
        if self.async_mode:
            self.sniffer.poll(None)
            return
        for m in range(self.ms + 1, self.ms + 11):
            self.wire.window(m)
        self.ms += 10
        self.sniffer.poll(None)

    def close(self) -> None:
        if getattr(self, "_closed", False):
            return
        self._closed = True
        self.flush()
        self.gateway.shutdown()
        self.body.bus.shutdown()
        self.sniffer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
