"""Six emulated boards on six clocks (`walknet-sim run --firmware board --timing async`):
each board's SysTick ms at the time its own clock gives (timing.make_clocks, the same
clocks as a host run of the same seed), the bit-timed wire run up to each board's ms, every
frame in can.log at its end-of-frame time (docs/boards.md, "The emulated boards on six clocks")."""
import collections

import pytest

from walknet_sim import paths, scenario, timing
from walknet_sim.board.bxcan import Frame
from walknet_sim.board.canwire import INTERMISSION, US_PER_BIT, Wire, frame_bits
from walknet_sim.firmware import LEGS
from walknet_sim.simulation import run_scenario

BOARD = paths.BUILD / "stm32f103"
pytestmark = pytest.mark.skipif(not (BOARD / "walknet-leg.elf").exists() or not (BOARD / "config-R3.bin").exists(),
                                reason=f"`make BUILD={paths.BUILD} board leg-config` first (make test builds them)")

LEG_STATE = {0x21 + i: leg for i, leg in enumerate(LEGS)}


def frames(run_dir):
    """(end-of-frame us, id, data) of every line of can.log."""
    out = []
    for ln in (run_dir / "can.log").read_text().splitlines():
        stamp, _chan, frame = ln.split()[:3]
        cid, data = frame.split("#")
        out.append((round(float(stamp.strip("()")) * 1e6), int(cid, 16), bytes.fromhex(data)))
    return out


def run(tmp_path, name, **kw):
    d = {"duration_s": 2.0, "speed_mps": 0.12, "output": {"video": False},
         "timing": {"mode": "async", "seed": 7}, "firmware": {"backend": "board"}}
    for k, v in kw.items():
        d[k] = {**d[k], **v} if isinstance(v, dict) and k in d else v
    s = run_scenario(scenario.from_dict(d), tmp_path / name, pictures=False)
    assert s["error"] is None
    return s


def test_host_and_board_on_the_same_clocks_walk_alike(tmp_path):
    """The same scenario and timing seed: the same seven clocks (guaranteed: both take
    timing.make_clocks), and the same gait (the issue's measure: steps per leg within one,
    gait class shares within 0.1, no fall). Not bit for bit: the boards quantise the joint
    angles (12-bit ADC) and the servo pulses (1 us), debounce the foot switch and start their
    control one tick later (their ms 0 is the boot)."""
    kw = {"duration_s": 4.0, "timing": {"seed": 1}}   # the default seed
    board = run(tmp_path, "board", **kw)
    host = run(tmp_path, "host", firmware={"backend": "host"}, **kw)
    for node in timing.NODES:
        b, h = board["timing"]["nodes"][node], host["timing"]["nodes"][node]
        for key in ("phase_us", "drift_ppm", "period_us", "jitter_us"):
            assert b[key] == h[key], (node, key)
    assert board["timing"]["clocks_of"] == "boards"
    for leg in LEGS:   # the boards' own receive FIFOs and transmitters had nothing to lose
        c = board["node_counters"][leg]
        assert c["rx_overrun"] == 0 and c["tx_err"] == 0 and c["resets"] == 0, (leg, c)
    assert board["falls"] == 0 and host["falls"] == 0
    for leg in LEGS:
        assert abs(board["steps_per_leg"][leg] - host["steps_per_leg"][leg]) <= 1, leg
    for gait, share in host["gait_fractions"].items():
        assert abs(board["gait_fractions"][gait] - share) <= 0.1, gait
    assert abs(board["mean_body_speed_mps"] - host["mean_body_speed_mps"]) < 0.01


PHASES_MS = [0.5, 2.0, 3.5, 5.0, 6.5, 8.0, 9.0]   # L1 L2 L3 R1 R2 R3 BODY: 1.5 ms apart


