#!/usr/bin/env python3
"""Write the hand-made seed corpus of the libFuzzer harnesses (tests/fuzz/corpus/<harness>/).

    make fuzz-seeds      (= .venv/bin/python tests/fuzz/make_seeds.py tests/fuzz/corpus)

The seeds are ordinary runs in each harness's input format (see the header comment of each
fuzz_*.c), so that the fuzzer starts from deep states (a node walking with its neighbours,
an e-stop latched and released, a body command that times out) instead of discovering the
DBC bit by bit. Frames are encoded from can_protocol/walknet.dbc by cantools, the one source
of the layout. Deterministic: the same files every time. Each file stays under the 4096-byte
-max_len of run_fuzz.py.
"""
from __future__ import annotations

import struct
import sys
from pathlib import Path

import cantools

ROOT = Path(__file__).resolve().parents[2]
DB = cantools.database.load_file(str(ROOT / "can_protocol" / "walknet.dbc"))
LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")
MAX_LEN = 4096


def frame(name: str, signals: dict, skew: int = 0, dlc: int | None = None) -> bytes:
    """A receive operation of fuzz_node_rx.c: op 0 (11-bit id, no flags), id u16, dlc u8,
    8 data bytes, stamp skew int8."""
    m = DB.get_message_by_name(name)
    data = m.encode(signals, strict=False).ljust(8, b"\0")
    return struct.pack("<BHB8sb", 0, m.frame_id, m.length if dlc is None else dlc, data, skew)


def step(dt: int = 10) -> bytes:
    return bytes([3, dt])  # op 3: a step with the ideal servo


def leg_state(leg: str, alive: int, swing: int, x: float) -> dict:
    return {"SWING": swing, "GROUND_CONTACT": 1 - swing, "ALIVE": alive & 15, "FOOT_X": x,
            "FOOT_Z": -0.11, "PEP_X": -0.04, "HELD_BACK": 0, "TIME_SINCE_TOUCHDOWN": 0.2}


