"""walknet-flash: find and update the leg boards over any python-can interface (docs/flashing.md).

    walknet-flash info  --legs all [--interface socketcan --channel can0 --bitrate 500000]
    walknet-flash write build/stm32f103/walknet-leg.bin --legs all|L1,R2 [...]
    walknet-flash rig [--board] [--interface udp_multicast --channel 239.74.163.2]

`rig` starts six legs to try the other two on, without hardware and without root: the host
builds of the C bootloader (or with --board the emulated STM32F103 boards running the images of
`make board leg-config`) on a bus that other processes can join (python-can udp_multicast by
default), until Ctrl-C; `info` and `write` from another shell then find and update them.

`write` checks the image file before it talks to any leg, commands the robot to stand
(BODY_COMMAND WALK=0 at its cycle time, for the whole update), then updates the legs one after
the other; a leg that fails is listed with the reason and the others still get their update.
Exit codes: 0 every leg done, 1 some leg failed (or, for info, some leg asked for is absent),
2 usage or a bad image file (nothing sent).
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Optional

import can

from .. import add_version_flag, protocol
from .client import RESTART_WAIT_S, TESTER_MARGIN_S, UPDATE_ATTEMPTS, Bus, FlashError, LegClient, \
    StandCommander, TesterPresent, leg_name, no_answer_before_erase, session_lost, version_str
from .contract import constants, image_status_name
from .image import ImageError, load

SAFETY_TEXT = ("walknet-flash: the robot is commanded to stand (BODY_COMMAND WALK=0 every {period} ms) during "
               "the update. A leg in its bootloader does NOT hold its joints: its servos get no pulses and "
               "the leg goes limp. Put the robot on a stand, or update one leg at a time (--legs L1) with "
               "the body supported by the other five.")


def _parse_legs(text: str) -> list[str]:
    if text == "all":
        return list(protocol.LEGS)
    legs = [t.strip().upper() for t in text.split(",") if t.strip()]
    bad = [t for t in legs if t not in protocol.LEGS]
    if bad or not legs:
        raise argparse.ArgumentTypeError(f"--legs {text!r}: say all or a list of {','.join(protocol.LEGS)}")
    return list(dict.fromkeys(legs))


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="walknet-flash", description=__doc__.splitlines()[0])
    add_version_flag(ap)
    sub = ap.add_subparsers(dest="cmd", required=True)

    def bus_args(p):
        p.add_argument("--legs", type=_parse_legs, default=list(protocol.LEGS),
                       help="all (default) or a comma list such as L1,R2")
        p.add_argument("--interface", default="socketcan", help="python-can interface (default: %(default)s)")
        p.add_argument("--channel", default="can0", help="python-can channel (default: %(default)s)")
        p.add_argument("--bitrate", type=int, default=500000, help="bit rate (default: %(default)s)")

    pi = sub.add_parser("info", help="a table of every leg found")
    bus_args(pi)
    pi.add_argument("--timeout", type=float, default=0.3, help="seconds to wait for a leg (default: %(default)s)")
    pw = sub.add_parser("write", help="update legs with an application image")
    pw.add_argument("image", help="the application image (walknet-leg.bin)")
    bus_args(pw)
    pw.add_argument("--no-progress", action="store_true", help="no progress bar")
    pw.add_argument("--timeout-margin", type=float, default=TESTER_MARGIN_S,
                    help="seconds added to the leg's P2 and P2* and to the ISO-TP waits N_Bs / N_Cr "
                         "for the tester's own latency "
                         "(slow adapters, an emulated bus; default: %(default)s)")
    pw.add_argument("--attempts", type=_attempts, default=UPDATE_ATTEMPTS,
                    help="attempts per leg: a leg that loses its session half-way (it was reset or "
                         "powered again, its 5 s S3 timer ran out), or does not answer in time before "
                         "anything is erased, is updated again from the start; "
                         "1 = report it failed at once (default: %(default)s)")
    pr = sub.add_parser("rig", help="six legs without hardware on a bus other processes can join, until Ctrl-C")
    pr.add_argument("--interface", default=RIG_INTERFACE, help="python-can interface (default: %(default)s)")
    pr.add_argument("--channel", default=RIG_CHANNEL, help="python-can channel (default: %(default)s)")
    pr.add_argument("--board", action="store_true",
                    help="six emulated STM32F103 boards running the images of `make board leg-config` "
                         "(the ARM code) instead of the host builds of the bootloader")
    pr.add_argument("--dir", type=Path, help="where the legs' flash files and a sample image go "
                                            "(default: a temporary directory, removed at the end)")
    pr.add_argument("--duration", type=float, default=0.0, help="stop after S s (default: 0 = until Ctrl-C)")
    return ap


RIG_INTERFACE = "udp_multicast"
RIG_CHANNEL = "239.74.163.2"  # python-can's IPv4 default group of udp_multicast
SAMPLE_VERSION = 0x010100


def cmd_rig(a) -> int:
    """Six legs on the bus until Ctrl-C (or --duration): what to try is printed first."""
    import tempfile

    from .contract import constants as _c
    from .image import synthetic

    c = _c()
    with tempfile.TemporaryDirectory(prefix="walknet-flash-rig-") as tmp:
        work = Path(a.dir or tmp)
        work.mkdir(parents=True, exist_ok=True)
        bus_args = f"--interface {a.interface} --channel {a.channel}"
        if a.board:
            from ..board import network
            from ..board.rig import BoardRig

            rig = BoardRig(interface=a.interface, channel=a.channel, keep_frames=False)
            what = f"six emulated STM32F103 leg boards running {network.board_dir()}'s images"
            sample = network.board_dir() / "walknet-leg.bin"
            margin = " --timeout-margin 1"  # the emulation may run slower than real boards
            info_extra = " --timeout 2"
        else:
            from .hostrig import HostRig

            # As a board leaves `make flash`: the board's hardware id, a valid application 1.0.0,
            # so that the board's own walknet-leg.bin (make board) is accepted too.
            hw = c.WN_HW_ID_STM32F103_LEG
            initial = synthetic(4096, 0x010000, hw, seed=7, state=c.WN_IMAGE_STATE_VALID)
            rig = HostRig(work, image=initial, hw_id=hw, interface=a.interface, channel=a.channel, record=False)
            what = "six host legs (the C bootloader of firmware/boot with an application stand-in)"
            sample = work / "sample-leg-1.1.0.bin"
            sample.write_bytes(synthetic(4096, SAMPLE_VERSION, hw, seed=11))
            margin = info_extra = ""

        def _term(*_):  # kill (SIGTERM) stops the rig as Ctrl-C does: flash files removed
            raise KeyboardInterrupt
        # SIGINT too, explicitly: a rig started in the background by a shell without job control
        # (nohup ... &, a CI runner) inherits SIGINT ignored, and `kill -INT` must stop it all the
        # same, as it stops walknet-sim (errors.py)
        signal.signal(signal.SIGTERM, _term)
        signal.signal(signal.SIGINT, _term)
        try:
            _serve(rig, what, bus_args, info_extra, sample, margin, a.duration)
        except RuntimeError as e:  # the rig's pump failed (HostRig.stop says why)
            print(f"walknet-flash rig: {e}", file=sys.stderr)
            return 1
        print("walknet-flash rig: stopped", flush=True)
    return 0


def _serve(rig, what: str, bus_args: str, info_extra: str, sample, margin: str, duration: float) -> None:
    with rig:
        print(f"walknet-flash rig: {what} on {bus_args}", flush=True)
        print("From another shell:\n"
              f"  walknet-flash info {bus_args}{info_extra}\n"
              f"  walknet-flash write {sample} --legs all {bus_args}{margin}\n"
              f"  walknet-sim sniff {bus_args}     (every frame, decoded with the DBC)\n"
              + ("Ctrl-C stops the rig." if not duration else f"The rig stops after {duration:g} s."),
              flush=True)
        end = time.monotonic() + duration if duration else None
        try:
            while end is None or time.monotonic() < end:
                time.sleep(0.1)
                if getattr(rig, "error", None) is not None:
                    break
        except KeyboardInterrupt:
            pass


def _attempts(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--attempts {text!r}: say a whole number of at least 1")
    return n


def _info_rows(bus: Bus, nodes: list[int], timeout: float) -> list[tuple[int, Optional[object], str]]:
    rows = []
    for node in nodes:
        try:
            with LegClient(bus, node, p2_s=timeout) as lc:
                rows.append((node, lc.info(), ""))
        except FlashError as e:
            rows.append((node, None, str(e)))
    return rows


def cmd_info(a) -> int:
    c = constants()
    nodes = [0] + [protocol.NODE_ID[leg] for leg in a.legs]
    with Bus(a.interface, a.channel, a.bitrate) as bus:
        rows = _info_rows(bus, nodes, a.timeout)
    running = {c.WN_UDS_RUNNING_BOOTLOADER: "bootloader", c.WN_UDS_RUNNING_APPLICATION: "application"}
    print(f"{'leg':4} {'node':>4} {'hw id':>6} {'boot':>8} {'app':>8} {'app crc':>10} {'status':<16} running")
    absent = 0
    for node, info, why in rows:
        want = "-" if node == 0 else protocol.LEGS[node - 1]
        if info is None:
            if node != 0:  # an unconfigured board is only listed when one answers
                absent += 1
                print(f"{want:4} {node:>4} {'':>6} {'':>8} {'':>8} {'':>10} {'absent':<16} ({why})")
            continue
        name = "new" if node == 0 else leg_name(info.leg)
        print(f"{name:4} {info.node:>4} {'0x%04X' % info.hw_id:>6} {version_str(info.boot_version):>8} "
              f"{version_str(info.app_version) if info.app_version else '-':>8} {'0x%08X' % info.app_crc:>10} "
              f"{image_status_name(info.app_status):<16} {running.get(info.running, str(info.running))}")
        if node == 0:
            print("     (a board without a valid config page answers as node 0: write its config page "
                  "with a probe, docs/flashing.md)")
    return 1 if absent else 0


def cmd_write(a) -> int:
    try:
        image = load(a.image)
    except ImageError as e:
        print(f"walknet-flash: {e}; nothing sent", file=sys.stderr)
        return 2
    print(f"walknet-flash: {a.image}: application {image.version_str} for hardware 0x{image.hw_id:04X}, "
          f"{image.length} bytes, CRC 0x{image.crc32:08X}")
    results: dict[str, str] = {}
    with Bus(a.interface, a.channel, a.bitrate) as bus:
        stand = StandCommander(bus).start()
        present = TesterPresent(bus).start()  # the sessions stay open however slowly we go
        print(SAFETY_TEXT.format(period=int(stand.period * 1000)))
        try:
            for leg in a.legs:
                results[leg] = _write_one(bus, image, leg, progress=not a.no_progress, margin_s=a.timeout_margin,
                                          attempts=a.attempts)
        finally:
            present.stop()
            stand.stop()
    failed = {leg: why for leg, why in results.items() if why}
    for leg in a.legs:
        print(f"  {leg}: {'FAILED: ' + results[leg] if results[leg] else 'updated to ' + image.version_str}")
    if failed:
        print(f"walknet-flash: {len(failed)} of {len(a.legs)} leg{'s' if len(a.legs) > 1 else ''} failed: {', '.join(failed)}. A leg whose "
              f"update stopped stays in its bootloader and says so (walknet-flash info); run write again.",
              file=sys.stderr)
        return 1
    print(f"walknet-flash: {len(a.legs)} leg{'s' if len(a.legs) > 1 else ''} updated to {image.version_str}")
    return 0


def _write_one(bus: Bus, image, leg: str, progress: bool, after_block=None,
               margin_s: float = TESTER_MARGIN_S, attempts: int = UPDATE_ATTEMPTS) -> str:
    """'' when the leg is updated, else the reason. An update whose session the leg lost after
    its erase (client.session_lost) is started again from the top, up to `attempts` in all,
    as soon as the leg answers again; every other failure ends the leg's update at once."""
    node = protocol.NODE_ID[leg]
    t0 = time.monotonic()
    for attempt in range(1, attempts + 1):
        bar = None
        try:
            if progress:
                from tqdm import tqdm
                bar = tqdm(total=image.length, unit="B", unit_scale=True, desc=leg, file=sys.stderr, leave=False)
            with LegClient(bus, node, margin_s=margin_s) as lc:
                lc.update(image, leg, after_block=after_block, progress=bar)
            break
        except FlashError as e:
            lost, silent = session_lost(e), no_answer_before_erase(e)
            if attempt == attempts or not (lost or silent):
                return str(e) + (f" (attempt {attempt} of {attempts})" if attempt > 1 else "")
            if lost:
                print(f"  {leg}: the leg lost the session ({e}); its image is erased, so the update "
                      f"starts again (attempt {attempt + 1} of {attempts})", flush=True)
            else:
                print(f"  {leg}: the leg did not answer in time ({e}); nothing is erased, so the update "
                      f"starts again (attempt {attempt + 1} of {attempts})", flush=True)
            wait_s = _restart_wait_s(margin_s)
            if not _answers(bus, node, margin_s, wait_s):
                return f"{e}; the leg did not answer again within {wait_s:g} s"
        finally:
            if bar is not None:
                bar.close()
    print(f"  {leg}: {image.length} bytes in {time.monotonic() - t0:.2f} s")
    return ""


