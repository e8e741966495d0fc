"""cffi binding of the host build of the firmware (build/host/libwalknet.so).

ABI mode: the cdefs are the real public headers (firmware/include/walknet/*.h and
firmware/port/host/host_api.h) run through the C preprocessor, with empty stand-ins for
the libc headers so that only our declarations remain; cffi knows the stdint types. No
struct is written twice by hand, and on load the binding compares cffi's layout of every
public struct with the sizes the compiler reports from inside the library
(wn_host_sizeof), so a drift fails loudly.

    fw = Firmware()                      # loads the library of paths.BUILD
    cfg = fw.config(leg)                 # wn_config_default as nested dict, SI floats
    node = fw.node("L1")                 # one independent wn_node_t (six per process is fine)
    node.receive(can_id, data, now_ms)   # one frame in
    q = node.step(now_ms, joints_rad, ground_contact)   # one tick; joint targets (rad)
    for can_id, data in node.pop_tx(): ...             # the frames this tick produced

Units on the Python side are SI floats (m, rad, m/s) and integer ms; Q16 conversions
happen here and only here.
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

from cffi import FFI

from . import cheaders, paths

LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")
Q16 = 65536.0
HEADERS = ("walknet/fixed.h", "walknet/types.h", "walknet/config.h", "walknet/filters.h",
           "walknet/state_net.h", "walknet/kinematics.h", "walknet/coordination.h",
           "walknet/leg_movement.h", "walknet/agent.h", "walknet/port.h", "walknet/node.h",
           "host_api.h")
HOST_PORT_INCLUDE = paths.ROOT / "firmware" / "port" / "host"
CDEF_CACHE = paths.BUILD / "host" / "walknet_cdef.h"
LAYOUT_CHECKED = ("wn_node_t", "wn_config_t", "wn_agent_t", "wn_agent_output_t", "wn_sensors_t",
                  "wn_body_command_t", "wn_leg_state_t", "wn_neighbour_table_t", "wn_can_frame_t",
                  "wn_port_t", "wn_link_t", "wn_host_out_t")
DROP_REASONS = ("dlc", "unknown_id", "range", "alive", "own_id")
NODE_STATES = ("boot", "standby", "walking", "fault")


def to_q16(x: float) -> int:
    v = int(round(x * Q16))
    return max(-2**31, min(2**31 - 1, v))


def from_q16(q: int) -> float:
    return q / Q16


def make_cdef(cc: Optional[str] = None) -> str:
    """The declarations of the public headers, as the preprocessor sees them."""
    return cheaders.preprocess(HEADERS, (paths.FIRMWARE_INCLUDE, HOST_PORT_INCLUDE), cc=cc)


def _cdef_text() -> str:
    if not paths.IN_CHECKOUT:  # an installed wheel: the cdefs it was built with (cheaders)
        return make_cdef()
    newest = max(p.stat().st_mtime for p in [*paths.FIRMWARE_INCLUDE.glob("walknet/*.h"),
                                             HOST_PORT_INCLUDE / "host_api.h"])
    if CDEF_CACHE.exists() and CDEF_CACHE.stat().st_mtime >= newest:
        return CDEF_CACHE.read_text()
    return make_cdef()


FRAME_RECORD = struct.Struct("<IBBxx8s")
"""A frame as host_api.h packs it: id, flags, dlc, 2 bytes padding, 8 data bytes."""
TX_MAX = 8
OUT_STRUCT = "wn_host_out_t"
"""The output record of one tick (host_api.h): the one seam between the harness and any
firmware backend. Its field names and word offsets come from the header through cffi."""


def out_layout(ffi: FFI) -> dict[str, slice]:
    """Field name -> slice of words of wn_host_out_t, as the compiler laid it out. Every
    field is int32_t (or an array of them), so the record reads as one array of words."""
    layout = {}
    for name, f in ffi.typeof(OUT_STRUCT).fields:
        t = f.type
        n = t.length if t.kind == "array" else 1
        item = t.item if t.kind == "array" else t
        if item.cname != "int32_t" or f.offset % 4:
            raise RuntimeError(f"{OUT_STRUCT}.{name} is not int32_t words: the seam cannot be read as words")
        layout[name] = slice(f.offset // 4, f.offset // 4 + n)
    if ffi.sizeof(OUT_STRUCT) != 4 * max(s.stop for s in layout.values()):
        raise RuntimeError(f"{OUT_STRUCT} has padding: the seam cannot be read as words")
    return layout


def pack_frame(can_id: int, flags: int, data: bytes) -> bytes:
    return FRAME_RECORD.pack(can_id, flags, len(data), data)


@dataclass
class Frame:
    can_id: int
    data: bytes
    flags: int = 0  # 1 = extended, 2 = remote


class Firmware:
    """The host library, loaded once; makes nodes and reads the firmware config."""

    def __init__(self, lib_path: Optional[Path] = None):
        self.ffi = FFI()
        self.ffi.cdef(_cdef_text())
        path = Path(lib_path or os.environ.get("WALKNET_HOST_LIB") or paths.HOST_LIB)
        if not path.exists():
            raise FileNotFoundError(f"{path} missing: run `make host` (BUILD={paths.BUILD})" if paths.IN_CHECKOUT
                                    else f"{path} missing: this walknet-sim was installed without its library "
                                         f"(build it from a checkout: pip install ./host_sim)")
        self.lib = self.ffi.dlopen(str(path))
        self.check_layout()
        self.out_fields = out_layout(self.ffi)      # name -> slice of the output words
        self.out_words = self.ffi.sizeof(OUT_STRUCT) // 4

    def check_layout(self) -> None:
        for t in LAYOUT_CHECKED:
            c_size = self.lib.wn_host_sizeof(t.encode())
            py_size = self.ffi.sizeof(t)
            if c_size != py_size:
                raise RuntimeError(f"layout drift: sizeof({t}) is {c_size} in the library, {py_size} in cffi")
        for f in ("nb", "out", "tx", "drops"):
            if self.lib.wn_host_node_offset(f.encode()) != self.ffi.offsetof("wn_node_t", f):
                raise RuntimeError(f"layout drift: offsetof(wn_node_t, {f})")

    # -- configuration ------------------------------------------------------------------
    def config_struct(self, leg: int | str, preset: str = "defaults"):
        """wn_config_default(leg), or wn_config_paper(leg) for preset "paper"."""
        cfg = self.ffi.new("wn_config_t *")
        if preset == "paper":
            self.lib.wn_config_paper(cfg, leg_index(leg))
        elif preset == "defaults":
            self.lib.wn_config_default(cfg, leg_index(leg))
        else:
            raise ValueError(f"preset: defaults or paper, got {preset!r}")
        return cfg

    def config(self, leg: int | str, preset: str = "defaults") -> dict:
        """wn_config_default(leg) (or the preset's) as a nested dict: Q16 fields as floats."""
        return _to_py(self.ffi, self.config_struct(leg, preset)[0], self.ffi.typeof("wn_config_t"))

    def speed_range(self) -> tuple[float, float]:
        """The speed commands the firmware's defaults support (WN_SPEED_MIN/MAX), m/s."""
        lo, hi = self.ffi.new("int32_t *"), self.ffi.new("int32_t *")
        self.lib.wn_host_speed_range(lo, hi)
        return from_q16(lo[0]), from_q16(hi[0])

    def node(self, leg: int | str, now_ms: int = 0, cfg=None) -> "LegNode":
        return LegNode(self, leg, now_ms, cfg)


def leg_index(leg: int | str) -> int:
    return LEGS.index(leg) if isinstance(leg, str) else int(leg)


def _to_py(ffi, value, ctype):
    """A config value as Python: every int32_t (wn_q16_t) is a Q16 number -> float; other
    integers (uint8/uint16 counts and ms, enums) stay integers."""
    if ctype.kind == "struct":
        return {name: _to_py(ffi, getattr(value, name), f.type) for name, f in ctype.fields}
    if ctype.kind == "array":
        return [_to_py(ffi, value[i], ctype.item) for i in range(ctype.length)]
    if ctype.kind == "primitive" and ctype.cname == "int32_t":
        return from_q16(value)
    return int(value)


class LegNode:
    """One leg board: a wn_node_t of its own (node.h), driven through the direct API."""

    def __init__(self, fw: Firmware, leg: int | str, now_ms: int = 0, cfg=None):
        self.fw, self.ffi, self.lib = fw, fw.ffi, fw.lib
        self.leg = leg_index(leg)
        self.name = LEGS[self.leg]
        self.cfg = cfg if cfg is not None else fw.config_struct(self.leg)
        self.node = self.ffi.new("wn_node_t *")
        self._frame = self.ffi.new("wn_can_frame_t *")
        self._sensors = self.ffi.new("wn_sensors_t *")
        self._out = self.ffi.new(OUT_STRUCT + " *")
        self._out_words = self.ffi.cast("int32_t *", self._out)
        self.out_fields, self._n_out = fw.out_fields, fw.out_words  # the seam (host_api.h)
        self._tx = self.ffi.new("uint8_t[]", TX_MAX * FRAME_RECORD.size)
        if self.lib.wn_node_init(self.node, self.cfg, now_ms & 0xFFFFFFFF) != 0:
            raise ValueError(f"wn_node_init rejected leg {self.cfg.leg} (WN_NODE_ERR_LEG)")

    # -- frames -------------------------------------------------------------------------
    def receive(self, can_id: int, data: bytes, now_ms: int, flags: int = 0) -> int:
        """Feed one frame; returns 0 accepted, 1 filtered, 2 dropped (wn_rx_result_t)."""
        f = self._frame
        f.id = can_id
        f.flags = flags
        f.dlc = min(len(data), 8)
        for i in range(8):
            f.data[i] = data[i] if i < len(data) else 0
        return self.lib.wn_node_receive(self.node, now_ms & 0xFFFFFFFF, f)

    def receive_packed(self, buf: bytes, count: int, now_ms: int) -> int:
        """Feed count frames packed as FRAME_RECORD records in one call (the simulator's
        fast path); returns how many were accepted."""
        return self.lib.wn_host_receive_packed(self.node, now_ms & 0xFFFFFFFF, buf, count)

    def step_packed(self, now_ms: int, q0: int, q1: int, q2: int, gc: int) -> tuple[list[int], list[tuple[int, bytes]]]:
        """One tick with Q16 joint angles: returns the output words (wn_host_out_t of
        host_api.h in field order, Firmware.out_fields names them) and the frames to send
        as (id, data)."""
        n = self.lib.wn_host_step(self.node, now_ms & 0xFFFFFFFF, q0, q1, q2, gc, self._out,
                                  self._tx, TX_MAX)
        out = self.ffi.unpack(self._out_words, self._n_out)
        if not n:
            return out, []
        raw = self.ffi.buffer(self._tx, n * FRAME_RECORD.size)[:]
        frames = []
        for k in range(n):
            can_id, _flags, dlc, data = FRAME_RECORD.unpack_from(raw, k * FRAME_RECORD.size)
            frames.append((can_id, data[:dlc]))
        return out, frames

    def pop_tx(self) -> list[tuple[int, bytes]]:
        out = []
        while self.lib.wn_node_tx_pop(self.node, self._frame):
            f = self._frame
            out.append((f.id, bytes(f.data[0:f.dlc])))
        return out

    # -- the tick -----------------------------------------------------------------------
    def step(self, now_ms: int, joint_angles: Sequence[float], ground_contact: bool) -> list[float]:
        s = self._sensors
        for i in range(3):
            s.joint_angle[i] = to_q16(joint_angles[i])
        s.ground_contact = 1 if ground_contact else 0
        self.lib.wn_node_step(self.node, now_ms & 0xFFFFFFFF, s)
        return self.joint_targets()

    def request_estop(self, reason: int = 2) -> None:
        self.lib.wn_node_request_estop(self.node, reason)

    def reset(self, now_ms: int) -> None:
        """The board's MCU restarts: wn_node_init on the same struct and config, all state lost
        (faults.py's reset; a second backend provides the same)."""
        self.lib.wn_node_init(self.node, self.cfg, now_ms & 0xFFFFFFFF)

    # -- what the node knows ------------------------------------------------------------
    def joint_targets(self) -> list[float]:
        return [from_q16(self.node.out.joint_target[i]) for i in range(3)]

    def own_state(self) -> dict:
        return _leg_state(self.node.out.own)

    def neighbour(self, leg: int | str) -> dict:
        e = self.node.nb.leg[leg_index(leg)]
        d = _leg_state(e.state)
        d.update(valid=bool(e.valid), age_ms=int(e.age_ms))
        return d

    def valid_neighbours(self) -> set[str]:
        return {LEGS[i] for i in range(6) if i != self.leg and self.node.nb.leg[i].valid}

    def drops(self) -> dict:
        return {r: int(self.node.drops[i]) for i, r in enumerate(DROP_REASONS)}

    @property
    def state(self) -> str:
        return NODE_STATES[int(self.node.state)]

    @property
    def estop(self) -> bool:
        return bool(self.node.estop)

    @property
    def command(self) -> tuple[bool, float]:
        return bool(self.node.cmd.walk), from_q16(self.node.cmd.speed)

    def counters(self) -> dict:
        n = self.node
        return dict(self.drops(), filtered=int(n.filtered), rx_ok=int(n.rx_ok), clipped=int(n.clipped),
                    stale_events=int(n.stale_events), overruns=int(n.overruns), tx_errors=int(n.tx_errors))


def _leg_state(s) -> dict:
    return dict(swing=int(s.swing), ground_contact=int(s.ground_contact), foot_x=from_q16(s.foot_x),
                foot_z=from_q16(s.foot_z), pep_x=from_q16(s.pep_x), ms_since_touchdown=int(s.ms_since_touchdown),
                held_back=int(s.held_back))


def six_nodes(fw: Optional[Firmware] = None, now_ms: int = 0) -> list[LegNode]:
    fw = fw or Firmware()
    return [fw.node(leg, now_ms) for leg in LEGS]
