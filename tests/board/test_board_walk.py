"""The leg board image that `make flash` writes (build/stm32f103/walknet-leg.elf + the
config pages), booted on six emulated STM32F103 boards (host_sim/walknet_sim/board/):
the driver against the bxCAN model, the watchdog, and the walk against the host build."""
import json
import subprocess

import pytest

from walknet_sim import paths, scenario
from walknet_sim.board import network
from walknet_sim.board.stm32 import load_elf_segments
from walknet_sim.firmware import LEGS, Firmware
from walknet_sim.simulation import run_scenario

BOARD = paths.BUILD / "stm32f103"
pytestmark = pytest.mark.skipif(not (BOARD / "walknet-leg.elf").exists() or not (BOARD / "config-R3.bin").exists(),
                                reason=f"{BOARD}/walknet-leg.elf or config pages missing: "
                                       f"`make BUILD={paths.BUILD} board leg-config` (make test builds them)")


@pytest.fixture(scope="module")
def fw():
    return Firmware()


def standing(net, ticks, t0=0):
    q = [[0, int(0.3 * 65536), int(-1.2 * 65536)]] * 6
    for k in range(t0, t0 + ticks):
        net.tick_q16(10 * k, q, [True] * 6, walk=True, speed=0.1)


def test_driver_programs_exactly_the_acceptance_list(fw):
    with network.BoardNetwork(fw, channel="t-filters") as net:
        for leg in LEGS:
            cell = net.nodes[leg].board.can
            node = fw.node(leg)
            want = {int(node.node.accept[i]) for i in range(node.node.accept_count)}
            # and the application's UDS server (issue 8): 0x700 + node, functional 0x7DF
            want |= {0x700 + int(node.node.node_id), 0x7DF}
            got = {i for i in range(2048) if cell.filter_match(network.Frame(i, b"")) is not None}
            assert got == want, leg
            assert cell.btr & 0x03FF03FF == 0x00050008      # 500 kbit/s at 36 MHz, 87.5 %
            assert cell.mcr & 0x40 and not cell.mcr & 0x04   # ABOM on, TXFP = 0


def test_frames_leave_in_identifier_order_and_none_is_lost(fw):
    with network.BoardNetwork(fw, channel="t-order") as net:
        standing(net, 30)
        ids = [m.arbitration_id for m in net.sniffer.frames]
        stats = [net.nodes[leg].board.can.stats for leg in LEGS]
    # within one tick's burst (the boards all send at their control tick) the bus carries
    # the LEG_STATE frames by identifier: L1 0x21 before R3 0x26
    bursts = [ids[i:i + 6] for i in range(len(ids) - 6) if ids[i] == 0x21]
    assert bursts and all(b == [0x21, 0x22, 0x23, 0x24, 0x25, 0x26] for b in bursts[:10])
    assert all(s["rx_overrun"] == 0 and s["tx_err"] == 0 for s in stats)
    assert all(s["tx_ok"] > 30 for s in stats)


def test_watchdog_resets_a_stuck_board_and_it_rejoins(fw):
    elf = BOARD / "walknet-leg.elf"
    nm = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    step = next(int(l.split()[0], 16) for l in nm.splitlines() if l.split()[-1] == "wn_node_step")
    with network.BoardNetwork(fw, channel="t-wdg") as net:
        standing(net, 20)
        r2 = net.nodes["R2"].board
        r2.exact_budget = True                        # the stuck loop ends by cycle count
        saved = bytes(r2.uc.mem_read(step, 2))
        r2.uc.mem_write(step, b"\xfe\xe7")          # `b .` at wn_node_step: the loop stops
        r2.uc.ctl_remove_cache(step, step + 2)

        def repair(b, _why):                          # the fault is gone with the reset, before the
            b.uc.mem_write(step, saved)               # bootloader checks the application's CRC
            b.uc.ctl_remove_cache(step, step + 2)
        r2.on_reset.append(repair)
        standing(net, 4, 20)
        assert r2.resets == 0
        standing(net, 4, 24)                          # > 51.2 ms without a kick
        assert r2.resets >= 1 and r2.reset_reasons[0][1] == "IWDG"
        n0 = len(net.sniffer.frames)
        standing(net, 110, 28)                        # past the board's first BOARD_DIAGNOSTICS (1 s)
        after = [m for m in net.sniffer.frames[n0:]]
        assert r2.resets == 1
        assert [m.arbitration_id for m in after].count(0x25) >= 100   # R2's LEG_STATE is back
        diag = [m for m in after if m.arbitration_id == 0x65]         # BOARD_DIAGNOSTICS_R2
        assert diag, "R2 sent no BOARD_DIAGNOSTICS after its reset"
        dec = net.body.db.decode_message(0x65, diag[0].data, decode_choices=False)
        assert dec["RESET_CAUSE"] == 2, dec                           # "watchdog" (DBC value table)


