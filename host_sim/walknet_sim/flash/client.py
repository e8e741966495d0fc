"""The tester side of the update protocol: one ISO-TP stack and one UDS client per leg.

ISO 15765-2 normal 11-bit addressing with the ids of uds_ids.h (request 0x700 + node,
response 0x708 + node), every frame padded to 8 bytes with WN_ISOTP_PADDING; the leg's flow
control (block size WN_ISOTP_BLOCK_SIZE, STmin) is obeyed by can-isotp, and our own flow
control towards the leg uses the same parameters. Timeouts: P2 / P2* of uds_ids.h plus a
tester margin (TESTER_MARGIN_S), because the tester's own latency (USB adapters, a loaded
PC, Python threads) adds to the server's; the server's timing in its session response is not
used for the same reason. All stacks of one bus read through one can.Notifier, so that the
safety sender (BODY_COMMAND) and the heartbeat watch run on the same bus at the same time.

An update of one leg (LegClient.update) is ISO 14229-1's programming sequence:
  identity (RDBI node, hw id) -> DiagnosticSessionControl programming (the application stands
  its leg and resets into the bootloader, which answers; 0x78 pending handled by udsoncan)
  -> SecurityAccess level 1 -> RoutineControl 0xFF00 erase (expected node id + the image's
  header, so the bootloader refuses before erasing) -> RequestDownload -> TransferData blocks
  -> RequestTransferExit -> RoutineControl 0xFF01 check -> ECUReset -> HEARTBEAT with the new
  FW_VERSION -> RDBI application version.
Every failure is a FlashError naming the step and the NRC (contract.nrc_name).
"""
from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

import can
import isotp
import udsoncan
from udsoncan.client import Client
from udsoncan.connections import PythonIsoTpConnection
from udsoncan.exceptions import NegativeResponseException, TimeoutException, UnexpectedResponseException, \
    InvalidResponseException

from .. import kernelbus, protocol
from .contract import constants, image_status_name, nrc_name, sa_key
from .image import Image

# udsoncan and can-isotp log every timeout and NRC; walknet-flash reports them itself (FlashError),
# so their loggers get a handler that drops the records instead of Python's last-resort stderr one.
UDS_LOGGER = "walknet-flash"
for _name in (f"UdsClient[{UDS_LOGGER}]", "isotp"):
    logging.getLogger(_name).addHandler(logging.NullHandler())

TESTER_MARGIN_S = 0.25      # added to P2 and P2* (see the module docstring)
HEARTBEAT_WAIT_S = 3.0      # reset, boot check of the image, first heartbeat (its cycle is 100 ms)
TRANSFER_ATTEMPTS = 3       # a TransferData block is sent at most this often when its response is lost
UPDATE_ATTEMPTS = 2         # walknet-flash write starts a leg's update this often when its session is lost
RESTART_WAIT_S = 3.0        # before starting again: how long the leg may take to answer (a reset, power)
TESTER_PRESENT_S = 1.0      # functional TesterPresent this often during an update (the leg's S3 is 5 s)


class FlashError(RuntimeError):
    """One leg's update or query failed; str() says at which step and why."""

    def __init__(self, step: str, reason: str, nrc: Optional[int] = None, timeout: bool = False):
        super().__init__(f"{step}: {reason}")
        self.step, self.reason, self.nrc, self.timeout = step, reason, nrc, timeout
        # set by LegClient.update: the programming session was open, and its image erased,
        # when this happened (only such an update can be lost half-way and started again)
        self.after_erase = False
        # set by LegClient.update: this happened before the erase began (nothing erased yet)
        self.before_erase = False


def session_lost(e: FlashError) -> bool:
    """Did the leg lose the session of an update under way, rather than refuse the update?

    After the erase, a leg that answers a programming service with "not in this session"
    (0x7F, 0x7E), "request sequence" (0x24) or "security access denied" (0x33) is back in its
    default session: its S3 timer ran out (the tester was silent for 5 s) or it was reset or
    powered again, and its bootloader kept nothing of the download. No answer at all is the
    same case while it starts again. Such an update can start again from the identity check;
    every other failure (a refusal, a bad image, a leg that does not start) is final."""
    c = constants()
    lost = {c.WN_UDS_NRC_NOT_SUPPORTED_IN_SESSION, c.WN_UDS_NRC_SUBFUNCTION_NOT_SUPPORTED_IN_SESSION,
            c.WN_UDS_NRC_REQUEST_SEQUENCE_ERROR, c.WN_UDS_NRC_SECURITY_ACCESS_DENIED}
    return e.after_erase and (e.timeout or e.nrc in lost)


