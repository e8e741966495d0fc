"""Six host legs (the C bootloader of firmware/boot, through bootlib.HostLeg) on a python-can
virtual bus: the test bench of walknet-flash without hardware (tests/flash, tools/bench_flash.py).

Each leg has its own flash file (the 128 KB map of flash_map.h) made before it powers on:
erased, with the leg's config page at WN_CONFIG_BASE packed by tools/leg_config.py's pack_page
(the same bytes `make leg-config` writes for the board) and an initial application image sealed
VALID at WN_APP_BASE (as `make flash` leaves a board). One thread pumps the bus: every
millisecond it hands each frame seen on the virtual channel to every leg (a CAN bus delivers
every frame to every node; each leg filters for itself), runs the legs until the current time
and sends what they answer. The legs' time is the wall clock in ms since the rig started, so
ISO-TP and UDS timeouts on both sides mean what they say. Every frame is recorded (time, who
sent it, the sending leg's flash operation count) for the benchmark and the docs' example.

    with HostRig(tmp_path, image=img_bytes) as rig:      # channel defaults to a fresh name
        cli.main(["write", f, "--legs", "all", "--interface", "virtual", "--channel", rig.channel])
        rig.app_region("L1"), rig.config_page("L1"), rig.cut_power_after("L2", 100), ...
"""
from __future__ import annotations

import importlib.util
import itertools
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import can

from .. import kernelbus, protocol
from ..paths import ROOT
from .contract import constants
from .image import seal, synthetic

CAL_DEFAULT = ROOT / "firmware" / "port" / "stm32f103" / "calibration.toml"
BOOT_VERSION = 0x010000  # the version in the host legs' bootloader header
_channels = itertools.count()


