"""Where the project's files are, found from this package's location."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
DBC_PATH = ROOT / "can_protocol" / "walknet.dbc"
HOST_LIB = BUILD / "host" / "libwalknet.so"
FIRMWARE_INCLUDE = ROOT / "firmware" / "include"
