"""walknet-sim sniff: decode frames with the DBC, from a live python-can bus or a log file.

Every frame becomes one line: timestamp, id, message name and its decoded signals.
A frame the DBC does not know, or cannot decode, is printed as such and counted,
never fatal: a sniffer is for looking at a bus that may be misbehaving.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Iterable, Optional, TextIO

import can
import cantools

from .paths import DBC_PATH
from .bus import open_bus


def format_frame(db: cantools.database.Database, msg: can.Message) -> tuple[str, bool]:
    """One line for a frame and whether it decoded."""
    head = f"({msg.timestamp:.6f}) {msg.arbitration_id:03X} [{msg.dlc}]"
    try:
        m = db.get_message_by_frame_id(msg.arbitration_id)
    except KeyError:
        return f"{head} unknown id  {bytes(msg.data).hex()}", False
    try:
        sig = m.decode(bytes(msg.data), decode_choices=True, scaling=True)
    except Exception as e:  # cantools raises several kinds for bad payloads
        return f"{head} {m.name} undecodable ({e})  {bytes(msg.data).hex()}", False
    body = " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in sig.items())
    return f"{head} {m.name} {body}", True


def _frames(log: Optional[Path], interface: Optional[str], channel: str, timeout: float) -> Iterable[can.Message]:
    if log is not None:
        if not log.exists():
            raise FileNotFoundError(f"no such log file: {log}")
        yield from can.LogReader(str(log))
        return
    bus = open_bus(interface or "virtual", channel)
    try:
        last = time.monotonic()
        while True:
            msg = bus.recv(timeout=0.1)
            if msg is not None:
                last = time.monotonic()
                yield msg
            elif timeout and time.monotonic() - last > timeout:
                return
    finally:
        bus.shutdown()


def sniff(log: Optional[Path] = None, interface: Optional[str] = None, channel: str = "walknet",
          count: int = 0, timeout: float = 0.0, out: TextIO = sys.stdout) -> int:
    db = cantools.database.load_file(str(DBC_PATH))
    n = bad = 0
    try:
        for msg in _frames(log, interface, channel, timeout):
            line, ok = format_frame(db, msg)
            bad += not ok
            n += 1
            print(line, file=out)
            if count and n >= count:
                break
    except KeyboardInterrupt:
        pass
    out.flush()  # the frames first, then the count on stderr
    print(f"{n} frames, {bad} not decodable", file=sys.stderr)
    return 0
