#!/usr/bin/env python3
"""Firmware benchmark of the leg agent: exact Cortex-M3 instruction counts, RAM, flash, host time.

  bench_firmware.py bench --build BUILD --out BUILD/bench/firmware.json
  bench_firmware.py size  --build BUILD

Instruction counts: the Cortex-M3 runner image (firmware/port/qemu/main_runner.c) runs
the fixed input sequence (port/common/runner.c: 6 legs x RUNNER_TICKS ticks) under
`qemu-system-arm -M mps2-an385 -singlestep -d exec,nochain`, which logs one line per
executed instruction with its PC. The trace goes through a FIFO (it is hundreds of MB)
into this script, which counts the lines between the entry of wn_mark_step_begin and the
entry of wn_mark_step_end around every wn_agent_step() call, and subtracts the count of
the empty calibration brackets that the runner issues first (the marker call overhead).
Step k of the trace is tick k // 6, leg k % 6 of the host runner's output, which tells
whether that step was stance, swing or a transition.

Sizes: agent_ram_bytes = sizeof(wn_agent_t) on Cortex-M3, read as the size of a constant
of that size (port/qemu/sizeof_probe.c) with nm -S. flash_bytes = the text and rodata
that the linker map puts into the Cortex-M3 runner image from the agent archive
(firmware/core objects; after --gc-sections, i.e. what the agent really needs);
library helpers that the image pulls in (libgcc, libc memcpy/memset) are listed apart.
"""
import argparse
import collections
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

TARGETS = {"cm3_instructions_per_tick_max": 8000, "agent_ram_bytes": 1024, "flash_bytes": 16384}


def nm_symbols(nm, elf):
    out = subprocess.run([nm, "-S", str(elf)], check=True, capture_output=True, text=True).stdout
    syms = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) == 4:
            syms[f[3]] = (int(f[0], 16), int(f[1], 16))
        elif len(f) == 3:
            syms[f[2]] = (int(f[0], 16), 0)
    return syms


def map_sections(map_path):
    """(section, address, size, object) of every input section placed in the image."""
    text = Path(map_path).read_text()
    body = text.split("Linker script and memory map", 1)[1]
    rx = re.compile(r"^ (\.[\w.]+)\s*\n?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)$", re.M)
    return [(m[1], int(m[2], 16), int(m[3], 16), m[4]) for m in rx.finditer(body)]


def image_sizes(map_path, agent_archive_name="libwalknet"):
    core = collections.Counter()
    helpers = collections.Counter()
    for sec, addr, size, obj in map_sections(map_path):
        if size == 0 or sec.startswith(".debug") or sec.startswith(".ARM.attributes") \
                or sec.startswith(".comment"):
            continue
        kind = ("data" if sec.startswith(".data") else "bss" if sec.startswith(".bss")
                else "code" if sec.startswith(".text") or sec.startswith(".rodata") else None)
        if kind is None:
            continue
        if agent_archive_name in obj:
            core[kind] += size
        elif "libgcc.a(" in obj or "libc" in obj:
            helpers[obj.rsplit("(", 1)[1].rstrip(")")] += size
    return core, helpers


def sizeof_agent(nm, probe_obj):
    syms = nm_symbols(nm, probe_obj)
    return syms["wn_probe_sizeof_agent"][1]


def trace_counts(qemu, elf, nm, workdir):
    """Instruction count of every bracketed wn_agent_step(), plus per-function totals."""
    syms = nm_symbols(nm, elf)
    begin = syms["wn_mark_step_begin"][0] & ~1
    end = syms["wn_mark_step_end"][0] & ~1
    if begin == end:
        sys.exit("marker functions share one address")
    kb, ke = b"/%08x/" % begin, b"/%08x/" % end
    fifo = Path(workdir) / "trace.fifo"
    if fifo.exists():
        fifo.unlink()
    os.mkfifo(fifo)
    semi = Path(workdir) / "trace-semihosting.txt"
    cmd = [qemu, "-M", "mps2-an385", "-display", "none", "-monitor", "none", "-serial", "none",
           "-chardev", f"file,id=semi,path={semi}",
           "-semihosting-config", "enable=on,target=native,chardev=semi",
           "-kernel", str(elf), "-singlestep", "-d", "exec,nochain", "-D", str(fifo)]
    proc = subprocess.Popen(cmd)
    counts = []
    funcs = collections.Counter()
    inside = False
    n = 0
    lines_total = 0
    with open(fifo, "rb", buffering=1 << 20) as f:
        for line in f:
            lines_total += 1
            if inside:
                if ke in line:
                    counts.append(n)
                    inside = False
                    continue
                n += 1
                funcs[line.rsplit(b" ", 1)[-1].strip()] += 1
            elif kb in line:
                inside = True
                n = 0
    rc = proc.wait()
    fifo.unlink()
    if rc != 0:
        sys.exit(f"QEMU trace run failed with exit code {rc}")
    return counts, funcs, lines_total, semi


def parse_runner_text(path):
    steps = []
    for ln in Path(path).read_text().splitlines()[1:-1]:
        f = ln.split()
        steps.append((int(f[0], 16), int(f[1], 16), int(f[5], 16), int(f[14], 16)))
    return steps


def host_timing(runner, reps):
    out = subprocess.run([str(runner), "--bench", str(reps)], check=True, capture_output=True,
                         text=True).stdout
    vals = dict(line.split() for line in out.splitlines())
    return float(vals["host_ns_per_tick"]), float(vals["host_marker_overhead_ns"]), int(vals["host_steps"])


