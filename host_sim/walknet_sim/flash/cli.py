"""walknet-flash: find and update the leg boards over any python-can interface (docs/flashing.md).

    walknet-flash info  --legs all [--interface socketcan --channel can0 --bitrate 500000]
    walknet-flash write build/stm32f103/walknet-leg.bin --legs all|L1,R2 [...]

`write` checks the image file before it talks to any leg, commands the robot to stand
(BODY_COMMAND WALK=0 at its cycle time, for the whole update), then updates the legs one after
the other; a leg that fails is listed with the reason and the others still get their update.
Exit codes: 0 every leg done, 1 some leg failed (or, for info, some leg asked for is absent),
2 usage or a bad image file (nothing sent).
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Optional

import can

from .. import protocol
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
    return ap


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
        return cmd_info(a) if a.cmd == "info" else cmd_write(a)
    except KeyboardInterrupt:
        print("walknet-flash: interrupted; a leg being written stays in its bootloader (run write again)",
              file=sys.stderr)
        return 1
    except (OSError, can.CanError) as e:
        print(f"walknet-flash: cannot use --interface {a.interface} --channel {a.channel}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