def node_walk(leg: int, ticks: int, speed: float = 0.12, extra=None) -> bytes:
    """The node of LEGS[leg] walking: body command every 2 ticks, two neighbours broadcasting
    a slow alternating stroke, a step every 10 ms."""
    out = bytearray([leg]) + struct.pack("<I", 0)
    nbs = [LEGS[(leg + 1) % 6], LEGS[(leg + 3) % 6]]
    for k in range(ticks):
        if k % 2 == 0:
            out += frame("BODY_COMMAND", {"WALK": 1, "COUNTER": (k // 2) & 15, "SPEED": speed})
        for j, nb in enumerate(nbs):
            phase = (k + 20 * j) % 60
            out += frame(f"LEG_STATE_{nb}", leg_state(nb, k, int(phase >= 40), 0.04 - 0.002 * (phase % 40)))
        if extra:
            out += extra(k)
        out += step()
    return bytes(out)


def node_seeds() -> dict[str, bytes]:
    seeds = {
        "walk_L2": node_walk(1, 40),
        "walk_R3_fast": node_walk(5, 40, speed=0.25),
        "walk_then_estop_release": node_walk(3, 36, extra=lambda k:
            frame("EMERGENCY_STOP", {"STOP": 1, "REASON": 1}) if k == 12 else
            frame("EMERGENCY_STOP", {"STOP": 0, "REASON": 0}) if k == 24 else b""),
        "leg_requests_estop": node_walk(0, 20, extra=lambda k: bytes([6, 3]) if k == 8 else b""),
        "future_stamps": node_walk(4, 30, extra=lambda k:
            frame("BODY_COMMAND", {"WALK": 1, "COUNTER": 0, "SPEED": 1.5}, skew=5) if k == 10 else b""),
    }
    # malformed frames of every kind, then a step
    bad = bytearray([2]) + struct.pack("<I", 0xFFFFFF00)  # start just before the clock wraps
    bad += frame("LEG_STATE_L1", leg_state("L1", 1, 0, 0.0), dlc=5)                 # DLC
    bad += struct.pack("<BHB8sb", 0, 0x7F0, 8, bytes(8), 0)                          # unknown id
    bad += frame("LEG_STATE_L3", leg_state("L3", 1, 0, 0.0))                         # own id
    bad += struct.pack("<BHB8sb", 0, 0x007, 2, bytes([1, 7]) + bytes(6), 0)          # range: REASON 7
    bad += frame("LEG_STATE_R1", leg_state("R1", 3, 0, 0.0)) * 2                     # alive
    bad += frame("HEARTBEAT_R2", {"STATE": 2, "FW_VERSION": 256, "UPTIME": 5})       # filtered
    bad += struct.pack("<BIBB8sb", 0x18, 0x021, 8, 1, bytes(8), 0)                   # EXTENDED flag
    bad += step() * 30 + bytes([7]) + struct.pack("<I", 0x7FFFFFFF) + step()         # a clock jump
    seeds["malformed"] = bytes(bad)
    seeds["not_a_leg"] = bytes([6]) + bytes(4) + frame("BODY_COMMAND", {"WALK": 1, "COUNTER": 1, "SPEED": 0.1}) + step() * 120
    # through wn_node_poll: op 5 with 2 pending frames (bits 5-7), dt, then the frames' bodies
    poll = bytearray([1]) + bytes(4)
    for k in range(60):
        body = frame("BODY_COMMAND", {"WALK": 1, "COUNTER": k & 15, "SPEED": 0.1})[1:-1]
        ls = frame("LEG_STATE_L1", leg_state("L1", k, 0, 0.0))[1:-1]
        poll += bytes([5 | (2 << 5), 10]) + body + ls
    seeds["poll"] = bytes(poll)
    return seeds


def codec_seeds() -> dict[str, bytes]:
    seeds = {}
    for i, m in enumerate(DB.messages):
        values = {s.name: (s.minimum if s.minimum is not None and s.minimum > 0 else 0) for s in m.signals}
        seeds[m.name.lower()] = bytes([i]) + m.encode(values, strict=False).ljust(m.length, b"\0")
    ls = DB.get_message_by_name("LEG_STATE_L1")
    seeds["leg_state_extremes"] = bytes([8]) + ls.encode(
        {"SWING": 1, "GROUND_CONTACT": 0, "ALIVE": 15, "FOOT_X": 0.4, "FOOT_Z": -0.4, "PEP_X": -0.4,
         "HELD_BACK": 1, "TIME_SINCE_TOUCHDOWN": 65.535})
    return seeds


def agent_seeds() -> dict[str, bytes]:
    def q16(v: float) -> int:
        return int(round(v * 65536)) & 0xFFFFFFFF

    def nb_entry(valid: int, swing: int, x: float) -> bytes:
        return struct.pack("<BHBBIIIH", valid, 10, swing, 1 - swing, q16(x), q16(-0.11), q16(-0.04), 200)

    seeds = {}
    for name, pick, speed in (("walk_L1_excitatory", 0, 0.12), ("walk_R2_inhibitory", 6 + 4, 0.05),
                              ("walk_L3_mixed", 12 + 2, 0.2)):
        out = bytearray([pick]) + struct.pack("<I", 1000)
        out += bytes([0x10 | 0x40]) + struct.pack("<BI", 1, q16(speed))
        out += b"".join(nb_entry(1, i % 2, 0.02 * (i - 3)) for i in range(6))
        for k in range(300):
            if k % 25 == 0:  # a neighbour changes its stroke
                out += bytes([0x20]) + bytes([k % 6]) + nb_entry(1, (k // 25) % 2, 0.03 - 0.01 * (k % 7))
            else:
                out += bytes([0x00])
        seeds[name] = bytes(out)
    # stand, garbage sensors, restart
    out = bytearray([3]) + bytes(4)
    out += bytes([0x10]) + struct.pack("<BI", 0, 0)
    out += bytes([0x00]) * 20
    out += bytes([0x08 | 0x01, 30]) + struct.pack("<iiiB", 0x7FFFFFFF, -0x80000000, 12345, 7)
    out += bytes([0x80]) + bytes([0x10 | 0x03]) + struct.pack("<IBI", 0xFFFFFFF0, 1, q16(2.0))
    out += bytes([0x00]) * 40
    seeds["stand_garbage_restart"] = bytes(out)
    return seeds


def main() -> int:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "tests" / "fuzz" / "corpus"
    for harness, seeds in (("node_rx", node_seeds()), ("codec", codec_seeds()), ("agent", agent_seeds())):
        d = root / harness
        d.mkdir(parents=True, exist_ok=True)
        for name, data in seeds.items():
            if len(data) > MAX_LEN:
                raise SystemExit(f"seed {harness}/{name} is {len(data)} bytes > {MAX_LEN}")
            (d / f"seed_{name}").write_bytes(data)
        print(f"{d}: {len(seeds)} seeds, {sum(map(len, seeds.values()))} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