def _leg_config():
    spec = importlib.util.spec_from_file_location("walknet_leg_config", ROOT / "tools" / "leg_config.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def config_page(leg: str, cal_path: Path = CAL_DEFAULT) -> bytes:
    """The leg's 1 KB config page as tools/leg_config.py packs it."""
    lc = _leg_config()
    page, _ = lc.pack_page(lc.load_calibration(cal_path), leg)
    return page


def make_flash_file(path: Path, config: Optional[bytes], image: Optional[bytes],
                    boot: Optional[bytes] = None) -> None:
    """An erased 128 KB flash file with the bootloader's header (its version is DID 0xF180),
    the config page and the application image at their addresses (flash_map.h)."""
    c = constants()
    buf = bytearray(b"\xff" * c.WN_FLASH_SIZE)
    if boot is not None:
        buf[c.WN_BOOT_BASE - c.WN_FLASH_BASE:len(boot)] = boot
    if config is not None:
        o = c.WN_CONFIG_BASE - c.WN_FLASH_BASE
        buf[o:o + len(config)] = config
    if image is not None:
        o = c.WN_APP_BASE - c.WN_FLASH_BASE
        buf[o:o + len(image)] = image
    Path(path).write_bytes(bytes(buf))


def default_leg_factory():
    """bootlib.HostLeg (engineer A's cffi loader of libwnboot) as the rig uses it."""
    from . import bootlib
    return bootlib.HostLeg


@dataclass
class Rec:
    """One frame on the bus: wall time (s since the rig started), leg time (ms), sender
    ('tester' or a leg name), id, data, the sending leg's flash operation count (or None)."""
    t: float
    ms: int
    sender: str
    can_id: int
    data: bytes
    flash_ops: Optional[int]


class HostRig:
    def __init__(self, workdir, image: Optional[bytes] = None, legs=protocol.LEGS, channel: Optional[str] = None,
                 hw_id: Optional[int] = None, leg_factory: Optional[Callable] = None, unconfigured: int = 0,
                 cal_path: Path = CAL_DEFAULT, record: bool = True, boot_version: int = BOOT_VERSION,
                 boot_image: Optional[bytes] = None, interface: str = "virtual"):
        c = constants()
        self.c = c
        self.hw_id = c.WN_HW_ID_HOST_MODEL if hw_id is None else hw_id
        self.initial = image if image is not None else synthetic(2048, 0x010000, self.hw_id, seed=7,
                                                                 state=c.WN_IMAGE_STATE_VALID)
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.channel = channel or f"walknet-flash-rig-{next(_channels)}-{id(self):x}"
        self.interface = interface  # any python-can interface: "virtual" here, "socketcan" in the VM
        self.names = list(legs) + [f"new{i}" for i in range(unconfigured)]
        self.factory = leg_factory or default_leg_factory()
        self.paths = {n: self.workdir / f"flash-{n}.bin" for n in self.names}
        self.configs = {n: (config_page(n, cal_path) if n in protocol.LEGS else None) for n in self.names}
        # The host bootloader is C code, not an image: its region holds the board's bootloader
        # image if given (walknet-boot.bin), else only a sealed header, so that it reports a
        # version as the board's does.
        boot = boot_image if boot_image is not None else \
            seal(b"", boot_version, self.hw_id, state=c.WN_IMAGE_STATE_VALID, boot=True)
        for n in self.names:
            make_flash_file(self.paths[n], self.configs[n], self.initial, boot)
        self.legs = {}
        for i, n in enumerate(self.names):
            uid = bytes([0x57, 0x4E, i]) + bytes(9)
            self.legs[n] = self.factory(str(self.paths[n]), self.hw_id, uid)
        self.lock = threading.RLock()
        self.record = record
        self.frames: list[Rec] = []
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.bus: Optional[can.BusABC] = None
        self.error: Optional[BaseException] = None
        # drop_tx(leg, can_id, data) -> True: that frame of a leg is lost on the wire (tests)
        self.drop_tx: Optional[Callable[[str, int, bytes], bool]] = None

    # time and the pump
    def now_ms(self) -> int:
        return int((time.monotonic() - self.t0) * 1000)

    def start(self) -> "HostRig":
        self.bus = kernelbus.without_own_echo(
            can.Bus(interface=self.interface, channel=self.channel, receive_own_messages=False), self.interface)
        self.t0 = time.monotonic()
        with self.lock:
            for leg in self.legs.values():
                leg.power_on(0)
        self._thread = threading.Thread(target=self._pump, name="hostrig", daemon=True)
        self._thread.start()
        return self

    def _pump(self) -> None:
        try:
            self._pump_loop()
        except BaseException as e:  # a leg or the bus failed: stop() raises it in the test
            self.error = e

    def _pump_loop(self) -> None:
        while not self._stop.is_set():
            now = self.now_ms()
            with self.lock:
                while True:
                    m = self.bus.recv(0)
                    if m is None:
                        break
                    data = bytes(m.data)
                    if self.record:
                        self.frames.append(Rec(time.monotonic() - self.t0, now, "tester", m.arbitration_id, data, None))
                    for leg in self.legs.values():
                        leg.rx(m.arbitration_id, data, now)
                for name, leg in self.legs.items():
                    for can_id, data in leg.poll(now):
                        if self.drop_tx is not None and self.drop_tx(name, can_id, bytes(data)):
                            continue
                        if self.record:
                            self.frames.append(Rec(time.monotonic() - self.t0, now, name, can_id, bytes(data),
                                                   leg.flash_ops()))
                        self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
                        for other_name, other in self.legs.items():
                            if other_name != name:
                                other.rx(can_id, data, now)
            time.sleep(0.0005)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self.bus is not None:
            self.bus.shutdown()
            self.bus = None
        with self.lock:
            for leg in self.legs.values():
                leg.close()
        if self.error is not None:
            raise RuntimeError(f"the rig's pump thread failed: {self.error!r}") from self.error

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # what tests do to legs
    def cut_power_after(self, name: str, ops: int) -> None:
        with self.lock:
            self.legs[name].cut_power_after(ops)

    def power_on(self, name: str) -> None:
        with self.lock:
            self.legs[name].cut_power_after(-1)
            self.legs[name].power_on(self.now_ms())

    def mode(self, name: str) -> str:
        """'dead', 'bootloader' or 'application' (enum wn_boot_host_mode of boot_host.h)."""
        with self.lock:
            m = self.legs[name].mode()
        if isinstance(m, int):
            m = {self.c.WN_BOOT_HOST_DEAD: "dead", self.c.WN_BOOT_HOST_BOOTLOADER: "bootloader",
                 self.c.WN_BOOT_HOST_APPLICATION: "application"}[m]
        return m

    def flash_ops(self, name: str) -> int:
        with self.lock:
            return self.legs[name].flash_ops()

    def read(self, name: str, addr: int, n: int) -> bytes:
        """Flash content: the flash file, which the host flash model writes through on every
        operation (flash_file.h)."""
        with self.lock:
            with open(self.paths[name], "rb") as f:
                f.seek(addr - self.c.WN_FLASH_BASE)
                return f.read(n)

    def app_region(self, name: str, n: Optional[int] = None) -> bytes:
        return self.read(name, self.c.WN_APP_BASE, self.c.WN_APP_SIZE if n is None else n)

    def config_page(self, name: str) -> bytes:
        return self.read(name, self.c.WN_CONFIG_BASE, self.c.WN_CONFIG_SIZE)

    def wait_until(self, cond: Callable[[], bool], timeout: float = 2.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            time.sleep(0.005)
        return cond()
