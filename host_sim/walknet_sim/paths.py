"""Where the project's files are, found from this package's location.

In a checkout (the Makefile's editable install, or PYTHONPATH=host_sim) they are the
checkout's: <repo>/can_protocol/walknet.dbc, <repo>/firmware/..., <repo>/build/host/libwalknet.so.
In an installed wheel (`pip install ./host_sim`) they are the package's own copy, made by
host_sim/setup.py in the same layout under walknet_sim/_data/: the DBC, the headers, the host
libraries it compiled, and the C declarations it preprocessed (cdefs/), so that an installed
package needs no checkout and no C compiler.

WALKNET_BUILD overrides the build directory (default: <root>/build), so that a
build made with `make BUILD=dir` can be used."""

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = PACKAGE.parents[1]
DATA = PACKAGE / "_data"
IN_CHECKOUT = (_CHECKOUT / "firmware" / "include" / "walknet").is_dir() and \
    (_CHECKOUT / "can_protocol" / "walknet.dbc").is_file()
ROOT = _CHECKOUT if IN_CHECKOUT else DATA
BUILD = Path(os.environ.get("WALKNET_BUILD", ROOT / "build")).resolve()
DBC_PATH = ROOT / "can_protocol" / "walknet.dbc"
HOST_LIB = BUILD / "host" / "libwalknet.so"
FIRMWARE_INCLUDE = ROOT / "firmware" / "include"
CDEFS = None if IN_CHECKOUT else DATA / "cdefs"
"""The preprocessed declarations shipped in a wheel (cheaders.preprocess reads them first)."""


def where() -> str:
    """One line for messages: where the files come from."""
    return f"checkout {ROOT}" if IN_CHECKOUT else f"installed package data {ROOT}"
