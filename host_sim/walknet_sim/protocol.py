"""The Walknet CAN protocol on the Python side: can_protocol/walknet.dbc loaded with cantools,
the id map, and the bus load of the protocol computed from the DBC.

Bus load model (classic CAN, 11-bit id, data frame of n bytes, Bosch CAN 2.0A):
  SOF 1 + id 11 + RTR 1 + IDE 1 + r0 1 + DLC 4 + data 8n + CRC 15 = 34 + 8n bits are
  subject to bit stuffing; CRC delimiter 1 + ACK 2 + EOF 7 + interframe space 3 = 13 are not.
  Worst-case stuffing adds floor((34 + 8n - 1) / 4) bits, so a frame costs at most
  47 + 8n + floor((33 + 8n) / 4) bits: 135 for 8 bytes, 55 + ... see frame_bits().
Cyclic messages count at their GenMsgCycleTime; event messages (EMERGENCY_STOP) are not in
the steady-state load.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Optional

import cantools

from .paths import DBC_PATH

LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")
NODE_ID = {leg: i + 1 for i, leg in enumerate(LEGS)} | {"BODY": 7}
FN_EMERGENCY_STOP, FN_BODY_COMMAND, FN_LEG_STATE, FN_DIAGNOSTICS, FN_HEARTBEAT = 0x0, 0x1, 0x2, 0x5, 0x7
NODE_STATES = ("boot", "standby", "walking", "fault")


def can_id(function: int, node: str | int) -> int:
    """id = function << 4 | node: the function decides arbitration whatever the node."""
    n = NODE_ID[node] if isinstance(node, str) else int(node)
    return function << 4 | n


def leg_state_id(leg: str) -> int:
    return can_id(FN_LEG_STATE, leg)


def node_of_id(frame_id: int) -> int:
    return frame_id & 0x0F


@functools.lru_cache(maxsize=4)
def _load(path: str) -> cantools.database.can.Database:
    return cantools.database.load_file(path, strict=True)


def load_dbc(path: Optional[Path] = None) -> cantools.database.can.Database:
    """The DBC (cached): every frame of the protocol."""
    return _load(str(path or DBC_PATH))


def decode(frame_id: int, data: bytes, db=None, choices: bool = False) -> tuple[str, dict]:
    """(message name, physical signals) of one frame; raises KeyError for an unknown id."""
    db = db or load_dbc()
    msg = db.get_message_by_frame_id(frame_id)
    return msg.name, msg.decode(bytes(data), decode_choices=choices)


def frame_bits(dlc: int, worst_case_stuffing: bool = True, extended: bool = False) -> int:
    """Bits on the wire of one classic data frame with dlc bytes (11-bit id, or 29-bit if
    extended), incl. interframe space; worst-case stuffing of the stuffed part by default."""
    stuffed = (54 if extended else 34) + 8 * dlc
    stuff = (stuffed - 1) // 4 if worst_case_stuffing else 0
    return stuffed + 13 + stuff


def compact_dlc(msg) -> int:
    """Bytes of the most compact layout of the same signals at the same resolution and range:
    each signal in the fewest bits that hold its raw [min|max], no padding."""
    bits = 0
    for s in msg.signals:
        lo = round((s.minimum - s.offset) / s.scale)
        hi = round((s.maximum - s.offset) / s.scale)
        if lo < 0:
            bits += max(math.ceil(math.log2(max(-lo, hi + 1))) + 1, 1)
        else:
            bits += max(math.ceil(math.log2(hi + 1)), 1)
    return (bits + 7) // 8


def bus_load(db=None, bitrates=(500_000, 1_000_000), compact: bool = False,
             worst_case_stuffing: bool = True) -> dict:
    """Steady-state load of all cyclic messages of the DBC (six legs and the body).

    Returns {"bits_per_s", "load": {bitrate: share}, "bus_load_500k", "bus_load_1M",
    "messages": {name: bits_per_s}}. compact=True uses compact_dlc() instead of the DBC's
    lengths (what the tightest layout of the same signals would reach)."""
    db = db or load_dbc()
    per_msg = {}
    for m in db.messages:
        if not m.cycle_time:
            continue
        dlc = compact_dlc(m) if compact else m.length
        per_msg[m.name] = frame_bits(dlc, worst_case_stuffing) * 1000.0 / m.cycle_time
    total = sum(per_msg.values())
    load = {b: total / b for b in bitrates}
    return {"bits_per_s": total, "load": load, "bus_load_500k": total / 500_000,
            "bus_load_1M": total / 1_000_000, "messages": per_msg}


def bus_load_500k(db=None) -> float:
    """Share of 500 kbit/s used by the protocol at its cycle times, worst-case stuffing."""
    return bus_load(db)["bus_load_500k"]
