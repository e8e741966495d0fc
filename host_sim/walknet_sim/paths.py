"""Where the project's files are, found from this package's location.

WALKNET_BUILD overrides the build directory (default: <repo>/build), so that a
build made with `make BUILD=dir` can be used."""

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("WALKNET_BUILD", ROOT / "build")).resolve()
DBC_PATH = ROOT / "can_protocol" / "walknet.dbc"
HOST_LIB = BUILD / "host" / "libwalknet.so"
FIRMWARE_INCLUDE = ROOT / "firmware" / "include"
