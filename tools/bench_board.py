#!/usr/bin/env python3
"""Benchmark of the emulated leg board (issue 7): build/bench/board.json.

  board_cm3_instructions_per_tick_mean / _max   Cortex-M3 instructions per control tick of
      the whole board loop (the 10 SysTick ms of one tick: driver, debouncer, ADC, the node
      step, PWM, mailboxes), counted in the emulator over a walking run of six boards
      (every executed instruction: a basic-block hook adds the instructions of each block,
      taken from the image's disassembly; InstructionCounter);
  board_flash_bytes / board_ram_bytes           walknet-leg.elf: text + data, data + bss;
  board_sim_real_time_factor                    simulated s per wall s of the default scenario
      with six emulated boards (physics included), on this machine; _cpu: per CPU s of the
      process (what one free core gives), with the load average at the time.

    .venv/bin/python tools/bench_board.py build/bench/board.json [--duration 10] [--count-s 3]
(WALKNET_BUILD selects the build with the host library and build/.../stm32f103/.)
"""
from __future__ import annotations

import argparse
import bisect
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from unicorn import UC_HOOK_BLOCK

from walknet_sim import paths, scenario
from walknet_sim.firmware import LEGS
from walknet_sim.simulation import Run


def instruction_addresses(elf: Path) -> list[int]:
    out = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], check=True, capture_output=True,
                         text=True).stdout
    pat = re.compile(r"^\s*([0-9a-f]+):\s+[0-9a-f]{4}(?: [0-9a-f]{4})?\s+\S")
    return sorted({int(m.group(1), 16) for m in map(pat.match, out.splitlines()) if m})


def sizes(elf: Path) -> tuple[int, int]:
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], check=True, capture_output=True,
                         text=True).stdout
    sec = {p[0]: int(p[1]) for p in (ln.split() for ln in out.splitlines()) if len(p) >= 3 and p[1].isdigit()}
    flash = sum(v for k, v in sec.items() if k.startswith((".isr", ".vector", ".text", ".rodata", ".boot", ".ARM")))
    data = sum(v for k, v in sec.items() if k.startswith(".data"))
    bss = sum(v for k, v in sec.items() if k.startswith((".bss", ".noinit", ".stack", "._user_heap_stack")))
    return flash + data, data + bss


class InstructionCounter:
    """Counts the instructions a Unicorn instance executes from now on: a basic-block hook adds
    the instructions of each block, taken from the image's disassembly (addrs: the sorted
    instruction addresses). Unicorn applies a hook only to code it translates after the hook
    was added, so the translated code is dropped here (ctl_flush_tb): without that, the code
    translated before (the boot and the main loop, the first ms of a booted board) runs
    uncounted, which made the figures of board.json about 7 % low until 2026-12-25.
    (Not from inside a hook: dropping code there crashes Unicorn 2.1, board/stm32.py.)"""

    def __init__(self, uc, addrs: list[int]):
        self.n = 0
        self._addrs = addrs
        self._cache: dict[tuple[int, int], int] = {}
        uc.hook_add(UC_HOOK_BLOCK, self._block)
        uc.ctl_flush_tb()

    def _block(self, uc, address, size, _ud):
        key = (address, size)
        n = self._cache.get(key)
        if n is None:
            a = self._addrs
            n = self._cache[key] = bisect.bisect_left(a, address + size) - bisect.bisect_left(a, address)
        self.n += n


def count_instructions(duration_s: float) -> list[int]:
    elf = paths.BUILD / "stm32f103" / "walknet-leg.elf"
    addrs = instruction_addresses(elf)
    # in lockstep: the count is per control tick of the network (BoardNetwork.tick_q16), which
    # only the lockstep loop calls; on six clocks each board runs to its own SysTick instead
    sc = scenario.from_dict({"duration_s": duration_s, "firmware": {"backend": "board"},
                             "output": {"video": False}, "timing": {"mode": "lockstep"}})
    with tempfile.TemporaryDirectory() as tmp:
        r = Run(sc, Path(tmp))   # the boards have booted: their loop is translated already
        counters = {leg: InstructionCounter(r.net.nodes[leg].board.uc, addrs) for leg in LEGS}
        per_tick: list[int] = []
        net_tick = r.net.tick_q16

        def counted(*a, **k):
            before = [counters[leg].n for leg in LEGS]
            net_tick(*a, **k)
            per_tick.extend(counters[leg].n - b for leg, b in zip(LEGS, before))
        r.net.tick_q16 = counted
        try:
            r.run()
        finally:
            r.plant.close()
    return per_tick[6 * 10:]  # leave out the first 10 ticks (boot, servos off)


def real_time_factor(duration_s: float) -> tuple[float, float, dict]:
    """(wall-clock factor, CPU-time factor, summary): the second is what one free core gives,
    the first what this (shared) machine gave."""
    sc = scenario.from_dict({"duration_s": duration_s, "firmware": {"backend": "board"},
                             "output": {"video": False}})
    with tempfile.TemporaryDirectory() as tmp:
        r = Run(sc, Path(tmp))
        try:
            c0 = time.process_time()
            s = r.run()
            cpu = time.process_time() - c0
        finally:
            r.plant.close()
    return s["real_time_factor"], s["sim_time_s"] / cpu, s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s of the real-time run")
    ap.add_argument("--count-s", type=float, default=3.0, help="simulated s of the counted run")
    a = ap.parse_args(argv)
    elf = paths.BUILD / "stm32f103" / "walknet-leg.elf"
    if not elf.exists():
        print(f"{elf} missing: make BUILD={paths.BUILD} board leg-config", file=sys.stderr)
        return 1
    flash, ram = sizes(elf)
    ticks = count_instructions(a.count_s)
    if not ticks:
        print("bench_board: no control tick counted (the counted run did not go through tick_q16)",
              file=sys.stderr)
        return 1
    rtf, rtf_cpu, s = real_time_factor(a.duration)
    load = os.getloadavg()[0]
    res = {
        "board_cm3_instructions_per_tick_mean": round(sum(ticks) / len(ticks), 1),
        "board_cm3_instructions_per_tick_max": max(ticks),
        "board_counted_ticks": len(ticks),
        "board_flash_bytes": flash,
        "board_ram_bytes": ram,
        "board_sim_real_time_factor": round(rtf, 3),
        "board_sim_real_time_factor_cpu": round(rtf_cpu, 3),   # sim s per CPU s of this process
        "board_sim_load_average": round(load, 2),
        "board_sim_duration_s": a.duration,
        "board_sim_steps_per_leg": s.get("steps_per_leg"),
        "board_sim_falls": s.get("falls"),
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(res, indent=2) + "\n")
    for k, v in res.items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
