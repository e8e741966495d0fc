"""Negative cases of the update (issue 8): each gets its negative response (NRC of uds_ids.h)
and leaves the leg as it was (application still valid and running, no flash operation) or
safely invalid (in its bootloader, reported invalid, never started) - never half-valid."""
import dataclasses
import time

import pytest

from walknet_sim import protocol
from walknet_sim.flash import image
from walknet_sim.flash.client import FlashError, HeartbeatWatch

from flashkit import C, HW, NEW_VERSION, OLD_VERSION, as_flashed, client, flash, lock_out

LEG = "L3"


def nrc_of(fn, *a):
    with pytest.raises(FlashError) as e:
        fn(*a)
    return e.value.nrc


def as_it_was(rig, bus, old_image, ops_before):
    assert rig.flash_ops(LEG) == ops_before, "flash was touched"
    assert rig.app_region(LEG, len(old_image)) == old_image


def safely_invalid(rig, bus):
    """Reset: the leg stays in its bootloader, says why, and sends no heartbeat."""
    watch = HeartbeatWatch(bus, LEG)
    try:
        with client(bus, LEG) as lc:
            lc.reset()
            time.sleep(0.35)
            info = lc.info()
        assert info.running == C.WN_UDS_RUNNING_BOOTLOADER and info.app_status != C.WN_IMAGE_OK
        assert watch.q.empty(), "an invalid application started"
    finally:
        watch.close()
    return info


def programming(lc):
    lc.programming_session()
    lc.unlock()


def test_other_hardware_refused_by_tool_and_bootloader(rig, bus, old_image, tmp_path):
    other = image.parse(image.synthetic(2048, NEW_VERSION, HW + 1, seed=3))
    ops = rig.flash_ops(LEG)
    with client(bus, LEG) as lc:
        with pytest.raises(FlashError, match="hardware id"):
            lc.update(other, LEG)
        as_it_was(rig, bus, old_image, ops)
        assert lc.info().running == C.WN_UDS_RUNNING_APPLICATION  # refused before the session
        programming(lc)
        assert nrc_of(lc.erase, other) == C.WN_UDS_NRC_REQUEST_OUT_OF_RANGE
    as_it_was(rig, bus, old_image, ops)
    # The command line says so and its exit code too.
    p = tmp_path / "other.bin"
    p.write_bytes(other.data)
    assert flash(rig, p, legs=LEG) == 1


def test_wrong_leg_refused_by_tool_and_bootloader(rig, bus, old_image, new_image_file):
    img = image.parse(new_image_file.read_bytes())
    ops = rig.flash_ops(LEG)
    with client(bus, LEG) as lc:
        lc.node = 4  # the tool expects R1 but talks to L3's ids: the identity check refuses
        with pytest.raises(FlashError, match="node"):
            lc.check_identity(img)
        lc.node = 3
        programming(lc)
        lc.node = 4  # a raw erase naming another node id: refused before any operation
        assert nrc_of(lc.erase, img) == C.WN_UDS_NRC_REQUEST_OUT_OF_RANGE
    as_it_was(rig, bus, old_image, ops)


def test_corrupt_image_checked_invalid(rig, bus, new_image_file):
    """A download that differs from the header given at erase (bypassing the file check):
    the check routine finds the CRC wrong, the state never becomes VALID."""
    img = image.parse(new_image_file.read_bytes())
    bad = bytearray(img.data)
    bad[-100] ^= 0x40
    bad_img = dataclasses.replace(img, data=bytes(bad))
    with client(bus, LEG) as lc:
        programming(lc)
        lc.erase(bad_img)
        lc.download(bad_img)
        with pytest.raises(FlashError, match="BAD_CRC"):
            lc.check()
        assert int.from_bytes(lc.read(C.WN_UDS_DID_APP_STATUS)[4:], "big") != C.WN_IMAGE_OK
    safely_invalid(rig, bus)
    assert flash(rig, new_image_file, legs=LEG) == 0


def test_truncated_download_checked_invalid(rig, bus, new_image_file):
    """Fewer bytes than the header says: refused at the end of the download or by the check."""
    img = image.parse(new_image_file.read_bytes())
    short = dataclasses.replace(img, data=img.data[:2048], length=2048)
    with client(bus, LEG) as lc:
        programming(lc)
        lc.erase(img)  # the header announces the full length
        with pytest.raises(FlashError) as e:
            lc.download(short)
            lc.check()
        assert e.value.nrc is not None or "check" in e.value.step
    info = safely_invalid(rig, bus)
    assert info.app_status != C.WN_IMAGE_OK


def test_wrong_keys_then_lockout(rig, bus, old_image):
    ops = rig.flash_ops(LEG)
    codes = []
    with client(bus, LEG) as lc:
        lc.programming_session()
        for _ in range(C.WN_UDS_SA_MAX_ATTEMPTS):
            seed = lc.client.request_seed(1).service_data.seed
            assert len(seed) == 4
            wrong = bytes(b ^ 0xFF for b in lc.client.config["security_algo"](1, seed))
            codes.append(nrc_of(lc._do, "send key", lc.client.send_key, 2, wrong))
        codes.append(nrc_of(lc._do, "request seed", lc.client.request_seed, 1))
        # Locked: the erase is refused too, with nothing touched.
        img = image.parse(image.synthetic(2048, NEW_VERSION, HW, seed=5))
        assert nrc_of(lc.erase, img) == C.WN_UDS_NRC_SECURITY_ACCESS_DENIED
    assert codes == [C.WN_UDS_NRC_INVALID_KEY] * (C.WN_UDS_SA_MAX_ATTEMPTS - 1) + \
        [C.WN_UDS_NRC_EXCEEDED_ATTEMPTS, C.WN_UDS_NRC_TIME_DELAY_NOT_EXPIRED]
    assert rig.flash_ops(LEG) == ops
    assert rig.app_region(LEG, len(old_image)) == old_image


