#!/usr/bin/env python3
"""Run the libFuzzer harnesses of tests/fuzz/ one after the other and report them.

    run_fuzz.py --work DIR (--seconds S | --runs N) [--out JSON] BINARY...

Each harness starts from a fresh working corpus (DIR/corpus/<name>, written by libFuzzer)
plus the seed corpus kept in the repository (tests/fuzz/corpus/<name>/, only read), with a
fixed -seed and address-space randomisation off (setarch -R), so that a --runs run is the
same run every time (the same coverage figures). A crash, leak, sanitizer
report or broken rule (the harness aborts) makes libFuzzer exit non-zero: the input is kept
as DIR/artifacts/<name>-crash-<sha1>, the log as DIR/<name>.log, and this script fails.

Printed and written to JSON per harness: executions, executions per second, coverage
(libFuzzer's `cov`: instrumented edges reached; `ft`: features, edges with hit counts and
more), the same two figures of the seed corpus alone (INITED line), corpus size. Executions
per second are over the wall time of the process (libFuzzer's own figure is kept too).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

SEED_DIR = Path(__file__).resolve().parent / "corpus"
STATUS = re.compile(r"^#(\d+)\s+(\w+)\s+cov: (\d+) ft: (\d+)(?: corp: (\d+)/)?")
STAT = re.compile(r"^stat::(\w+):\s+(\d+)")


def harness_name(binary: Path) -> str:
    return binary.name.removeprefix("fuzz_")


def run_one(binary: Path, work: Path, seconds: int | None, runs: int | None, seed: int) -> dict:
    name = harness_name(binary)
    corpus = work / "corpus" / name
    shutil.rmtree(corpus, ignore_errors=True)
    corpus.mkdir(parents=True)
    (work / "artifacts").mkdir(parents=True, exist_ok=True)
    seeds = SEED_DIR / name
    cmd = [str(binary), f"-seed={seed}", "-print_final_stats=1", "-max_len=4096", "-reload=0",
           f"-artifact_prefix={work / 'artifacts'}/{name}-", str(corpus)]
    if seeds.is_dir():
        cmd.append(str(seeds))
    cmd.insert(1, f"-max_total_time={seconds}" if seconds is not None else f"-runs={runs}")
    if shutil.which("setarch"):
        # Address-space randomisation changes libFuzzer's features (it feeds comparisons and
        # stack depth back into the mutations): without it, a --runs run is the same run.
        cmd = ["setarch", platform.machine(), "-R", *cmd]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          errors="replace")
    wall = time.monotonic() - t0
    log = work / f"{name}.log"
    log.write_text(proc.stdout)
    inited = last = None
    stats: dict[str, int] = {}
    for line in proc.stdout.splitlines():
        m = STATUS.match(line)
        if m:
            last = m
            if m.group(2) == "INITED":
                inited = m
        s = STAT.match(line)
        if s:
            stats[s.group(1)] = int(s.group(2))
    result = {
        "harness": name,
        "ok": proc.returncode == 0,
        "exit_code": proc.returncode,
        "executions": stats.get("number_of_executed_units"),
        # libFuzzer's own figure counts whole seconds (0 for a run under 1 s): ours is over
        # the wall time of the process, seed loading included
        "exec_per_s": round(stats.get("number_of_executed_units", 0) / wall) if wall > 0 else None,
        "libfuzzer_exec_per_s": stats.get("average_exec_per_sec"),
        "wall_s": round(wall, 1),
        "cov": int(last.group(3)) if last else None,
        "ft": int(last.group(4)) if last else None,
        "seed_cov": int(inited.group(3)) if inited else None,
        "seed_ft": int(inited.group(4)) if inited else None,
        "corpus_units": int(last.group(5)) if last and last.group(5) else None,
        "seed_units": len(list(seeds.iterdir())) if seeds.is_dir() else 0,
        "new_units": stats.get("new_units_added"),
        "peak_rss_mb": stats.get("peak_rss_mb"),
        "log": str(log),
    }
    if not result["ok"]:
        tail = "\n".join(proc.stdout.splitlines()[-40:])
        print(f"== fuzz {name}: FAILED (exit {proc.returncode}), log {log}\n{tail}", file=sys.stderr)
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, required=True)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--seconds", type=int, help="-max_total_time of each harness")
    g.add_argument("--runs", type=int, help="-runs of each harness (deterministic with --seed)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path)
    ap.add_argument("binaries", type=Path, nargs="+")
    a = ap.parse_args()
    results = [run_one(b, a.work, a.seconds, a.runs, a.seed) for b in a.binaries]
    for r in results:
        print(f"fuzz {r['harness']:8s} {'ok  ' if r['ok'] else 'FAIL'} {r['executions']} execs "
              f"in {r['wall_s']} s, {r['exec_per_s']} exec/s, cov {r['cov']} ft {r['ft']} "
              f"(seeds alone: cov {r['seed_cov']} ft {r['seed_ft']}), corpus {r['corpus_units']} units")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        doc = {"what": "libFuzzer harnesses of tests/fuzz/ (clang, -fsanitize=fuzzer,address,undefined)",
               "mode": {"seconds": a.seconds} if a.seconds is not None else {"runs": a.runs},
               "seed": a.seed, "cpus": os.cpu_count(),
               "load_average_1min_after": round(os.getloadavg()[0], 2),
               "commit": subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True,
                                        text=True, cwd=SEED_DIR).stdout.strip(), "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
               "harnesses": results}
        a.out.write_text(json.dumps(doc, indent=2) + "\n")
        print(f"fuzz report: {a.out}")
    return 0 if all(r["ok"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
