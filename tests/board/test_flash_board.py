"""Issue 8's proof "end to end in the emulator": walknet-flash updates six emulated STM32F103
boards (host_sim/walknet_sim/board/rig.py) over the emulated wire, through a python-can
virtual bus, from what `make flash` wrote (walknet-boot + walknet-leg-probe 1.0.0 + config
pages) to an application built as 1.1.0; then the boards, booted from their flash as the
update left it, walk in the simulator with the new application.

The bootloader's flash driver meets the FPEC model (flash.py): NOR rules, erase and program
times that stall the CPU, so the update takes the time it would take on the chips."""
import os
import re
import subprocess

import pytest

from walknet_sim import paths, protocol, scenario
from walknet_sim.board import network
from walknet_sim.board.rig import BoardRig
from walknet_sim.board.stm32 import Board
from walknet_sim.firmware import LEGS
from walknet_sim.flash import cli
from walknet_sim.flash.client import Bus, LegClient
from walknet_sim.flash.contract import constants
from walknet_sim.simulation import run_scenario

BOARD = paths.BUILD / "stm32f103"
pytestmark = [pytest.mark.skipif(not (BOARD / "walknet-boot.hex").exists() or
                                 not (BOARD / "walknet-leg-probe.hex").exists() or
                                 not (BOARD / "config-R3.bin").exists(),
                                 reason=f"{BOARD}: bootloader, sealed application or config pages missing: "
                                        f"`make BUILD={paths.BUILD} board leg-config`"),
              pytest.mark.slow]
NEW_VERSION, NEW_FW = "1.1.0", 0x0101


def hex_bytes(path, base, size):
    buf = bytearray(b"\xff" * size)
    for addr, data in network.load_ihex(path):
        assert base <= addr and addr + len(data) <= base + size, hex(addr)
        buf[addr - base:addr - base + len(data)] = data
    return bytes(buf)


@pytest.fixture(scope="module")
def new_build(tmp_path_factory):
    """The application rebuilt as 1.1.0 (only the version differs: image_stamp.c)."""
    d = tmp_path_factory.mktemp("v110")
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    r = subprocess.run(["make", f"BUILD={d}", "-j2", "board", f"WN_APP_VERSION={NEW_VERSION}"],
                       cwd=paths.ROOT, capture_output=True, text=True, env=env)   # (not make test's jobserver)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return d / "stm32f103"


def heartbeat_versions(frames):
    """{leg: [FW_VERSION of each HEARTBEAT_<leg>]} from wire frames or (id, data) pairs."""
    out = {leg: [] for leg in LEGS}
    for can_id, data in frames:
        if 0x71 <= can_id <= 0x76 and len(data) >= 3:
            out[LEGS[can_id - 0x71]].append(int.from_bytes(data[1:3], "little"))   # FW_VERSION: bit 8, 16 bits
    return out