def _start_download(lc, img):
    import udsoncan
    programming(lc)
    lc.erase(img)
    loc = udsoncan.MemoryLocation(address=C.WN_APP_BASE, memorysize=img.length, address_format=32,
                                  memorysize_format=32)
    lc._do("request download", lc.client.request_download, loc)


def test_wrong_block_counter(rig, bus, new_image_file):
    img = image.parse(new_image_file.read_bytes())
    with client(bus, LEG) as lc:
        _start_download(lc, img)
        ops = rig.flash_ops(LEG)
        code = nrc_of(lc._do, "transfer", lc.client.transfer_data, 2, img.data[:C.WN_UDS_TRANSFER_DATA_BYTES])
        assert code == C.WN_UDS_NRC_WRONG_BLOCK_SEQUENCE_COUNTER
        assert rig.flash_ops(LEG) == ops, "a block with the wrong counter was written"
    safely_invalid(rig, bus)


def test_repeated_block_acknowledged_not_written_twice(rig, bus, new_image_file):
    raw = new_image_file.read_bytes()
    img = image.parse(raw)
    n = C.WN_UDS_TRANSFER_DATA_BYTES
    blocks = [img.data[i:i + n] for i in range(0, img.length, n)]
    with client(bus, LEG) as lc:
        _start_download(lc, img)
        lc._do("block 1", lc.client.transfer_data, 1, blocks[0])
        ops = rig.flash_ops(LEG)
        r = lc._do("block 1 again", lc.client.transfer_data, 1, blocks[0])  # its response was "lost"
        assert r.service_data.sequence_number_echo == 1
        assert rig.flash_ops(LEG) == ops, "the repeated block was written again"
        for k, b in enumerate(blocks[1:], start=2):
            lc._do(f"block {k}", lc.client.transfer_data, k & 0xFF, b)
        lc._do("exit", lc.client.request_transfer_exit)
        lc.check()
    assert rig.app_region(LEG, len(raw)) == as_flashed(raw)


def test_lost_transfer_response_repeated_by_the_tool_written_once(rig, bus, new_image_file):
    """The positive response to block 2 is lost on the wire: the tool times out, sends block 2
    again with the same counter, the leg acknowledges it without a second write, and the update
    completes with the image exactly in flash."""
    raw = new_image_file.read_bytes()
    img = image.parse(raw)
    resp_id = C.WN_UDS_RESP_BASE + protocol.NODE_ID[LEG]
    lost = []

    def drop(name, can_id, data):  # the single frame 76 02 (block 2's positive response), once
        if name == LEG and can_id == resp_id and data[:3] == bytes([0x02, C.WN_UDS_SID_TRANSFER_DATA + 0x40, 2]) \
                and not lost:
            lost.append(rig.flash_ops(LEG))
            return True
        return False

    with client(bus, LEG) as lc:
        programming(lc)
        lc.erase(img)
        rig.drop_tx = drop
        lc.download(img)
        rig.drop_tx = None
        ops_after_download = rig.flash_ops(LEG)
        lc.check()
    assert lost, "the response was never dropped: the test did not test anything"
    assert lc.retries == 1
    # the operations after the dropped response are those of the remaining blocks only: the
    # repeat of block 2 programmed nothing
    remaining = img.length - 2 * C.WN_UDS_TRANSFER_DATA_BYTES
    assert ops_after_download - lost[0] == remaining // C.WN_FLASH_PROGRAM_UNIT
    assert rig.app_region(LEG, len(raw)) == as_flashed(raw)


def test_one_leg_fails_the_others_are_updated(rig, bus, new_image_file, old_image, capsys):
    """walknet-flash write --legs all with L2 locked out by wrong keys: L2 is listed with the
    step and the NRC by name, reset into its old application (nothing was erased), every other
    leg is updated, the exit code is 1."""
    raw = new_image_file.read_bytes()
    lock_out(bus, "L2")
    assert flash(rig, new_image_file) == 1
    out = capsys.readouterr()
    assert "L2: FAILED: security access: refused with TIME_DELAY_NOT_EXPIRED (0x37)" in out.out
    assert "1 of 6 legs failed: L2" in out.err
    for leg in ("L1", "L3", "R1", "R2", "R3"):
        assert f"{leg}: updated to 2.3.0" in out.out
        assert rig.app_region(leg, len(raw)) == as_flashed(raw)
    assert rig.app_region("L2", len(old_image)) == old_image
    assert rig.wait_until(lambda: rig.mode("L2") == "application")
    with client(bus, "L2") as lc:
        assert lc.info().app_version == OLD_VERSION