def no_answer_before_erase(e: FlashError) -> bool:
    """Did the leg just not answer in time before anything was erased (identity, session,
    security)? A slow leg, or a loaded tester that read its answer too late: nothing has
    changed on the leg, so the update can start again from the identity check. A refusal
    (an NRC) before the erase stays final."""
    return e.before_erase and e.timeout


class _Raw(udsoncan.DidCodec):
    """A DID value as raw bytes of a known length (decoded by LegClient)."""

    def __init__(self, n: int):
        self.n = n

    def encode(self, *a):  # never written
        raise NotImplementedError

    def decode(self, payload: bytes):
        return bytes(payload)

    def __len__(self):
        return self.n


def did_lengths() -> dict[int, int]:
    c = constants()
    return {c.WN_UDS_DID_BOOT_VERSION: 4, c.WN_UDS_DID_APP_VERSION: 4, c.WN_UDS_DID_CHIP_UID: 12,
            c.WN_UDS_DID_HW_ID: 2, c.WN_UDS_DID_NODE: 2, c.WN_UDS_DID_APP_STATUS: 5, c.WN_UDS_DID_RUNNING: 1}


def version_str(v: int) -> str:
    return f"{v >> 16}.{(v >> 8) & 0xFF}.{v & 0xFF}"


def isotp_params(blocksize: Optional[int] = None, margin_s: float = 0.0) -> dict:
    """The tester's ISO-TP parameters: the leg's padding and flow control; its N_Bs / N_Cr
    waits plus margin_s, as P2 gets it (a slow adapter or an emulated bus behind wall time
    delivers a flow control late)."""
    c = constants()
    margin_ms = int(round(margin_s * 1000))
    return {
        "tx_padding": c.WN_ISOTP_PADDING,
        "tx_data_min_length": 8,
        "blocksize": c.WN_ISOTP_BLOCK_SIZE if blocksize is None else blocksize,
        "stmin": c.WN_ISOTP_STMIN_MS,
        "rx_flowcontrol_timeout": c.WN_ISOTP_N_BS_MS + margin_ms,
        "rx_consecutive_frame_timeout": c.WN_ISOTP_N_CR_MS + margin_ms,
        "max_frame_size": 4095,
        "blocking_send": True,   # P2 runs from the end of the request, not from its queuing
        "wftmax": 0,
    }


def uds_config(p2_s: Optional[float] = None, margin_s: float = TESTER_MARGIN_S) -> dict:
    c = constants()
    cfg = dict(udsoncan.configs.default_client_config)
    cfg.update({
        "p2_timeout": (c.WN_UDS_P2_MS / 1000 + margin_s) if p2_s is None else p2_s,
        "p2_star_timeout": c.WN_UDS_P2_STAR_MS / 1000 + margin_s,
        "request_timeout": None,   # each wait is bounded by P2 / P2* (0x78 restarts P2*)
        "use_server_timing": False,
        "security_algo": lambda level, seed, params=None: sa_key(seed),
        "data_identifiers": {did: _Raw(n) for did, n in did_lengths().items()},
        "exception_on_negative_response": True,
        "logger_name": UDS_LOGGER,
    })
    return cfg


