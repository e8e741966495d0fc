"""Helpers of the walknet-flash proofs (a module with its own name, so that test files can
import it whatever other conftest.py pytest loaded first)."""
import pytest

from walknet_sim.flash import cli
from walknet_sim import protocol
from walknet_sim.flash.client import FlashError, LegClient
from walknet_sim.flash.contract import constants

C = constants()
HW = C.WN_HW_ID_HOST_MODEL
OLD_VERSION = 0x010000
NEW_VERSION = 0x020300


def flash(rig, path, legs="all", extra=()):
    """walknet-flash write, as a user runs it; its exit code."""
    return cli.main(["write", str(path), "--legs", legs, "--interface", "virtual", "--channel", rig.channel,
                     "--no-progress", *extra])


def client(bus, leg):
    return LegClient(bus, protocol.NODE_ID[leg])


def as_flashed(raw: bytes) -> bytes:
    """The image as it must be in flash after a passed check: state = VALID."""
    h = C.WN_IMAGE_HEADER_OFFSET + C.HEADER_FIELDS["state"][0]
    return raw[:h] + C.WN_IMAGE_STATE_VALID.to_bytes(4, "little") + raw[h + 4:]


def lock_out(bus, leg):
    """Wrong keys (each one refused) until the leg's security access is locked out."""
    with client(bus, leg) as lc:
        lc.programming_session()
        for _ in range(C.WN_UDS_SA_MAX_ATTEMPTS):
            lc.client.request_seed(1)
            with pytest.raises(FlashError):
                lc._do("send key", lc.client.send_key, 2, b"\0\0\0\0")
