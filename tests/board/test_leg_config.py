"""The leg board's tools: config pages (tools/leg_config.py, `make leg-config`) and
`make flash` (tools/flash_leg.sh) on a machine without a debug probe.

The page is checked three ways: its bytes against zlib and the offsets cffi reads from
board_config.h, against the firmware's own check and conversions (the same C files, in the
host library), and its Intel HEX against its .bin.
"""
import math
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import cffi
import pytest

from walknet_sim import paths

sys.path.insert(0, str(paths.ROOT / "tools"))
import leg_config  # noqa: E402

LEGS = leg_config.LEGS


@pytest.fixture(scope="module")
def cal():
    return leg_config.load_calibration(leg_config.DEFAULT_CAL)


@pytest.fixture(scope="module")
def board_lib():
    """The board's portable C (config check, calibration, CRC32) from the host library."""
    if not paths.HOST_LIB.exists():  # a missing library is a broken build, not a reason to skip
        pytest.fail(f"{paths.HOST_LIB} missing: run `make host` (BUILD={paths.BUILD})")
    ffi = cffi.FFI()
    ffi.cdef(leg_config.cdef_text(headers=("board_config.h", "calib.h", "crc32.h")))
    return ffi, ffi.dlopen(str(paths.HOST_LIB))


def run_tool(*args):
    return subprocess.run([sys.executable, str(paths.ROOT / "tools" / "leg_config.py"), *args],
                          capture_output=True, text=True)


def test_page_bytes_crc_and_offsets(cal):
    ffi, lib = leg_config.ffi_and_lib()
    page, _c = leg_config.pack_page(cal, "R2")
    size = ffi.sizeof("wn_board_config_t")
    crc_at = ffi.offsetof("wn_board_config_t", "crc32")
    assert len(page) == 1024 == lib.WN_BOARD_CONFIG_PAGE_SIZE
    assert page[size:] == b"\xff" * (1024 - size)  # the rest of the page stays erased
    assert crc_at == size - 4
    assert struct.unpack_from("<I", page, crc_at)[0] == zlib.crc32(page[:crc_at])
    # fields at the offsets the header gives them, read back with struct, not cffi
    assert page[:4] == b"WNCF"
    off = {f: ffi.offsetof("wn_board_config_t", f) for f in ("version", "size", "leg", "node_id")}
    assert struct.unpack_from("<H", page, off["version"])[0] == 1
    assert struct.unpack_from("<H", page, off["size"])[0] == size
    assert page[off["leg"]] == 4 and page[off["node_id"]] == 5  # R2 = wn_leg_id_t 4, node 5
    j_size = ffi.sizeof("wn_board_joint_cal_t")
    j0 = ffi.offsetof("wn_board_config_t", "joint")
    for j, name in enumerate(leg_config.JOINTS):
        base = j0 + j * j_size
        t = cal["joint"][name]

        def field(f, fmt):
            return struct.unpack_from(fmt, page, base + ffi.offsetof("wn_board_joint_cal_t", f))[0]
        assert field("pulse_centre_us", "<H") == t["pulse_centre_us"]
        assert field("pulse_min_us", "<H") == t["pulse_min_us"]
        assert field("adc_centre_counts", "<H") == t["adc_centre_counts"]
        assert field("adc_centre_rad", "<i") == round(t["adc_centre_rad"] * 65536)
        assert field("direction", "<b") == 1  # right side
        slope = field("adc_rad_per_count", "<i") / 2 ** 28
        assert slope == pytest.approx(math.radians(t["pot_travel_deg"]) / 4095, abs=2 ** -29)  # Q28 LSB/2
        assert field("pulse_us_per_rad", "<i") / 65536 == pytest.approx(t["servo_us_per_rad"], abs=1 / 65536)


def test_sides_mirror_direction(cal):
    ffi, _lib = leg_config.ffi_and_lib()
    for leg in LEGS:
        _page, c = leg_config.pack_page(cal, leg)
        sign = -1 if leg.startswith("L") else 1
        for j in range(3):
            assert c.joint[j].direction == sign
            assert (c.joint[j].adc_rad_per_count > 0) == (sign > 0)


