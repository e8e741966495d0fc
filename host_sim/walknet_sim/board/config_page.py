"""The config page (firmware/port/stm32f103/board_config.h) and the plant side of the
board's calibration.

The layout is read through cffi from the header itself (preprocessed with
WN_BOARD_CONFIG_CFFI), never copied. The plant side is the inverse of the calibration
the firmware applies (calib.c): a joint angle becomes the ADC counts a potentiometer of
that calibration gives (a quantiser: round to the nearest count, clipped to 12 bits), and
a servo pulse width becomes the angle that servo turns to.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from cffi import FFI

from .. import cheaders, paths

PORT_DIR = paths.ROOT / "firmware" / "port" / "stm32f103"
Q16, Q28 = 65536.0, float(1 << 28)


@lru_cache(maxsize=1)
def board_ffi() -> tuple[FFI, object]:
    """cffi of board_config.h + calib.h; lib = the host library (which D1's mk/board.mk
    builds with calib.c), for the host run with the board's quantisation."""
    out = cheaders.preprocess(("board_config.h", "calib.h"), (paths.FIRMWARE_INCLUDE, PORT_DIR),
                              ("WN_BOARD_CONFIG_CFFI",))
    ffi = FFI()
    ffi.cdef("\n".join(ln for ln in out.splitlines() if ln.strip() and not ln.lstrip().startswith("#")))
    lib = ffi.dlopen(str(paths.HOST_LIB)) if Path(paths.HOST_LIB).exists() else None
    return ffi, lib


class ConfigPage:
    """One config page's bytes, checked and decoded."""

    def __init__(self, page: bytes):
        ffi, lib = board_ffi()
        self.raw = bytes(page)
        n = ffi.sizeof("wn_board_config_t")
        if len(self.raw) < n:
            raise ValueError(f"config page of {len(self.raw)} bytes, the layout needs {n}")
        self.cfg = ffi.new("wn_board_config_t *")
        ffi.memmove(self.cfg, self.raw[:n], n)
        self.status = int(lib.wn_board_config_check(self.raw, len(self.raw), ffi.NULL)) if lib else None
        self.leg = int(self.cfg.leg)
        self.joints = [self.cfg.joint[j] for j in range(3)]

    @classmethod
    def from_file(cls, path: Path) -> "ConfigPage":
        return cls(Path(path).read_bytes())

    # -- the plant side ------------------------------------------------------------------------
    def counts_of(self, j: int, q_rad: float) -> int:
        """The ADC counts the joint's potentiometer gives at angle q (12 bits)."""
        c = self.joints[j]
        rpc = c.adc_rad_per_count / Q28
        counts = c.adc_centre_counts + (q_rad - c.adc_centre_rad / Q16) / rpc
        return max(0, min(4095, int(round(counts))))

    def angle_of_pulse(self, j: int, us: int) -> float:
        """The angle a servo of this calibration turns to for a pulse of us microseconds."""
        c = self.joints[j]
        return c.pulse_centre_rad / Q16 + c.direction * (us - c.pulse_centre_us) / (c.pulse_us_per_rad / Q16)

    # -- the firmware side, compiled for the host (calib.c in the host library) ---------------
    def firmware_sensors(self, counts: list[int], contact: int) -> tuple[int, list[int]]:
        """wn_calib_sensors: (invalid-joint bits, Q16 joint angles)."""
        ffi, lib = board_ffi()
        s = ffi.new("wn_sensors_t *")
        c = ffi.new("uint16_t[3]", counts)
        bad = lib.wn_calib_sensors(self.cfg, c, contact, s)
        return int(bad), [int(s.joint_angle[j]) for j in range(3)]

    def firmware_pulses(self, q16: list[int]) -> list[int]:
        ffi, lib = board_ffi()
        q = ffi.new("wn_q16_t[3]", q16)
        p = ffi.new("uint16_t[3]")
        lib.wn_calib_pulses(self.cfg, q, p)
        return [int(p[j]) for j in range(3)]
