"""The emulated chip's memory (host_sim/walknet_sim/board/stm32.py): SRAM is mapped without
execute permission (Unicorn's stores to executable pages take a slow path), so a fetch from it
must make it executable and go on, as the chip runs code from SRAM; a fetch from the storage
pages (TIM4) faults."""
import struct

import pytest

from walknet_sim.board.stm32 import FLASH_BASE, SRAM_BASE, Board

RAM_CODE = SRAM_BASE + 0x100
RESULT = SRAM_BASE + 0x200


def board_calling(target: int) -> Board:
    # vector table: SP, reset; reset: ldr r0, =target; blx r0; ldr r1, =RESULT; str r2, [r1]; b .
    code = bytes.fromhex("0248" "8047" "0249" "0a60" "fee7" "00bf") + struct.pack("<II", target | 1, RESULT)
    image = struct.pack("<II", SRAM_BASE + 0x4000, FLASH_BASE + 0x100 + 1)
    b = Board([(FLASH_BASE, image), (FLASH_BASE + 0x100, code)], name="mem")
    b.exact_budget = True    # no SysTick in this program: each run ends by its cycle count
    return b


def test_code_in_sram_runs():
    b = board_calling(RAM_CODE)
    b.uc.mem_write(RAM_CODE, bytes.fromhex("2a22" "7047"))   # movs r2, #42; bx lr
    b.run_until(1)
    assert b.read_word(RESULT) == 42
    assert b.last_hang == "no SysTick read for the granted time"   # then the `b .` at the end


def test_a_fetch_from_a_storage_page_faults():
    b = board_calling(0x40000800)                                 # TIM4
    b.run_until(1)
    assert b.read_word(RESULT) == 0
    assert b.last_hang.startswith("fault") and "0x40000800" in b.last_hang


def test_the_register_images_answer_what_the_models_answer(monkeypatch):
    """The bxCAN and GPIO registers read from their C images (mmio_image.c): a checking read in
    Python in its place compares every word served from an image with the model's read()
    over a walk with bus traffic, a babbling sender (FIFO overruns), a bus-off and a reset."""
    import ctypes

    from walknet_sim.board import network, stm32
    from walknet_sim.board.stm32 import MMIO_READ_CFUNC, _MmioImage
    from walknet_sim.firmware import Firmware

    if not stm32._IMAGE_READ and not stm32._mmio_image_lib():
        pytest.skip("build/host/libwnmmio.so missing: make host")
    images: dict[int, object] = {}
    seen = {"image": 0, "filled": 0, "wrong": []}

    def checking_read(_h, off, size, ud):
        img = ctypes.cast(ud, ctypes.POINTER(_MmioImage)).contents
        i = off >> 2
        if not img.valid[i]:
            seen["filled"] += 1
            return img.fallback(_h, off, size, ud)
        seen["image"] += 1
        want = images[ud].read(off & ~3) & 0xFFFFFFFF
        if img.word[i] != want:
            seen["wrong"].append((hex(off), hex(img.word[i]), hex(want)))
        return (img.word[i] >> (8 * (off & 3))) & ((1 << (8 * size)) - 1)

    check = MMIO_READ_CFUNC(checking_read)
    monkeypatch.setattr(stm32, "_IMAGE_READ", (check, None))
    with network.BoardNetwork(Firmware(), channel="t-image") as net:
        for nb in net.nodes.values():
            for img, model in nb.board._images:
                images[ctypes.addressof(img)] = model
        q = [[0, int(0.3 * 65536), int(-1.2 * 65536)]] * 6
        for k in range(60):
            if k == 10:
                net.wire.inject_tx_errors("L1", 32)
            if k == 20:
                net.outside.queue.extend(network.Frame(0x17, bytes([1, 0xB0, 4])) for _ in range(12))
            if k == 30:
                net.nodes["R2"].reset(10 * k)
            net.tick_q16(10 * k, q, [k % 7 != 0] * 6, walk=True, speed=0.1)
    assert not seen["wrong"], seen["wrong"][:5]
    assert seen["image"] > seen["filled"] > 0
