"""Power cut at every kind of point of an update, and the client killed mid-transfer (issue 8):
after power-on the bootloader still answers, the application is reported invalid and never
starts (no heartbeat, the leg stays in its bootloader), and a second walknet-flash write
succeeds. The host leg's flash model cuts the power at the (n + 1)-th flash operation (an erase
of one page or a program of one half-word, boot_host.h): a cut erase leaves its page half
erased, a cut program leaves its half-word unwritten. A session lost half-way (the leg reset,
or its S3 timer run out) is started again by walknet-flash itself."""
import time

import pytest

from walknet_sim.flash import cli, image
from walknet_sim.flash import client as flash_client
from walknet_sim.flash.client import RESTART_WAIT_S, Bus, FlashError, HeartbeatWatch

from flashkit import C, as_flashed, client, flash, lock_out

LEG = "R2"


class Stop(Exception):
    """The client stops (killed) after a block."""


def assert_safely_invalid(rig, bus):
    """Powered again, the leg answers from its bootloader, says its application is not valid,
    and does not start it (no heartbeat)."""
    rig.power_on(LEG)
    watch = HeartbeatWatch(bus, LEG)
    try:
        with client(bus, LEG) as lc:
            info = lc.info()
        assert info.running == C.WN_UDS_RUNNING_BOOTLOADER
        assert info.app_status != C.WN_IMAGE_OK, "half-written application reported valid"
        assert rig.mode(LEG) == "bootloader"
        time.sleep(0.35)  # more than three heartbeat cycles
        assert watch.q.empty(), "the half-written application started"
    finally:
        watch.close()


def attempt(rig, bus, raw, after_block=None, before=None):
    """One update of LEG through the client that walknet-flash uses, expected to fail."""
    img = image.parse(raw)
    with client(bus, LEG) as lc:
        if before is not None:
            before(lc)
        with pytest.raises((FlashError, Stop)):
            lc.update(img, LEG, after_block=after_block, heartbeat_wait_s=0.5)


def second_write_succeeds(rig, path, raw):
    assert flash(rig, path, legs=LEG) == 0
    assert rig.app_region(LEG, len(raw)) == as_flashed(raw)
    assert rig.mode(LEG) == "application"


def test_cut_during_erase(rig, bus, new_image_file):
    raw = new_image_file.read_bytes()
    # Identity, session and security do no flash operation: the 4th one is inside the erase
    # (the state word is invalidated first, two half-words, then the pages).
    attempt(rig, bus, raw, before=lambda lc: rig.cut_power_after(LEG, 3))
    assert rig.mode(LEG) == "dead"
    assert_safely_invalid(rig, bus)
    second_write_succeeds(rig, new_image_file, raw)