def test_emulated_boards_walk_like_the_host_build(tmp_path):
    base = {"duration_s": 3.0, "output": {"video": False}, "timing": {"mode": "lockstep"}}  # bit for bit: one tick for all
    host = run_scenario(scenario.from_dict(base), tmp_path / "host", pictures=False)
    board = run_scenario(scenario.from_dict({**base, "firmware": {"backend": "board"}}), tmp_path / "board",
                         pictures=False)
    assert board["error"] is None and board["falls"] == 0
    # the plain host library has exact sensors: the boards' 12-bit ADC and 1 us servo steps
    # move the walk a little (same within a step per leg in 3 s; exactly the same as the
    # host with board_io: test_board_compare.py)
    assert all(abs(board["steps_per_leg"][leg] - host["steps_per_leg"][leg]) <= 1 for leg in LEGS)
    assert sum(board["steps_per_leg"].values()) >= 18
    assert abs(board["mean_swing_duration_s"] - host["mean_swing_duration_s"]) <= 0.02
    assert abs(board["mean_stance_duration_s"] - host["mean_stance_duration_s"]) <= 0.03
    assert abs(board["body_distance_m"] - host["body_distance_m"]) <= 0.02
    for leg in LEGS:
        c = board["node_counters"][leg]
        assert c["rx_overrun"] == 0 and c["resets"] == 0 and c["tx_ok"] > 250
    assert json.loads((tmp_path / "board" / "scenario.json").read_text())["firmware"]["backend"] == "board"


def board_diag(net, leg, since=0):
    fid = 0x60 | (LEGS.index(leg) + 1)
    return [net.body.db.decode_message(fid, m.data, decode_choices=False)
            for m in net.sniffer.frames[since:] if m.arbitration_id == fid]


def test_bus_off_is_recovered_counted_and_the_leg_sends_again(fw):
    with network.BoardNetwork(fw, channel="t-boff") as net:
        standing(net, 10)
        net.wire.inject_tx_errors("L1", 32)           # a broken transceiver: 32 x TEC += 8
        standing(net, 2, 10)
        cell = net.nodes["L1"].board.can
        assert cell.stats["bus_off"] == 1
        n0 = len(net.sniffer.frames)
        standing(net, 100, 12)                        # ABOM recovers; past the board's 1 s report
        assert not cell.boff and cell.tec < 96
        assert [m.arbitration_id for m in net.sniffer.frames[n0:]].count(0x21) >= 95   # L1 is back
        d = board_diag(net, "L1")
        assert d and d[-1]["CAN_BUS_OFF"] == 1 and d[-1]["CAN_ERROR_PASSIVE"] >= 1
        assert not board_diag(net, "L2")              # the others saw nothing to report


def test_a_full_fifo_is_counted_by_the_driver(fw):
    with network.BoardNetwork(fw, channel="t-ovr") as net:
        standing(net, 10)
        # a babbling outside node: 12 frames of one id back to back (about 4 end in every ms,
        # all in the one FIFO that id is filtered to, 3 mailboxes deep)
        net.outside.queue.extend(network.Frame(0x17, bytes([1, 0xB0, 4])) for _ in range(12))
        standing(net, 100, 10)
        for leg in LEGS:
            assert net.nodes[leg].board.can.stats["rx_overrun"] >= 1, leg
            d = board_diag(net, leg)
            assert d and d[-1]["CAN_RX_OVERRUNS"] >= 1, leg


def test_a_reset_board_boots_again_and_says_why(fw):
    with network.BoardNetwork(fw, channel="t-pin") as net:
        standing(net, 20)
        net.nodes["L3"].reset(200)                  # the reset pin (faults.py's reset kind)
        n0 = len(net.sniffer.frames)
        standing(net, 110, 20)
        ids = [m.arbitration_id for m in net.sniffer.frames[n0:]]
        assert ids.count(0x23) >= 100                # L3's LEG_STATE again
        d = board_diag(net, "L3", n0)
        assert d and d[0]["RESET_CAUSE"] == 1        # "pin" (DBC value table)
