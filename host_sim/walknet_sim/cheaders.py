"""Firmware headers as cffi reads them: the one way this project turns a C header into cdefs,
so that Python never carries a copy of a layout or a constant (firmware.py, flash/, the board
tools).

The C preprocessor runs on the real headers, with the C library's headers replaced by empty
files (cffi knows the fixed-width types itself) and an optional define with which a header
hides what cffi cannot parse (WN_BOOT_CFFI, WN_BOARD_CONFIG_CFFI: size checks, includes);
line markers and blank lines are dropped.

An installed wheel carries the results (paths.CDEFS, one file per call, made by
host_sim/setup.py with WALKNET_CDEF_RECORD=dir), so that it needs no C compiler; a checkout
always runs the preprocessor on its headers."""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Iterable, Optional

LIBC_STANDINS = ("stdint.h", "stddef.h", "stdbool.h")


def preprocess(headers: Iterable[str], include_dirs: Iterable[Path], defines: Iterable[str] = (),
               cc: Optional[str] = None, macros: bool = False) -> str:
    """The declarations of `headers` (found in include_dirs), as the preprocessor sees them
    with each of `defines` (-D) set; with macros=True instead the #define lines it ends with
    (-dM: for string constants, which cffi cannot read from a header)."""
    headers, defines = tuple(headers), tuple(defines)
    key = hashlib.sha1(repr((headers, defines, macros)).encode()).hexdigest()[:16] + ".h"
    from . import paths
    if paths.CDEFS is not None and (paths.CDEFS / key).is_file():
        return (paths.CDEFS / key).read_text()
    out = _run_cc(headers, include_dirs, defines, cc, macros)
    record = os.environ.get("WALKNET_CDEF_RECORD")
    if record:
        Path(record).mkdir(parents=True, exist_ok=True)
        (Path(record) / key).write_text(out)
    return out


def _run_cc(headers, include_dirs, defines, cc, macros) -> str:
    cc = cc or os.environ.get("CC", "cc")
    with tempfile.TemporaryDirectory() as tmp:
        fake = Path(tmp)
        for h in LIBC_STANDINS:
            (fake / h).write_text("")
        src = fake / "headers.c"
        src.write_text("".join(f'#include "{h}"\n' for h in headers))
        args = [cc, "-E", "-P", "-nostdinc", *(["-dM"] if macros else []), *(f"-D{d}" for d in defines),
                "-I", str(fake)]
        for d in include_dirs:
            args += ["-I", str(d)]
        out = subprocess.run([*args, str(src)], check=True, capture_output=True, text=True).stdout
    if macros:
        return out
    return "\n".join(ln for ln in out.splitlines() if ln.strip() and not ln.lstrip().startswith("#")) + "\n"