@pytest.mark.parametrize("where", ["mid_page", "between_blocks", "before_check"])
def test_cut_during_download(rig, bus, new_image_file, where):
    raw = new_image_file.read_bytes()
    n_blocks = -(-len(raw) // C.WN_UDS_TRANSFER_DATA_BYTES)

    def after_block(k, done):
        if where == "mid_page" and k == 1:
            rig.cut_power_after(LEG, C.WN_FLASH_PAGE_SIZE // C.WN_FLASH_PROGRAM_UNIT // 2)  # half of block 2
        elif where == "between_blocks" and k == 2:
            rig.cut_power_after(LEG, 0)  # block 3 never gets its first half-word
        elif where == "before_check" and k == n_blocks:
            rig.cut_power_after(LEG, 0)  # the check's VALID write is the next operation
    ops0 = rig.flash_ops(LEG)
    attempt(rig, bus, raw, after_block=after_block)
    assert rig.mode(LEG) == "dead"
    assert rig.flash_ops(LEG) > ops0
    assert_safely_invalid(rig, bus)
    second_write_succeeds(rig, new_image_file, raw)


def test_client_killed_mid_transfer(rig, new_image_file):
    """The tester stops after two blocks and its bus goes away (a killed walknet-flash, an
    unplugged adapter): the leg stays in its bootloader, invalid, and write succeeds again."""
    raw = new_image_file.read_bytes()

    def after_block(k, done):
        if k == 2:
            raise Stop()
    with Bus("virtual", rig.channel) as b:
        attempt(rig, b, raw, after_block=after_block)
    ops = rig.flash_ops(LEG)
    time.sleep(0.2)
    assert rig.flash_ops(LEG) == ops, "the leg wrote without a tester"
    assert rig.mode(LEG) == "bootloader"
    with Bus("virtual", rig.channel) as b:
        with client(b, LEG) as lc:
            info = lc.info()
    assert info.running == C.WN_UDS_RUNNING_BOOTLOADER and info.app_status != C.WN_IMAGE_OK
    second_write_succeeds(rig, new_image_file, raw)


def _reset_once_after_block(rig, how):
    """after_block for _write_one: after block 2 of the first attempt only, the leg loses its
    session: reset (powered again while alive) or its S3 timer runs out (the tester silent)."""
    fired = []

    def after_block(k, done):
        if k == 2 and not fired:
            fired.append(k)
            if how == "reset":
                rig.power_on(LEG)
            else:
                time.sleep(C.WN_UDS_S3_MS / 1000 + 0.4)
    return after_block, fired


@pytest.mark.parametrize("how", ["reset", "s3"])
def test_lost_session_update_started_again(rig, bus, new_image_file, capsys, how):
    """The leg loses the session in the middle of the download (reset, or 5 s without a request):
    its bootloader answers the next block with NOT_SUPPORTED_IN_SESSION; walknet-flash starts
    the update again from the identity check, and the image in flash is exact."""
    raw = new_image_file.read_bytes()
    after_block, fired = _reset_once_after_block(rig, how)
    why = cli._write_one(bus, image.load(new_image_file), LEG, progress=False, after_block=after_block)
    out = capsys.readouterr().out
    assert fired and why == "", why
    assert (f"{LEG}: the leg lost the session (transfer data block 3 (counter 0x03, offset "
            f"{2 * C.WN_UDS_TRANSFER_DATA_BYTES}): refused with NOT_SUPPORTED_IN_SESSION (0x7F))") in out
    assert "attempt 2 of 2" in out
    assert rig.app_region(LEG, len(raw)) == as_flashed(raw)
    assert rig.wait_until(lambda: rig.mode(LEG) == "application")


def test_tester_present_keeps_the_session_of_a_slow_tester(rig, bus, new_image_file, capsys):
    """What walknet-flash write runs beside the update: TesterPresent on its own schedule. The
    tester is held up for longer than the leg's S3 after block 2 (a loaded host), and again
    after block 4; the session holds, the update completes in its first attempt."""
    raw = new_image_file.read_bytes()
    s3 = C.WN_UDS_S3_MS / 1000

    def after_block(k, done):
        if k in (2, 4):
            time.sleep(s3 + 0.4)
    present = flash_client.TesterPresent(bus).start()
    try:
        why = cli._write_one(bus, image.load(new_image_file), LEG, progress=False, after_block=after_block,
                             attempts=1)
    finally:
        present.stop()
    assert why == "", why
    assert "lost the session" not in capsys.readouterr().out
    assert present.sent >= 2 * s3 / present.period - 1
    assert rig.app_region(LEG, len(raw)) == as_flashed(raw)
    # on the bus: single frames to the functional id, suppressed positive response, padded
    tp = [r for r in rig.frames if r.sender == "tester" and r.can_id == C.WN_UDS_FUNCTIONAL_ID]
    assert tp and all(r.data == bytes([2, 0x3E, 0x80]) + bytes([C.WN_ISOTP_PADDING]) * 5 for r in tp)
    # and no leg answered them
    assert not [r for r in rig.frames if r.sender != "tester" and r.data[:3] == bytes([2, 0x7E, 0x00])]


def test_no_answer_before_the_erase_is_started_again(rig, bus, new_image_file, capsys):
    """The leg's answer to the first identity read is lost (a leg, or a loaded tester, too
    slow for P2): nothing is erased yet, so walknet-flash starts again from the identity check
    and the update completes; a refusal before the erase stays final (the lock-out test)."""
    raw = new_image_file.read_bytes()
    resp = C.WN_UDS_RESP_BASE + 5  # R2
    dropped = []

    def drop(name, can_id, data):
        if name == LEG and can_id == resp and not dropped:
            dropped.append(data)
            return True
        return False
    rig.drop_tx = drop
    why = cli._write_one(bus, image.load(new_image_file), LEG, progress=False)
    out = capsys.readouterr().out
    assert dropped and why == "", why
    assert f"{LEG}: the leg did not answer in time (read 0xFD00: no response (timeout)); nothing is erased" in out
    assert "attempt 2 of 2" in out
    assert rig.app_region(LEG, len(raw)) == as_flashed(raw)


def test_lost_session_with_one_attempt_is_a_failure(rig, bus, new_image_file):
    """--attempts 1: the same reset ends the leg's update with the step and the NRC; the leg
    stays in its bootloader with its image invalid (the next write completes it)."""
    after_block, _ = _reset_once_after_block(rig, "reset")
    why = cli._write_one(bus, image.load(new_image_file), LEG, progress=False, after_block=after_block, attempts=1)
    assert why.startswith("transfer data block 3") and "NOT_SUPPORTED_IN_SESSION (0x7F)" in why
    with client(bus, LEG) as lc:
        info = lc.info()
    assert info.running == C.WN_UDS_RUNNING_BOOTLOADER and info.app_status != C.WN_IMAGE_OK


def test_leg_that_does_not_answer_again_is_a_failure(rig, bus, new_image_file):
    """The power is cut in the middle of the download and does not come back: the tool waits
    RESTART_WAIT_S for the leg and then reports it failed, saying so."""
    def after_block(k, done):
        if k == 2:
            rig.cut_power_after(LEG, 0)
    t0 = time.monotonic()
    why = cli._write_one(bus, image.load(new_image_file), LEG, progress=False, after_block=after_block)
    assert why.startswith("transfer data block 3") and "no response" in why
    assert f"the leg did not answer again within {RESTART_WAIT_S:g} s" in why
    assert time.monotonic() - t0 >= RESTART_WAIT_S
    assert rig.mode(LEG) == "dead"


def test_refusal_is_not_started_again(rig, bus, new_image_file, capsys):
    """A refusal before the erase (here: security locked out by wrong keys) is final: one
    attempt, the NRC named, nothing erased, the old application running again."""
    lock_out(bus, LEG)
    why = cli._write_one(bus, image.load(new_image_file), LEG, progress=False)
    assert why == "security access: refused with TIME_DELAY_NOT_EXPIRED (0x37)"
    assert "lost the session" not in capsys.readouterr().out
    assert rig.wait_until(lambda: rig.mode(LEG) == "application")
