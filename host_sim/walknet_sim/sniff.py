"""walknet-sim sniff: decode frames with the DBC, from a live python-can bus or a log file.

Every frame becomes one line: timestamp, id, message name and its decoded signals.
A frame the DBC does not know, or cannot decode, is printed as such and counted,
never fatal: a sniffer is for looking at a bus that may be misbehaving.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Iterator, Optional, TextIO

import can
import cantools

from .bus import open_bus
from .errors import InputError
from .paths import DBC_PATH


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


class SniffError(InputError):
    """A log or a bus that cannot be read; the message names it."""


IN_PROCESS = ("virtual", "walknet-sim")
"""python-can interfaces that live inside one process: a sniffer of its own hears nothing there."""


class _Lines:
    """A text file that counts the lines a reader has taken, so that a bad one can be named."""

    def __init__(self, path: Path):
        self.f = open(path, encoding="ascii", errors="replace", newline=None)
        self.no = 0
        self.line = ""

    def __iter__(self):
        return self

    def __next__(self) -> str:
        self.line = next(self.f)
        self.no += 1
        return self.line

    def readline(self) -> str:
        try:
            return next(self)
        except StopIteration:
            return ""

    def read(self, *_):
        return "".join(self)

    def close(self) -> None:
        self.f.close()


def _log_frames(log: Path) -> Iterator[can.Message]:
    """The frames of a log file (any format python-can reads, by its suffix); a file that is
    not one raises SniffError naming the file (and the line, for a text log)."""
    if not log.exists():
        raise SniffError(f"no such log file: {log}")
    if log.is_dir():
        raise SniffError(f"{log} is a directory, not a log file (a run directory's log is {log / 'can.log'})")
    from can.io import player
    from can.io.generic import TextIOMessageReader

    suffix = log.suffix.lower()
    known = sorted(player.MESSAGE_READERS)
    reader_cls = player.MESSAGE_READERS.get(suffix)
    if reader_cls is None and suffix != ".gz":
        raise SniffError(f"{log}: unknown log format {suffix or '(no suffix)'!r}: python-can reads "
                         f"{', '.join(known)} (.log is candump -L), also gzipped (.log.gz)")
    lines = None
    n = 0
    try:
        if reader_cls is not None and issubclass(reader_cls, TextIOMessageReader):
            lines = _Lines(log)
            reader = reader_cls(file=lines)
        else:
            reader = can.LogReader(str(log))
        with reader:
            for msg in reader:
                n += 1
                yield msg
    except (SniffError, GeneratorExit):
        raise
    except Exception as e:  # python-can raises whatever its parser meets in a bad file
        kind = type(e).__name__ if type(e).__module__ == "builtins" else f"{type(e).__module__}.{type(e).__name__}"
        what = f"{kind}: {' '.join(str(e).split())}"
        if lines is not None and lines.no:
            cut = "" if lines.line.endswith("\n") else "; the log ends in the middle of this line (a run that was killed?)"
            fmt = {".log": "candump -L", ".asc": "ASC", ".csv": "python-can CSV", ".trc": "TRC"}.get(suffix, suffix)
            raise SniffError(f"{log} line {lines.no}: not a {fmt} frame ({lines.line.strip()[:60]!r}: "
                             f"{what}){cut}; {n} frames before it were printed") from None
        raise SniffError(f"{log}: not a readable {suffix or 'gzip'} log ({what}); "
                         f"{n} frames before it were printed") from None
    finally:
        if lines is not None:
            lines.close()


def _bus_frames(interface: str, channel: str, timeout: float, idle: float = 0.0) -> Iterator[can.Message]:
    """The frames of a live bus, until `timeout` s after the start or `idle` s after the last
    frame (or the start), whichever comes first (0: no such limit)."""
    try:
        bus = open_bus(interface, channel)
    except Exception as e:  # python-can raises many kinds for an interface it cannot open
        hint = ""
        if getattr(e, "errno", None) == 97 or "Address family not supported" in str(e):
            hint = " (this kernel has no CAN sockets, AF_CAN: docs/socketcan.md)"
        raise SniffError(f"--interface {interface}: cannot open it on channel {channel!r}: "
                         f"{type(e).__name__}: {' '.join(str(e).split())}{hint}") from None
    try:
        start = last = time.monotonic()
        while True:
            now = time.monotonic()
            ends = [t for t in ((start + timeout) if timeout else None, (last + idle) if idle else None)
                    if t is not None]
            end = min(ends) if ends else None
            if end is not None and now >= end:
                return
            try:
                msg = bus.recv(timeout=0.1 if end is None else min(0.1, end - now))
            except can.CanError as e:
                raise SniffError(f"--interface {interface} channel {channel!r}: {type(e).__name__}: "
                                 f"{' '.join(str(e).split())}") from None
            if msg is not None:
                last = time.monotonic()
                yield msg
    finally:
        bus.shutdown()


def sniff(log: Optional[Path] = None, interface: Optional[str] = None, channel: str = "walknet",
          count: int = 0, timeout: float = 0.0, out: TextIO = sys.stdout, idle: float = 0.0) -> int:
    """Print the frames of a log file or a live bus. count: stop after that many frames
    (0: never); on a live bus, timeout: stop that many seconds after the start, idle: that many
    seconds after the last frame (0: never)."""
    if count < 0:
        raise SniffError(f"--count: 0 (never stop) or more frames, got {count}")
    for flag, v in (("--timeout", timeout), ("--idle", idle)):
        if not (math.isfinite(v) and v >= 0.0):
            raise SniffError(f"{flag}: 0 (never) or more seconds, got {v}")
    if log is None and interface is None:
        raise SniffError("give --log FILE or --interface NAME (e.g. --interface socketcan --channel vcan0)")
    if log is None and interface in IN_PROCESS:
        raise SniffError(f"--interface {interface}: that bus lives inside one process, a sniffer of its own "
                         "hears nothing there; a simulation on bus.interface = \"socketcan\" can be sniffed "
                         "with --interface socketcan, a finished run with --log RUN/can.log")
    db = cantools.database.load_file(str(DBC_PATH))
    frames = _log_frames(Path(log)) if log is not None else _bus_frames(interface, channel, timeout, idle)
    n = bad = 0
    try:
        for msg in frames:
            line, ok = format_frame(db, msg)
            bad += not ok
            n += 1
            print(line, file=out)
            if count and n >= count:
                break
    except KeyboardInterrupt:
        pass
    finally:
        frames.close()
        out.flush()  # the frames first, then the count (or the error) on stderr
    print(f"{n} frames, {bad} not decodable", file=sys.stderr)
    return 0