def test_firmware_accepts_the_page_and_converts_with_it(cal, board_lib):
    ffi, lib = board_lib
    for leg in LEGS:
        page, _c = leg_config.pack_page(cal, leg)
        assert lib.wn_board_config_check(page, len(page), ffi.NULL) == lib.WN_BOARD_CONFIG_OK, leg
        assert lib.wn_crc32(page, 108) == zlib.crc32(page[:108])
    page, _c = leg_config.pack_page(cal, "L2")
    out = ffi.new("wn_board_config_t *")
    assert lib.wn_board_config_check(page, len(page), out) == 0
    rad = ffi.new("int32_t *")
    for j, name in enumerate(leg_config.JOINTS):
        t = cal["joint"][name]
        assert lib.wn_calib_adc_to_rad(ffi.addressof(out.joint[j]), t["adc_centre_counts"], rad) == 0
        assert rad[0] == round(t["adc_centre_rad"] * 65536)
        assert lib.wn_calib_rad_to_pulse_us(ffi.addressof(out.joint[j]), rad[0]) == t["pulse_centre_us"]
    # one flipped bit and the firmware refuses the page
    bad = bytearray(page)
    bad[20] ^= 0x04
    assert lib.wn_board_config_check(bytes(bad), len(bad), ffi.NULL) == lib.WN_BOARD_CONFIG_BAD_CRC


def test_default_centres_are_the_firmware_rest_posture(cal):
    """calibration.toml says the servos are centred in the rest posture: keep it true."""
    from walknet_sim.firmware import Firmware
    cfg = Firmware().config_struct("L1")
    for j, name in enumerate(leg_config.JOINTS):
        for key in ("adc_centre_rad", "pulse_centre_rad"):
            assert round(cal["joint"][name][key] * 65536) == cfg.geometry.q_rest[j], (name, key)


def test_hex_is_the_page_at_the_config_address(tmp_path):
    r = run_tool("--leg", "L3", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "config-L3.bin").read_bytes()
    mem, upper = {}, 0
    lines = (tmp_path / "config-L3.hex").read_text().split()
    assert lines[-1] == ":00000001FF"
    for ln in lines:
        b = bytes.fromhex(ln[1:])
        assert sum(b) & 0xFF == 0, ln  # record checksum
        n, addr, kind, data = b[0], b[1] << 8 | b[2], b[3], b[4:-1]
        assert len(data) == n
        if kind == 4:
            upper = int.from_bytes(data, "big") << 16
        elif kind == 0:
            for i, v in enumerate(data):
                mem[upper + addr + i] = v
    assert min(mem) == 0x0801FC00 and max(mem) == 0x0801FFFF
    assert bytes(mem[0x0801FC00 + i] for i in range(1024)) == page