def test_six_tick_phases_end_of_frame_times_and_one_seed_one_log(tmp_path):
    """Each board's LEG_STATE ends within its own tick's window (its phase + the tick's
    jitter + the time its frame waits for and takes on the bus): six phases on one bus.
    Back-to-back frames are at least a frame and the intermission apart (the stamps are
    the wire's end-of-frame bit times). The same seed gives the same can.log byte for byte."""
    tm = {"phase_ms": PHASES_MS, "drift_ppm": 0.0, "jitter_us": 200.0}
    s = run(tmp_path, "a", timing=tm)
    log = frames(tmp_path / "a")
    by_leg = collections.defaultdict(list)
    for t_us, cid, _ in log:
        if cid in LEG_STATE:
            by_leg[LEG_STATE[cid]].append(t_us % 10_000)
    assert sorted(by_leg) == sorted(LEGS)
    for i, leg in enumerate(LEGS):
        phase = int(PHASES_MS[i] * 1000)
        assert s["timing"]["nodes"][leg]["phase_us"] == phase
        lags = [(p - phase) % 10_000 for p in by_leg[leg]]
        # jitter (200) + a frame on the wire (<= 160 bits) + waiting for at most one
        # frame already on the wire and the BODY_COMMAND: well under 1.5 ms
        assert all(0 < lag < 1_000 for lag in lags), (leg, min(lags), max(lags))
    medians = sorted(sorted(v)[len(v) // 2] for v in by_leg.values())
    assert all(b - a > 1_000 for a, b in zip(medians, medians[1:])), medians
    for (t0, _, _), (t1, cid, data) in zip(log, log[1:]):
        assert t1 - t0 >= (frame_bits(Frame(cid, data)) + INTERMISSION) * US_PER_BIT, (t0, t1, hex(cid))
    run(tmp_path, "b", timing=tm)
    assert (tmp_path / "a" / "can.log").read_bytes() == (tmp_path / "b" / "can.log").read_bytes()
    run(tmp_path, "c", timing={**tm, "seed": 8})   # another seed: other jitter draws
    assert (tmp_path / "a" / "can.log").read_bytes() != (tmp_path / "c" / "can.log").read_bytes()


def test_a_fast_oscillator_sends_two_percent_more(tmp_path):
    """L1's oscillator 2 % fast (+20000 ppm, an RC oscillator's worst), the others exact:
    L1's SysTick ms, so its control tick, come 2 % more often in global time."""
    s = run(tmp_path, "fast", duration_s=3.0,
            timing={"drift_ppm": [20_000.0, 0, 0, 0, 0, 0, 0], "jitter_us": 0.0})
    n = collections.Counter(LEG_STATE[cid] for _, cid, _ in frames(tmp_path / "fast") if cid in LEG_STATE)
    for leg in LEGS[1:]:
        assert abs(n[leg] - n["L2"]) <= 1
        assert 1.01 < n["L1"] / n[leg] < 1.03, (n["L1"], n[leg])
    times = [t for t, cid, _ in frames(tmp_path / "fast") if cid == 0x21]
    period = (times[-1] - times[0]) / (len(times) - 1)
    # without jitter the period is the clock's to within the bus wait (< 1 ms over the run)
    assert abs(period - s["timing"]["nodes"]["L1"]["period_us"]) < 1_000 / (len(times) - 1) + 1
    assert s["timing"]["nodes"]["L1"]["period_us"] == pytest.approx(10_000 / 1.02, abs=0.01)


def test_wire_runs_to_any_bit_time():
    """Wire.run_to: a frame completes at its own bit time whatever steps the wire is run in
    (one call, every bit, or odd points): the boards' ms fall anywhere between bits."""
    f = [Frame(0x010, bytes([0x55] * 8)), Frame(0x020, b"\x01")]
    ends = {}
    for steps in ((1000,), tuple(range(1, 1001)), (137, 300, 301, 999, 1000)):
        wire = Wire(on_frame=lambda fr, sender, t0: got.append((fr.can_id, t0, wire.last_end)))
        got = []
        out = wire.external("body")
        wire.run_to(5)                 # idle up to bit 5: the frames are queued at bit 5
        out.queue.extend(f)
        for b in steps:
            wire.run_to(b)
        ends[steps] = got
    first = ends[(1000,)]
    assert all(v == first for v in ends.values())
    n0, n1 = frame_bits(f[0]), frame_bits(f[1])
    assert first == [(0x010, 5, 5 + n0), (0x020, 5 + n0 + INTERMISSION, 5 + n0 + INTERMISSION + n1)]
