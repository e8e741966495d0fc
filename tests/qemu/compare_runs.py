#!/usr/bin/env python3
"""Compare the fixed input sequence's output of the host build with the QEMU builds.

usage: compare_runs.py HOST.txt ARM.txt...

Passes only if every Arm output equals the host output byte for byte, the run
ended with its closing hash line (so a crash or truncation cannot pass), the hash
matches the lines (so the text was not damaged in transit) and the sequence covered
what it is meant to cover: every leg in stance and in swing, both transitions
(lift-off and touchdown) at least twice for every leg, a PEP that neighbours move
(rules 1-3) for every leg and an AEP that moves (rule 4) for the middle and hind
legs. (Stale neighbours, the dropout of R2, happen by construction of the runner.) A
mismatch is reported with the first differing line and field.
"""
import sys

FIELDS = ("tick leg q0 q1 q2 swing gc foot_x foot_z pep_x ms_td aep_x "
          "target_x target_z mmc_it contact").split()


def fnv1a(data, h=2166136261):
    for b in data:
        h = ((h ^ b) * 16777619) & 0xFFFFFFFF
    return h


def parse(path):
    with open(path, "rb") as f:
        raw = f.read()
    lines = raw.decode("ascii").splitlines(keepends=True)
    if not lines or not lines[0].startswith("walknet-runner "):
        sys.exit(f"{path}: no runner header (first bytes {raw[:60]!r})")
    if not lines[-1].startswith("end hash "):
        sys.exit(f"{path}: no closing line, the run did not finish (last: {lines[-1]!r})")
    want = int(lines[-1].split()[2], 16)
    got = fnv1a("".join(lines[:-1]).encode("ascii"))
    if got != want:
        sys.exit(f"{path}: hash of the lines {got:08x} != reported {want:08x}")
    return raw, lines


def coverage(lines):
    """Per leg: ticks in stance/swing, lift-offs, touchdowns."""
    legs = {}
    prev = {}
    for ln in lines[1:-1]:
        f = ln.split()
        leg, swing = int(f[1], 16), int(f[5], 16)
        c = legs.setdefault(leg, {"stance": 0, "swing": 0, "liftoff": 0, "touchdown": 0,
                                  "pep": set(), "aep": set()})
        c["pep"].add(f[9])
        c["aep"].add(f[11])
        c["swing" if swing else "stance"] += 1
        if leg in prev and prev[leg] != swing:
            c["liftoff" if swing else "touchdown"] += 1
        prev[leg] = swing
    return legs


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    host_raw, host_lines = parse(argv[1])
    ok = True
    for path in argv[2:]:
        raw, lines = parse(path)
        if raw == host_raw:
            print(f"bit-exact: {path} == {argv[1]} ({len(lines)} lines, {len(raw)} bytes, "
                  f"{lines[-1].strip()})")
            continue
        ok = False
        for i, (a, b) in enumerate(zip(host_lines, lines)):
            if a != b:
                fa, fb = a.split(), b.split()
                names = FIELDS if len(fa) == len(FIELDS) else [str(k) for k in range(len(fa))]
                diff = [f"{n}: host {x} arm {y}" for n, x, y in zip(names, fa, fb) if x != y]
                print(f"MISMATCH {path} line {i + 1}: {'; '.join(diff)}\n  host {a!r}\n  arm  {b!r}")
                break
        else:
            print(f"MISMATCH {path}: {len(lines)} lines, host {len(host_lines)}")
    cov = coverage(host_lines)
    for leg in sorted(cov):
        c = cov[leg]
        print(f"coverage leg {leg}: stance {c['stance']} ticks, swing {c['swing']} ticks, "
              f"{c['liftoff']} lift-offs, {c['touchdown']} touchdowns, "
              f"{len(c['pep'])} PEP values, {len(c['aep'])} AEP values")
        if c["stance"] == 0 or c["swing"] == 0 or c["liftoff"] < 2 or c["touchdown"] < 2:
            print(f"COVERAGE: leg {leg} does not walk through stance, swing and both transitions twice")
            ok = False
        # Rules 1-3 move every leg's PEP; rule 4 moves the AEP of legs with a rostral
        # neighbour (middle and hind: legs 1, 2, 4, 5).
        if len(c["pep"]) < 2 or (leg % 3 != 0 and len(c["aep"]) < 2):
            print(f"COVERAGE: leg {leg} saw no neighbour influence on its PEP/AEP")
            ok = False
    if len(cov) != 6:
        print(f"COVERAGE: {len(cov)} legs in the output, expected 6")
        ok = False
    print("compare_runs: " + ("PASS" if ok else "FAIL"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
