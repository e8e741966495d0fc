"""How a walknet-sim command refuses an input and how it is stopped.

InputError (and its subclasses, scenario.ScenarioError among them) is an input a command
cannot take: a flag, a file, a directory, a bus. The command line (cli.main) prints its
message as one line on stderr and exits 2.

StopSignals turns SIGTERM (how a batch system stops a job) into what Ctrl-C is, a
KeyboardInterrupt (Stopped), so a run or a sweep stopped either way keeps and summarises
what it did; `stopped_by()` says which signal it was.
"""
from __future__ import annotations

import signal
import threading
from typing import Optional


class InputError(Exception):
    """An input a command cannot take; the message says which and why, in one line."""


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived (StopSignals)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_last: Optional[int] = None


def stopped_by() -> int:
    """The signal of the last stop: SIGTERM, or SIGINT (also for a KeyboardInterrupt that no
    StopSignals handler raised)."""
    return _last if _last is not None else signal.SIGINT


def exit_code() -> int:
    """128 + the signal, as a shell reports a process ended by it: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + int(stopped_by())


class StopSignals:
    """While active (in the main thread): SIGINT and SIGTERM raise Stopped(signum), each time
    they arrive. The previous handlers come back on exit."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self) -> "StopSignals":
        global _last
        _last = None
        self._old = {}
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._raise)
        return self

    @staticmethod
    def _raise(signum, _frame) -> None:
        global _last
        _last = signum
        raise Stopped(signum)

    def __exit__(self, *exc) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def was_stopped() -> bool:
    """Whether a StopSignals handler has seen SIGINT or SIGTERM since it was entered."""
    return _last is not None
