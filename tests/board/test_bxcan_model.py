"""The bxCAN model (host_sim/walknet_sim/board/bxcan.py, canwire.py) against RM0008, and a
small register-level program (board/testprog/probe.c) running on emulated boards against it.
The leg firmware's driver is tested against the same model in test_board_walk.py."""
import random

import pytest

from walknet_sim.board import bxcan, canwire, probe
from walknet_sim.board.bxcan import BxCan, Frame


@pytest.fixture(scope="module")
def probe_elf(tmp_path_factory):
    return probe.build(tmp_path_factory.mktemp("probe"))


def run(boards, wire, ms_from, ms_to):
    for m in range(ms_from, ms_to + 1):
        for p in boards:
            p.board.run_until(m)
        wire.window(m)


def pair(probe_elf, a_fields=None, b_fields=None):
    log = []
    wire = canwire.Wire(on_frame=lambda f, s, t: log.append((s, f.can_id, t)))
    a = probe.Probe(probe_elf, "a", **{"drain": 1, **(a_fields or {})})
    b = probe.Probe(probe_elf, "b", **{"drain": 1, **(b_fields or {})})
    wire.attach("a", a.board.can)
    wire.attach("b", b.board.can)
    run([a, b], wire, 0, 0)
    return a, b, wire, log


def filters(ids):
    return {"nfilter": len(ids), **{f"filter{i}": x for i, x in enumerate(ids)}}


def test_frame_bits_match_the_standard_layout():
    # 8 data bytes of 0x55 carry no stuff bits in the data field; SOF..EOF of a standard
    # data frame without stuffing is 1+11+1+1+1+4+64+15+1+2+7 = 108 bits.
    f = Frame(0x2AA, bytes([0x55] * 8))
    assert 108 <= canwire.frame_bits(f) <= 108 + 25
    zeros = Frame(0x000, bytes(8))  # long dominant runs: many stuff bits
    assert canwire.frame_bits(zeros) > canwire.frame_bits(f)


def reference_frame_bits(f: Frame) -> int:
    """frame_bits bit by bit as ISO 11898-1 describes it: the CRC register one bit at a time,
    a stuff bit after five equal bits, which starts the next run."""
    r = "1" if f.rtr else "0"
    dlc = format(len(f.data), "04b")
    if f.extended:
        b = format(f.can_id, "029b")
        body = "0" + b[:11] + "11" + b[11:] + r + "00" + dlc
    else:
        body = "0" + format(f.can_id, "011b") + r + "00" + dlc
    body += "" if f.rtr else "".join(format(x, "08b") for x in f.data)
    crc = 0
    for c in body:
        nxt = int(c) ^ (crc >> 14)
        crc = (crc << 1) & 0x7FFF
        crc ^= 0x4599 if nxt else 0
    body += format(crc, "015b")
    stuffed, run, last = 0, 0, None
    for c in body:
        run = run + 1 if c == last else 1
        last = c
        if run == 5:
            stuffed, last, run = stuffed + 1, "1" if c == "0" else "0", 1
    return len(body) + stuffed + 10


def test_frame_bits_equal_the_bitwise_reference():
    rng = random.Random(7)
    for n in range(20000):
        ext = n % 3 == 0
        f = Frame(rng.getrandbits(29 if ext else 11), bytes(rng.choice([0, 0xFF, rng.getrandbits(8)])
                                                            for _ in range(rng.randint(0, 8))),
                  extended=ext, rtr=n % 11 == 0)
        if f.rtr:
            f = Frame(f.can_id, b"", f.extended, True)
        assert canwire.frame_bits(f) == reference_frame_bits(f), f


def test_16bit_list_filter_accepts_exactly_its_ids():
    c = BxCan()
    c.write(bxcan.FMR, 1)
    c.write(bxcan.FM1R, 1)          # bank 0: list
    c.write(bxcan.FS1R, 0)          # 16-bit
    c.write(bxcan.FB_BASE, (0x21 << 5) | ((0x17 << 5) << 16))
    c.write(bxcan.FB_BASE + 4, (0x05 << 5) | ((0x05 << 5) << 16))
    c.write(bxcan.FA1R, 1)
    c.write(bxcan.FMR, 0)
    got = {i for i in range(2048) if c.filter_match(Frame(i, b"")) is not None}
    assert got == {0x21, 0x17, 0x05}
    assert c.filter_match(Frame(0x21, b"", rtr=True)) is None    # RTR bit is part of the id
    assert c.filter_match(Frame(0x17, b""))[1] == 1               # FMI: second number of the bank