class Bus:
    """One python-can bus with one Notifier that every leg's ISO-TP stack and our listeners share."""

    def __init__(self, interface: str, channel, bitrate: Optional[int] = None, bus: Optional[can.BusABC] = None):
        kw = {}
        if bitrate and interface != "virtual":
            kw["bitrate"] = bitrate
        self.bus = bus or kernelbus.without_own_echo(can.Bus(interface=interface, channel=channel, **kw), interface)
        self._owns = bus is None
        self.notifier = can.Notifier(self.bus, [], timeout=0.01)

    def send(self, msg: can.Message) -> None:
        self.bus.send(msg)

    def close(self) -> None:
        self.notifier.stop()
        if self._owns:
            self.bus.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class StandCommander:
    """Robot-level safety during an update: BODY_COMMAND with WALK=0 (stand) and SPEED=0 at the
    message's DBC cycle time, COUNTER +1 per frame, from start() until stop()."""

    def __init__(self, bus: Bus):
        db = protocol.load_dbc()
        self.msg = db.get_message_by_name("BODY_COMMAND")
        self.period = self.msg.cycle_time / 1000.0
        self.bus = bus
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="walknet-flash-stand", daemon=True)

    def _frame(self) -> can.Message:
        data = self.msg.encode({"WALK": 0, "COUNTER": self.sent & 0xF, "SPEED": 0.0})
        return can.Message(arbitration_id=self.msg.frame_id, data=data, is_extended_id=False)

    def start(self) -> "StandCommander":
        self.bus.send(self._frame())  # the first one before anything else happens
        self.sent += 1
        self._thread.start()
        return self

    def _run(self) -> None:
        nxt = time.monotonic() + self.period
        while not self._stop.wait(max(0.0, nxt - time.monotonic())):
            try:
                self.bus.send(self._frame())
                self.sent += 1
            except can.CanError:
                pass  # a full transmit queue must not end the update; the next one retries
            # after a late wake-up (a loaded machine) go on from now: never send the missed
            # frames back to back, which would overrun a leg's 3-frame receive FIFO
            nxt = max(nxt + self.period, time.monotonic())

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()


class TesterPresent:
    """Keeps every leg's non-default session alive on its own schedule, however slowly the
    tester's requests go: TesterPresent (0x3E) with suppressPosRspMsgIndicationBit, one single
    frame to the functional id (WN_UDS_FUNCTIONAL_ID) every `period` s (ISO 14229-2 S3client;
    default TESTER_PRESENT_S, well under the leg's S3 of 5 s), from start() until stop().

    A leg restarts its S3 timer only when a request has been received whole; a TransferData
    block of 1 KB is about 150 frames in flow-control rounds of 3, which on a loaded host (an
    emulated CPU beside other work) took longer than S3, and the leg fell back to its default
    session in the middle of the block. The functional single frame does not disturb a
    physical transfer under way (the leg's ISO-TP keeps the two apart, ISO 15765-2), no leg
    answers it (suppressed), and a leg in its default session ignores it."""

    def __init__(self, bus: Bus, period: Optional[float] = None):
        c = constants()
        self.period = TESTER_PRESENT_S if period is None else period
        self.bus = bus
        self.sent = 0
        data = bytes([2, c.WN_UDS_SID_TESTER_PRESENT, c.WN_UDS_SUPPRESS_POSITIVE])
        self.frame = can.Message(arbitration_id=c.WN_UDS_FUNCTIONAL_ID, is_extended_id=False,
                                 data=data + bytes([c.WN_ISOTP_PADDING]) * (8 - len(data)))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="walknet-flash-tester-present", daemon=True)

    def start(self) -> "TesterPresent":
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            try:
                self.bus.send(self.frame)
                self.sent += 1
            except can.CanError:
                pass  # a full transmit queue: the next one goes out a period later

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()


class HeartbeatWatch:
    """Collects HEARTBEAT_<leg> frames (DBC names) from the moment it is created."""

    def __init__(self, bus: Bus, leg: str):
        self.msg = protocol.load_dbc().get_message_by_name(f"HEARTBEAT_{leg}")
        self.q: queue.Queue = queue.Queue()
        self.bus = bus
        bus.notifier.add_listener(self._on)

    def _on(self, m: can.Message) -> None:
        if m.arbitration_id == self.msg.frame_id and not m.is_extended_id and len(m.data) == self.msg.length:
            self.q.put(self.msg.decode(bytes(m.data), decode_choices=False))

    def wait_version(self, fw_version: int, timeout: float) -> dict:
        """The first heartbeat with FW_VERSION == fw_version; raises FlashError after timeout."""
        end = time.monotonic() + timeout
        seen = None
        while True:
            left = end - time.monotonic()
            if left <= 0:
                got = f"the last one had FW_VERSION 0x{seen['FW_VERSION']:04X}" if seen else "none came"
                raise FlashError("heartbeat", f"no HEARTBEAT_{self.msg.name[10:]} with FW_VERSION "
                                              f"0x{fw_version:04X} within {timeout:.1f} s ({got})")
            try:
                hb = self.q.get(timeout=left)
            except queue.Empty:
                continue
            seen = hb
            if hb["FW_VERSION"] == fw_version:
                return hb

    def close(self) -> None:
        try:
            self.bus.notifier.remove_listener(self._on)
        except ValueError:
            pass