def paths(build):
    a = Path(build) / "arm"
    return {
        "cm3_elf": a / "cm3" / "walknet-runner.elf",
        "cm3_map": a / "cm3" / "walknet-runner.map",
        "cm3_lib_map": a / "cm3" / "walknet-lib.map",
        "cm0_map": a / "cm0" / "walknet-runner.map",
        "cm0_lib_map": a / "cm0" / "walknet-lib.map",
        "cm3_node_map": a / "cm3" / "walknet-node-lib.map",
        "cm0_node_map": a / "cm0" / "walknet-node-lib.map",
        "probe": a / "cm3" / "obj" / "firmware" / "port" / "qemu" / "sizeof_probe.o",
        "host_runner": a / "host" / "walknet-runner",
        "host_text": a / "host" / "runner.txt",
    }


def cmd_size(args):
    p = paths(args.build)
    print(f"agent_ram_bytes (sizeof wn_agent_t, Cortex-M3): {sizeof_agent(args.nm, p['probe'])}")
    for label, key in (("cm3 runner (gc)", "cm3_map"), ("cm3 whole core", "cm3_lib_map"),
                       ("cm0 runner (gc)", "cm0_map"), ("cm0 whole core", "cm0_lib_map"),
                       ("cm3 core+node", "cm3_node_map"), ("cm0 core+node", "cm0_node_map")):
        if not p[key].exists():
            continue
        core, helpers = image_sizes(p[key])
        print(f"{label:18s} agent code+const {core['code']:6d} B  data {core['data']} B  "
              f"bss {core['bss']} B  | library helpers {sum(helpers.values())} B "
              f"({', '.join(f'{k} {v}' for k, v in sorted(helpers.items()))})")
    return 0


def summarise(counts, steps):
    by = collections.defaultdict(list)
    prev = {}
    for c, (tick, leg, swing, _) in zip(counts, steps):
        if leg in prev and prev[leg] != swing:
            phase = "liftoff" if swing else "touchdown"
        else:
            phase = "swing" if swing else "stance"
        prev[leg] = swing
        by[phase].append(c)
    return {k: {"steps": len(v), "mean": round(statistics.fmean(v), 1), "max": max(v)}
            for k, v in sorted(by.items())}


def cmd_bench(args):
    p = paths(args.build)
    steps = parse_runner_text(p["host_text"])
    with tempfile.TemporaryDirectory(dir=Path(args.out).parent) as wd:
        raw, funcs, lines_total, semi = trace_counts(args.qemu, p["cm3_elf"], args.nm, wd)
        semi_text = semi.read_text()
    host_text = p["host_text"].read_text()
    if semi_text != host_text:
        sys.exit("the traced QEMU run did not print the host runner's text")
    calib_n = 4
    calib, counts = raw[:calib_n], raw[calib_n:]
    if len(set(calib)) != 1:
        sys.exit(f"calibration brackets differ: {calib}")
    counts = [c - calib[0] for c in counts]
    if len(counts) != len(steps):
        sys.exit(f"{len(counts)} bracketed steps in the trace, {len(steps)} in the runner text")
    imax = max(range(len(counts)), key=counts.__getitem__)
    ticks = len(steps) // 6
    ns, overhead_ns, host_steps = host_timing(p["host_runner"], args.host_reps)
    core, helpers = image_sizes(p["cm3_map"])
    core_whole, _ = image_sizes(p["cm3_lib_map"])
    top = [(k.decode(), v) for k, v in funcs.most_common(12)]
    res = {
        "cm3_instructions_per_tick_mean": round(statistics.fmean(counts), 1),
        "cm3_instructions_per_tick_max": max(counts),
        "cm3_instructions_per_tick_min": min(counts),
        "cm3_instructions_per_tick_p99": sorted(counts)[int(0.99 * (len(counts) - 1))],
        "cm3_max_at": {"tick": steps[imax][0], "leg": steps[imax][1], "swing": steps[imax][2],
                       "mmc_iterations": steps[imax][3]},
        "cm3_by_phase": summarise(counts, steps),
        "cm3_steps_traced": len(counts),
        "cm3_ticks_traced": ticks,
        "cm3_marker_overhead_instructions": calib[0],
        "cm3_trace_lines_total": lines_total,
        "cm3_instructions_by_function": dict(top),
        "agent_ram_bytes": sizeof_agent(args.nm, p["probe"]),
        "flash_bytes": core["code"] + core["data"],
        "flash_bytes_whole_core": core_whole["code"] + core_whole["data"],
        "agent_static_ram_bytes": core["data"] + core["bss"],
        "library_helper_bytes": dict(sorted(helpers.items())),
        "host_ns_per_tick": round(ns, 1),
        "host_marker_overhead_ns": round(overhead_ns, 1),
        "host_steps_timed": host_steps,
        "targets": TARGETS,
    }
    res["within_targets"] = {k: res[k] <= v for k, v in TARGETS.items()}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    for k in ("cm3_instructions_per_tick_mean", "cm3_instructions_per_tick_max", "agent_ram_bytes",
              "flash_bytes", "host_ns_per_tick"):
        print(f"{k:34s} {res[k]}")
    print(f"wrote {args.out}")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("bench", "size"):
        s = sub.add_parser(name)
        s.add_argument("--build", default="build")
        s.add_argument("--nm", default="arm-none-eabi-nm")
        if name == "bench":
            s.add_argument("--qemu", default="qemu-system-arm")
            s.add_argument("--out", required=True)
            s.add_argument("--host-reps", type=int, default=20)
    args = ap.parse_args(argv)
    return cmd_bench(args) if args.cmd == "bench" else cmd_size(args)


if __name__ == "__main__":
    sys.exit(main())