def test_walknet_flash_updates_six_emulated_boards_and_they_walk(new_build, tmp_path, monkeypatch, capsys):
    c = constants()
    app_off, cfg_off = c.WN_APP_BASE - c.WN_FLASH_BASE, c.WN_CONFIG_BASE - c.WN_FLASH_BASE
    image = (new_build / "walknet-leg.bin").read_bytes()                 # what goes over the bus
    sealed = hex_bytes(new_build / "walknet-leg-probe.hex", c.WN_APP_BASE, c.WN_APP_SIZE)[:len(image)]
    st = c.WN_IMAGE_HEADER_OFFSET + c.HEADER_FIELDS["state"][0]              # the header's state word
    assert image[st:st + 4] == b"\xff" * 4                                  # unconfirmed in the file
    assert sealed[:st] == image[:st] and sealed[st + 4:] == image[st + 4:]

    programmed = sum(1 for i in range(0, len(sealed), 2) if sealed[i:i + 2] != b"\xff\xff")
    ch = "t-flash-board"
    with BoardRig(BOARD, channel=ch) as rig:
        before = {leg: rig.flash_dump(leg) for leg in LEGS}
        n0 = len(rig.frames)
        rc = cli.main(["write", str(new_build / "walknet-leg.bin"), "--legs", "all", "--interface", "virtual",
                       "--channel", ch, "--no-progress", "--timeout-margin", "3.0"])
        out = capsys.readouterr().out
        assert rc == 0, out
        with Bus("virtual", ch, 500000) as bus:
            infos = {}
            for leg in LEGS:
                with LegClient(bus, protocol.NODE_ID[leg], margin_s=1.0) as lc:
                    infos[leg] = lc.info()
        after = {leg: rig.flash_dump(leg) for leg in LEGS}
        stats, ops = rig.can_stats(), {leg: dict(rig.board(leg).fpec.ops) for leg in LEGS}
        resets = {leg: [r for _ms, r in rig.board(leg).reset_reasons] for leg in LEGS}
        wire = [(f.frame.can_id, f.frame.data) for f in rig.frames[n0:]]
        busy = {leg: rig.board(leg).fpec.busy_us / 1e6 for leg in LEGS}
        span = {}   # emulated s from the leg's first request to its first 1.1 heartbeat
        for leg in LEGS:
            req, hb_id = c.WN_UDS_REQ_BASE + protocol.NODE_ID[leg], 0x71 + LEGS.index(leg)
            t_req = next(f.ms for f in rig.frames[n0:] if f.frame.can_id == req)
            t_hb = next(f.ms for f in rig.frames[n0:] if f.frame.can_id == hb_id and f.ms > t_req and
                        int.from_bytes(f.frame.data[1:3], "little") == NEW_FW)
            span[leg] = (t_hb - t_req) / 1000
        behind, emulated_s, overruns = rig.behind_max_s, rig.ms / 1000, list(rig.overruns)
    print(f"emulated {emulated_s:.1f} s, at most {behind:.2f} s behind the wall clock; "
          f"flash operations per leg {ops['L1']}; CAN counters {stats}; overruns {overruns}; "
          f"emulated s per leg, first request to new heartbeat {span}, of it the FPEC busy {busy}")
    for leg in LEGS:
        a, b = after[leg], before[leg]
        assert a[app_off:app_off + len(image)] == sealed, leg                   # the image, state VALID
        assert int.from_bytes(a[app_off + st:app_off + st + 4], "little") == c.WN_IMAGE_STATE_VALID
        assert a[app_off + len(image):cfg_off] == b"\xff" * (cfg_off - app_off - len(image)), leg
        assert a[cfg_off:] == b[cfg_off:] == (BOARD / f"config-{leg}.bin").read_bytes()[:len(a) - cfg_off], leg
        assert a[:app_off] == b[:app_off], leg                                   # the bootloader untouched
        assert infos[leg].app_version == 0x010100 and infos[leg].running == c.WN_UDS_RUNNING_APPLICATION, leg
        assert infos[leg].app_status == 0 and infos[leg].node == protocol.NODE_ID[leg]
        # erased the image's pages and programmed it half-word by half-word (an erased 0xFFFF
        # needs no operation), the state word included, and the old header's invalidation
        pages = -(-len(image) // c.WN_FLASH_PAGE_SIZE)
        assert ops[leg]["erase"] == pages and ops[leg]["pgerr"] == 0, (leg, ops[leg])
        assert programmed <= ops[leg]["program"] <= programmed + 4, (leg, ops[leg], programmed)
        assert "SYSRESETREQ" in resets[leg], leg                                 # into the bootloader and out
    # The ISO-TP blocks (BS 3, the FIFO's depth) fit the once-per-ms drain: no UDS frame lost.
    # (Overruns of BODY_COMMAND are possible: walknet-flash's stand thread sends the ones it
    # missed back to back when the loaded machine delays it; the application drains once per
    # ms, so four of them in one ms lose one, a repeat of WALK=0. They are printed above.)
    assert not [o for o in overruns if any(int(i, 16) >= c.WN_UDS_REQ_BASE for i in o[3])], overruns
    hb = heartbeat_versions(wire)
    assert all(hb[leg] and hb[leg][-1] == NEW_FW for leg in LEGS), hb

    # the boards as the update left them, booted from their flash, walk in the simulator
    monkeypatch.setattr(network, "FLASH_DUMPS", after)
    res = run_scenario(scenario.from_dict({"duration_s": 2.0, "output": {"video": False},
                                           "firmware": {"backend": "board"}, "timing": {"mode": "lockstep"}}),
                       tmp_path / "walk", pictures=False)
    assert res["error"] is None and res["falls"] == 0
    assert all(n >= 1 for n in res["steps_per_leg"].values()) and sum(res["steps_per_leg"].values()) >= 10, res
    log = [(int(i, 16), bytes.fromhex(d)) for i, d in
           re.findall(r"\s([0-9A-F]{3})#([0-9A-F]*)", (tmp_path / "walk" / "can.log").read_text())]
    hb = heartbeat_versions(log)
    assert all(hb[leg] and set(hb[leg]) == {NEW_FW} for leg in LEGS), hb


@pytest.mark.parametrize("cut_after,where", [(5, "erasing"), (2 + 24 + 3000, "programming")])
def test_power_cut_during_an_update_then_a_second_write_succeeds(new_build, capsys, cut_after, where):
    """The power goes at the bootloader's n-th flash operation of an update (the FPEC model's
    hook; the update's operations: 2 half-words invalidate the old header, 24 page erases,
    then the image's half-words): afterwards the board boots into its bootloader, which answers and says the image
    is not startable, and a second walknet-flash write succeeds."""
    c = constants()
    app_off = c.WN_APP_BASE - c.WN_FLASH_BASE
    image = (new_build / "walknet-leg.bin").read_bytes()
    sealed = hex_bytes(new_build / "walknet-leg-probe.hex", c.WN_APP_BASE, c.WN_APP_SIZE)[:len(image)]
    ch = f"t-flash-cut-{where}"
    args = ["write", str(new_build / "walknet-leg.bin"), "--legs", "L1", "--interface", "virtual",
            "--channel", ch, "--no-progress", "--timeout-margin", "3.0"]
    with BoardRig(BOARD, channel=ch, legs=["L1"]) as rig:
        b = rig.board("L1")
        with rig.lock:
            b.fpec.cut_after(cut_after)
        assert cli.main(args) == 1
        assert not b.powered and where in b.power_off_reason
        with rig.lock:
            b.power_on()
        with Bus("virtual", ch, 500000) as bus, LegClient(bus, 1, margin_s=1.0) as lc:
            info = lc.info()
        assert info.running == c.WN_UDS_RUNNING_BOOTLOADER and info.app_status != 0, info
        capsys.readouterr()
        assert cli.main(args) == 0, capsys.readouterr().out
        assert rig.flash_bytes("L1", c.WN_APP_BASE, len(image)) == sealed
        with Bus("virtual", ch, 500000) as bus, LegClient(bus, 1, margin_s=1.0) as lc:
            info = lc.info()
        assert info.running == c.WN_UDS_RUNNING_APPLICATION and info.app_version == 0x010100


def test_boards_boot_what_make_flash_writes(tmp_path):
    """The loader puts walknet-boot.hex, walknet-leg-probe.hex and the config page where the
    probe would (and refuses a HEX record with a wrong checksum); the board starts in the
    bootloader, which finds the sealed application valid and jumps to it."""
    c = constants()
    pieces, page = network.flash_images("R2", BOARD)
    assert page == (BOARD / "config-R2.bin").read_bytes()
    b = Board([*pieces, (c.WN_CONFIG_BASE, page)], name="R2")
    boot = (BOARD / "walknet-boot.bin").read_bytes()
    assert b.flash_bytes(c.WN_BOOT_BASE, len(boot)) == boot
    app = hex_bytes(BOARD / "walknet-leg-probe.hex", c.WN_APP_BASE, c.WN_APP_SIZE)
    assert b.flash_bytes(c.WN_APP_BASE, c.WN_APP_SIZE) == app
    assert b.flash_bytes(c.WN_CONFIG_BASE, len(page)) == page
    assert b.pc < c.WN_APP_BASE                                   # the reset vector is the bootloader's
    b.run_until(100)
    assert c.WN_APP_BASE <= b.pc < c.WN_CONFIG_BASE and b.resets == 0   # now in the application
    lines = (BOARD / "walknet-leg-probe.hex").read_text().splitlines()
    lines[1] = lines[1][:-2] + format((int(lines[1][-2:], 16) + 1) & 0xFF, "02X")
    (tmp_path / "bad.hex").write_text("\n".join(lines))
    with pytest.raises(ValueError, match="checksum"):
        network.load_ihex(tmp_path / "bad.hex")