def _restart_wait_s(margin_s: float) -> float:
    """RESTART_WAIT_S, and longer for a tester that asked for a wider margin (a slow host):
    two of its reads' P2 + margin more."""
    return RESTART_WAIT_S + 2 * max(0.0, margin_s - TESTER_MARGIN_S)


def _answers(bus: Bus, node: int, margin_s: float, wait_s: float = RESTART_WAIT_S) -> bool:
    """Wait up to wait_s for the leg to answer a read of its node id (a leg that was reset or
    powered again needs its bootloader's start)."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            with LegClient(bus, node, margin_s=margin_s) as lc:
                lc.read(lc.c.WN_UDS_DID_NODE)
            return True
        except FlashError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.1)


def main(argv: Optional[list[str]] = None) -> int:
    ap = _parser()
    try:
        a = ap.parse_args(argv)
    except SystemExit as e:  # argparse: 2 on a usage error, 0 for --help
        return int(e.code or 0)
    try:
        return {"info": cmd_info, "write": cmd_write, "rig": cmd_rig}[a.cmd](a)
    except KeyboardInterrupt:
        if a.cmd == "rig":
            return 0
        print("walknet-flash: interrupted; a leg being written stays in its bootloader (run write again)",
              file=sys.stderr)
        return 1
    except FileNotFoundError as e:  # rig --board without the images
        print(f"walknet-flash: {e}", file=sys.stderr)
        return 2
    except (OSError, can.CanError) as e:
        print(f"walknet-flash: cannot use --interface {a.interface} --channel {a.channel}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