def test_32bit_mask_filter_and_priority_of_list_over_mask():
    c = BxCan()
    c.write(bxcan.FMR, 1)
    c.write(bxcan.FS1R, 0b11)       # banks 0, 1: 32-bit
    c.write(bxcan.FM1R, 0b10)       # bank 0 mask, bank 1 list
    c.write(bxcan.FB_BASE, 0x20 << 21)           # id 0x20..0x2F: mask the low 4 bits out
    c.write(bxcan.FB_BASE + 4, (0x7F0 << 21) | 6)  # compare STID[10:4], IDE and RTR
    c.write(bxcan.FB_BASE + 8, 0x23 << 21)       # bank 1 list: 0x23 exactly
    c.write(bxcan.FB_BASE + 12, 0x23 << 21)
    c.write(bxcan.FFA1R, 0b10)                   # bank 1 to FIFO 1
    c.write(bxcan.FA1R, 0b11)
    c.write(bxcan.FMR, 0)
    got = {i for i in range(2048) if c.filter_match(Frame(i, b"")) is not None}
    assert got == set(range(0x20, 0x30))
    assert c.filter_match(Frame(0x24, b"")) == (0, 0)
    assert c.filter_match(Frame(0x23, b"")) == (1, 0)      # list wins over mask (24.7.4)


def test_filter_registers_locked_while_bank_active():
    c = BxCan()
    c.write(bxcan.FMR, 1)
    c.write(bxcan.FB_BASE, 0x1234)
    c.write(bxcan.FA1R, 1)
    c.write(bxcan.FMR, 0)
    c.write(bxcan.FB_BASE, 0x5678)
    assert c.read(bxcan.FB_BASE) == 0x1234


def test_probe_transmits_in_identifier_order(probe_elf):
    a, b, wire, log = pair(probe_elf, b_fields=filters([0x30, 0x10, 0x20]))
    for i, x in enumerate((0x30, 0x10, 0x20, 0x05, 0x40, 0x11)):
        a[f"send_id{i}"] = x
    a["send_count"] = 6
    run([a, b], wire, 1, 10)
    assert [cid for _s, cid, _t in log] == [0x10, 0x20, 0x30, 0x05, 0x11, 0x40]
    assert a["txok"] == 6
    assert b.rx_ids() == [0x10, 0x20, 0x30]          # the filter list, nothing else


def test_full_fifo_counts_an_overrun(probe_elf):
    a, b, wire, log = pair(probe_elf, b_fields=dict(filters([0x10, 0x11, 0x12, 0x13]), drain=0))
    for i, x in enumerate((0x10, 0x11, 0x12, 0x13, 0x13, 0x13)):
        a[f"send_id{i}"] = x
    a["send_count"] = 5
    run([a, b], wire, 1, 5)
    cell = b.board.can
    assert len(cell.fifo[0]) == 3 and cell.stats["rx_overrun"] == 2
    assert b["fovr"] >= 1                             # the program saw FOVR0 and cleared it
    assert not cell.fovr[0]
    assert cell.fifo[0][-1][0].can_id == 0x13        # RFLM = 0: the last one overwritten
    b["drain"] = 1
    run([a, b], wire, 6, 7)
    assert b.rx_ids() == [0x10, 0x11, 0x13]


def test_bus_off_then_abom_recovery_resumes_sending(probe_elf):
    a, b, wire, log = pair(probe_elf, b_fields=filters([0x10]))
    a["send_id0"] = 0x10
    a["send_count"] = 1
    wire.inject_tx_errors("a", 32)                    # 32 x TEC += 8 = 256: bus-off
    m = 0
    while not a.board.can.boff and m < 30:            # each failed attempt: ~140 bit times
        m += 1
        run([a, b], wire, m, m)
    assert a.board.can.boff and 8 <= m <= 10
    run([a, b], wire, m + 1, m + 1)
    assert a["boff_events"] == 1 and a["last_esr"] & 4    # the program sees ESR.BOFF
    assert a["terr"] >= 1 and b["rx_count"] == 0
    # 128 x 11 recessive bits (2.8 ms at 500 kbit/s) after bus-off, ABOM brings the cell back
    # and the mailbox still pending is sent.
    run([a, b], wire, m + 2, m + 6)
    assert not a.board.can.boff and a.board.can.tec == 0
    assert b.rx_ids() == [0x10] and a["txok"] == 1


def test_watchdog_resets_a_board_whose_loop_stops(probe_elf):
    a, b, wire, log = pair(probe_elf)
    run([a, b], wire, 1, 20)
    assert a["boots"] == 1 and a.board.resets == 0
    a.board.exact_budget = True                      # a stuck loop ends by cycle count, not wall time
    a["hang"] = 1
    run([a, b], wire, 21, 60)
    assert a.board.resets == 0                       # RLR 31, PR 4: (31 + 1) * 64 / 40 kHz = 51.2 ms
    run([a, b], wire, 61, 80)
    assert a.board.resets == 1 and a.board.reset_reasons[0][1] == "IWDG"
    assert a.board.rcc.read(0x24) & (1 << 29)        # IWDGRSTF
    a["hang"] = 0
    run([a, b], wire, 81, 90)
    assert a["boots"] == 2 and a.board.resets == 1   # rebooted (RAM kept), running again