def test_all_six_pages(tmp_path):
    r = run_tool("--all", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    pages = {leg: (tmp_path / f"config-{leg}.bin").read_bytes() for leg in LEGS}
    ffi, _lib = leg_config.ffi_and_lib()
    at = ffi.offsetof("wn_board_config_t", "leg")
    assert [p[at] for p in pages.values()] == list(range(6))
    assert len(set(pages.values())) == 6


@pytest.mark.parametrize("path, value, key", [
    (("joint", "alpha", "pulse_centre"), 1500, "joint.alpha.pulse_centre"),          # unknown key
    (("joint", "gamma", "pulse_min_us"), 300, "joint.gamma.pulse_min_us"),           # out of range
    (("joint", "beta", "servo_direction"), 0, "joint.beta.servo_direction"),         # not +-1
    (("joint", "beta", "adc_min_counts"), 2500, "joint.beta.adc_centre_counts"),     # window misses centre
    (("joint", "alpha", "pot_travel_deg"), "wide", "joint.alpha.pot_travel_deg"),    # wrong type
    (("joint", "knee", "pulse_min_us"), 500, "joint.knee"),                          # unknown joint
    (("side", "left", "dir"), -1, "side.left.dir"),
    (("leg", "R2", "joint", "beta", "pulse_centre_us"), 2700, "leg.R2.joint.beta.pulse_centre_us"),
    (("leg", "R7", "joint", "beta", "pulse_centre_us"), 1500, "leg.R7"),
])
def test_bad_calibration_rejected_with_the_key_named(tmp_path, path, value, key):
    import tomllib
    cal = tomllib.loads(leg_config.DEFAULT_CAL.read_text())
    node = cal
    for p in path[:-1]:
        node = node.setdefault(p, {})
    node[path[-1]] = value
    with pytest.raises(leg_config.CalibrationError, match=key.replace(".", r"\.")):
        for leg in LEGS:
            leg_config.pack_page(cal, leg)
    # and through the command line: exit 2, the key in the message, nothing written
    f = tmp_path / "cal.toml"
    f.write_text(_toml(cal))
    out = tmp_path / "out"
    r = run_tool("--all", "--cal", str(f), "--out", str(out))
    assert r.returncode == 2 and key in r.stderr, r.stderr
    assert not out.exists()


def test_missing_key_named(tmp_path, cal):
    import copy
    c = copy.deepcopy(cal)
    del c["joint"]["beta"]["pulse_max_us"]
    with pytest.raises(leg_config.CalibrationError, match=r"joint\.beta: missing key pulse_max_us"):
        leg_config.pack_page(c, "L1")


def test_trim_applies_to_its_leg_only(cal):
    import copy
    c = copy.deepcopy(cal)
    c.setdefault("leg", {})["R2"] = {"joint": {"beta": {"pulse_centre_us": 1480}}}
    assert leg_config.pack_page(c, "R2")[1].joint[1].pulse_centre_us == 1480
    assert leg_config.pack_page(c, "R1")[1].joint[1].pulse_centre_us == 1500


def test_bad_leg_rejected(tmp_path):
    r = run_tool("--leg", "R7", "--out", str(tmp_path))
    assert r.returncode == 2
    assert "R7" in r.stderr and "L1 L2 L3 R1 R2 R3" in r.stderr
    assert not list(tmp_path.iterdir())
    r = subprocess.run(["make", "--no-print-directory", f"BUILD={paths.BUILD}", "leg-config", "LEG=X1"],
                       cwd=paths.ROOT, capture_output=True, text=True)
    assert r.returncode != 0 and "X1" in r.stderr and "is not a leg" in r.stderr


def test_make_flash_without_probe_fails_clearly():
    """No probe is attached to these machines: make flash must say so in one line."""
    r = subprocess.run(["make", "--no-print-directory", f"BUILD={paths.BUILD}", "flash", "LEG=R2"],
                       cwd=paths.ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode != 0
    assert "make flash: no debug probe answers on interface/stlink.cfg" in r.stderr, r.stdout + r.stderr
    assert "PROBE=interface/" in r.stderr and "Nothing was written" in r.stderr
    # the image and the page it would have written exist: the failure is the probe's
    assert (paths.BUILD / "stm32f103" / "walknet-leg.elf").exists()
    assert (paths.BUILD / "stm32f103" / "config-R2.hex").exists()
    r = subprocess.run(["make", "--no-print-directory", f"BUILD={paths.BUILD}", "flash"],
                       cwd=paths.ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode != 0 and "which leg?" in r.stdout + r.stderr


def _toml(d, prefix=""):
    """A small TOML writer for the test's edited calibrations (tables of scalars)."""
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_val(v)}")
    out = ""
    if lines:
        out += (f"[{prefix}]\n" if prefix else "") + "\n".join(lines) + "\n"
    for k, v in tables:
        out += _toml(v, f"{prefix}.{k}" if prefix else k)
    return out


def _val(v):
    if isinstance(v, str):
        return f'"{v}"'
    return repr(v)
