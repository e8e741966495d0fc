"""The emulated chip's memory (host_sim/walknet_sim/board/stm32.py): SRAM is mapped without
execute permission (Unicorn's stores to executable pages take a slow path), so a fetch from it
must make it executable and go on, as the chip runs code from SRAM; a fetch from the storage
pages (TIM4) faults."""
import struct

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