@dataclass
class LegInfo:
    node: int
    leg: Optional[int]          # 0..5, None without config
    hw_id: int
    boot_version: int
    app_version: int
    app_crc: int
    app_status: int
    running: int
    uid: bytes


def leg_name(leg_index: Optional[int]) -> str:
    return protocol.LEGS[leg_index] if leg_index is not None and 0 <= leg_index < 6 else "-"


class LegClient:
    """The UDS client of one node id (0 = unconfigured board) on a shared Bus."""

    def __init__(self, bus: Bus, node: int, p2_s: Optional[float] = None, blocksize: Optional[int] = None,
                 margin_s: float = TESTER_MARGIN_S):
        c = constants()
        self.c, self.bus, self.node = c, bus, node
        self.retries = 0  # TransferData blocks sent again after a lost response
        addr = isotp.Address(isotp.AddressingMode.Normal_11bits, txid=c.WN_UDS_REQ_BASE + node,
                             rxid=c.WN_UDS_RESP_BASE + node)
        self.stack = isotp.NotifierBasedCanStack(bus.bus, bus.notifier, address=addr,
                                                 params=isotp_params(blocksize, margin_s))
        self.conn = PythonIsoTpConnection(self.stack)
        self.client = Client(self.conn, config=uds_config(p2_s, margin_s))

    def __enter__(self):
        self.client.open()
        return self

    def __exit__(self, *exc):
        self.client.close()

    def _do(self, step: str, fn, *a, **kw):
        try:
            return fn(*a, **kw)
        except NegativeResponseException as e:
            code = e.response.code
            raise FlashError(step, f"refused with {nrc_name(code)}", code) from None
        except TimeoutException:
            raise FlashError(step, "no response (timeout)", timeout=True) from None
        except (UnexpectedResponseException, InvalidResponseException) as e:
            raise FlashError(step, f"bad response ({e})") from None
        except isotp.BlockingSendFailure:
            # a request of several frames whose flow control from the leg never came: the
            # leg does not answer, as with a timeout
            raise FlashError(step, "no response (no flow control from the leg)", timeout=True) from None
        except isotp.IsoTpError as e:  # pragma: no cover - depends on the stack's version
            raise FlashError(step, f"ISO-TP error ({e})") from None

    def read(self, did: int) -> bytes:
        r = self._do(f"read 0x{did:04X}", self.client.read_data_by_identifier, did)
        return r.service_data.values[did]

    def info(self) -> LegInfo:
        c = self.c
        node_raw = self.read(c.WN_UDS_DID_NODE)
        status = self.read(c.WN_UDS_DID_APP_STATUS)
        return LegInfo(
            node=node_raw[0], leg=None if node_raw[1] == 0xFF else node_raw[1],
            hw_id=int.from_bytes(self.read(c.WN_UDS_DID_HW_ID), "big"),
            boot_version=int.from_bytes(self.read(c.WN_UDS_DID_BOOT_VERSION), "big"),
            app_version=int.from_bytes(self.read(c.WN_UDS_DID_APP_VERSION), "big"),
            app_crc=int.from_bytes(status[:4], "big"), app_status=status[4],
            running=self.read(c.WN_UDS_DID_RUNNING)[0],
            uid=self.read(c.WN_UDS_DID_CHIP_UID))

    # The steps of an update, each usable on its own by the tests.
    def check_identity(self, image: Image) -> LegInfo:
        c = self.c
        node_raw = self.read(c.WN_UDS_DID_NODE)
        hw = int.from_bytes(self.read(c.WN_UDS_DID_HW_ID), "big")
        if node_raw[0] != self.node:
            raise FlashError("identity", f"the board on 0x{c.WN_UDS_REQ_BASE + self.node:03X} says it is node "
                                         f"{node_raw[0]}, not {self.node}: refused, nothing erased")
        if hw != image.hw_id:
            raise FlashError("identity", f"the board's hardware id is 0x{hw:04X}, the image {image.path} is "
                                         f"built for 0x{image.hw_id:04X}: refused, nothing erased")
        return LegInfo(node_raw[0], None if node_raw[1] == 0xFF else node_raw[1], hw, 0, 0, 0, 0, 0, b"")

    def programming_session(self) -> None:
        self._do("programming session", self.client.change_session, self.c.WN_UDS_SESSION_PROGRAMMING)

    def unlock(self) -> None:
        self._do("security access", self.client.unlock_security_access, 1)

    def erase(self, image: Image) -> None:
        c = self.c
        rec = bytes([self.node]) + image.header_bytes()
        self._do("erase (routine 0xFF00)", self.client.start_routine, c.WN_UDS_RID_ERASE_MEMORY, rec)

    def download(self, image: Image, after_block: Optional[Callable[[int, int], None]] = None,
                 progress=None) -> int:
        """RequestDownload, TransferData blocks, RequestTransferExit; returns the block count.
        after_block(k, offset_done) runs after each acknowledged block (tests stop a client there)."""
        c = self.c
        loc = udsoncan.MemoryLocation(address=c.WN_APP_BASE, memorysize=image.length,
                                      address_format=32, memorysize_format=32)
        r = self._do("request download", self.client.request_download, loc,
                     dfi=udsoncan.DataFormatIdentifier(compression=0, encryption=0))
        max_len = r.service_data.max_length
        if not max_len or max_len < 3:
            raise FlashError("request download", f"the leg allows blocks of {max_len} bytes")
        chunk = min(max_len - 2, c.WN_UDS_TRANSFER_DATA_BYTES)
        counter, k = 1, 0
        for off in range(0, image.length, chunk):
            block = image.data[off:off + chunk]
            step = f"transfer data block {k + 1} (counter 0x{counter:02X}, offset {off})"
            for attempt in range(TRANSFER_ATTEMPTS):
                try:
                    self._do(step, self.client.transfer_data, counter, block)
                    break
                except FlashError as e:
                    # A lost response (or a lost frame of the request) shows as a timeout: send
                    # the same block with the same counter again. The leg acknowledges a repeat
                    # of its last block without writing it twice (ISO 14229-1 14.4), so a
                    # retry is safe either way. A negative response is final.
                    if e.nrc is not None or attempt == TRANSFER_ATTEMPTS - 1:
                        raise
                    self.retries += 1
            k += 1
            counter = (counter + 1) & 0xFF  # ISO 14229-1 14.4: 0xFF wraps to 0x00
            if progress is not None:
                progress.update(len(block))
            if after_block is not None:
                after_block(k, off + len(block))
        self._do("request transfer exit", self.client.request_transfer_exit)
        return k

    def check(self) -> None:
        r = self._do("check (routine 0xFF01)", self.client.start_routine, self.c.WN_UDS_RID_CHECK_DEPENDENCIES)
        rec = r.service_data.routine_status_record or b""
        if len(rec) < 1:
            raise FlashError("check (routine 0xFF01)", "no status record in the response")
        if rec[0] != self.c.WN_IMAGE_OK:
            raise FlashError("check (routine 0xFF01)", f"the leg found the image {image_status_name(rec[0])}")

    def reset(self) -> None:
        self._do("ECU reset", self.client.ecu_reset, self.c.WN_UDS_RESET_HARD)

    def update(self, image: Image, leg: str, after_block=None, progress=None,
               heartbeat_wait_s: float = HEARTBEAT_WAIT_S) -> int:
        """The whole sequence for one leg; returns the application version it reports after.
        A FlashError from it says with after_erase whether the leg's image was already erased
        (session_lost() tells whether starting again can help)."""
        try:
            self.check_identity(image)
            self.programming_session()
        except FlashError as e:
            e.before_erase = True
            raise
        erasing = False
        try:
            self.unlock()
            erasing = True
            self.erase(image)
        except FlashError as e:
            # No answer to the erase: it may have begun (a power cut in it, a leg reset in it).
            e.after_erase = erasing and e.timeout
            e.before_erase = not erasing
            # Refused before anything was erased (security, node, hardware, length): reset the
            # leg, so that its application, still valid, runs and holds the joints again.
            if e.nrc is not None:
                try:
                    self.reset()
                except FlashError:
                    pass
            raise
        try:
            self.download(image, after_block=after_block, progress=progress)
            self.check()
        except FlashError as e:
            e.after_erase = True
            raise
        watch = HeartbeatWatch(self.bus, leg)
        try:
            self.reset()
            watch.wait_version(image.fw_version, heartbeat_wait_s)
        finally:
            watch.close()
        v = int.from_bytes(self.read(self.c.WN_UDS_DID_APP_VERSION), "big")
        if v != image.version:
            raise FlashError("version", f"the leg reports application {version_str(v)}, "
                                        f"the image is {image.version_str}")
        return v
