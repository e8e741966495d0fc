"""tools/bench_board.py counts every instruction the boards execute, also the code that
Unicorn translated before the counter's hook was added (the boards have booted by then):
a known loop is run once without the counter, then counted."""
import sys

from unicorn import UC_ARCH_ARM, UC_HOOK_BLOCK, UC_MODE_MCLASS, UC_MODE_THUMB, Uc

from walknet_sim import paths

sys.path.insert(0, str(paths.ROOT / "tools"))
import bench_board  # noqa: E402

BASE = 0x08000000
LOOPS = 100
# movs r2, #LOOPS / L: adds r1, #1 / subs r2, #1 / bne L / nop; the run ends after the nop
CODE = bytes([LOOPS, 0x22, 0x01, 0x31, 0x01, 0x3A, 0xFC, 0xD1, 0x00, 0xBF])
ADDRS = [BASE + i for i in range(0, len(CODE), 2)]
END = BASE + len(CODE)
EXECUTED = 1 + 3 * LOOPS + 1


def loop_cpu() -> Uc:
    uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
    uc.mem_map(BASE, 0x1000, 5)
    uc.mem_write(BASE, CODE)
    return uc


def test_the_counter_counts_code_translated_before_it_was_installed():
    uc = loop_cpu()
    uc.emu_start(BASE | 1, END)                       # translated (and run) before counting
    counter = bench_board.InstructionCounter(uc, ADDRS)
    uc.emu_start(BASE | 1, END)
    assert counter.n == EXECUTED
    uc.emu_start(BASE | 1, END)
    assert counter.n == 2 * EXECUTED


def test_a_late_hook_alone_misses_translated_code():
    """What the counter works around: Unicorn 2.1 puts a hook only into code it translates
    afterwards, so without dropping the translated code the loop runs uncounted."""
    uc = loop_cpu()
    uc.emu_start(BASE | 1, END)
    n = [0]
    uc.hook_add(UC_HOOK_BLOCK, lambda _uc, _a, size, _ud: n.__setitem__(0, n[0] + size // 2))
    uc.emu_start(BASE | 1, END)
    assert n[0] < EXECUTED
