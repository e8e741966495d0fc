#!/usr/bin/env python3
"""Golden vectors of coordination mechanisms 1-4 from the float reference model.

For three receiving legs (L1 front, R2 middle, L3 hind) the float model
(host_sim/walknet_sim/reference/coordination.py) runs on a long deterministic sequence
of neighbour tables: all six senders step on their own (period, phase, duty, stroke
range all differ and change with the speed command), so the table holds stance,
swing, touchdowns (rule 2 band-pass pulses), lost ground contact in stance and early
ground contact in swing (rule 1 is "swing OR no GC"), feet in front of the AEP and
behind the PEP (rule 3 ramp saturated / zero, rule 4 clip), and windows in which a
sender is invalid (silent). The speed command v walks through 0 and 0.03..0.25 m/s.
The config is reference/agent.py's default_config(leg), which test_agent.c checks
against wn_config_default; every input is rounded to Q16 first and the float model is
fed the rounded values, so only the arithmetic of the C is measured.
tests/firmware/test_coordination_vectors.c replays the inputs to the C module.

Per row the header also carries which float-model rule contributions were non-zero
(CV_F_* flags), so the test can check that the sequence exercises every mechanism, and
the float model's answer to "is a sender with priority about to lift?" (rule 1 one tick
ahead, Coordination.sender_lifting): the scripted senders broadcast the end of their stance as
their PEP, so each of their lift-offs is announced one tick ahead.

usage: coordination.py OUT.h
"""

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "host_sim"))

from walknet_sim.reference.qformat import COORDINATION_PARAMS, dq, q16  # noqa: E402

from walknet_sim.reference import agent as A  # noqa: E402
from walknet_sim.reference import coordination as C  # noqa: E402

RECEIVERS = (0, 4, 2)  # L1, R2, L3
TICKS = 2500
DT = 10

# flags: which float-model contributions were non-zero this tick
F_R1 = 1 << 0
F_R2_IPSI = 1 << 1
F_R2_CONTRA = 1 << 2
F_R3_IPSI = 1 << 3
F_R3_CONTRA = 1 << 4
F_R4 = 1 << 5
F_R4_CLIP = 1 << 6
F_PEP_CLIP_LO = 1 << 7
F_PEP_CLIP_HI = 1 << 8
F_R1_CONTRA = 1 << 9
F_R3_CONTRA_BACK = 1 << 10  # the lower branch of the contralateral ramp (r3_contra_min)




def speed(t_ms):
    """Piecewise speed command, m/s: 0 (stand, v floored before the log), then the
    supported range 0.03..0.25 up and down, with a slow ramp in between."""
    seq = (0.10, 0.03, 0.25, 0.0, 0.06, 0.18, 0.12, 0.22, 0.04, 0.15)
    seg = 2500
    i = (t_ms // seg) % len(seq)
    if i == 6:  # a ramp 0.03 -> 0.25 inside one segment
        return 0.03 + 0.22 * ((t_ms % seg) / seg)
    return seq[i]


def sender(leg, recv, t_ms, v):
    """The broadcast state of one scripted sender leg and whether it is valid."""
    # each leg its own rhythm; the period shrinks with v like a walking leg's
    period = (900 + 130 * leg + 40 * recv) * (0.12 / (0.12 + max(v, 0.0))) * 1.6
    period = max(period, 450.0)
    duty = (0.62, 0.70, 0.78, 0.66, 0.74, 0.58)[leg]
    phase = ((0.0, 0.35, 0.7, 0.5, 0.85, 0.2)[leg] + 0.11 * recv) % 1.0
    ph = (t_ms / period + phase) % 1.0
    cyc = int(t_ms / period + phase)
    # stroke range differs per leg and per cycle: sometimes past the defaults
    front = 0.040 + (0.022, -0.006, 0.010, 0.0, -0.012, 0.018)[(leg + cyc) % 6]
    back = -0.040 + (0.0, -0.015, 0.008, -0.028, 0.012, -0.004)[(leg + 2 * cyc) % 6]
    # held back: a sender whose PEP is at the default pep_min_x (-0.060) says so
    st = {"foot_z": -0.110, "pep_x": back, "held_back": 1 if back <= -0.060 else 0}
    if ph < duty:
        f = ph / duty
        st["foot_x"] = front + (back - front) * f
        st["swing"] = 0
        st["ground_contact"] = 1
        st["ms_since_touchdown"] = min(int(ph * period), 0xFFFF)
        # now and then the foot slips off the ground in mid stance (rule 1: no GC)
        if cyc % 4 == 1 and 0.40 < f < 0.47:
            st["ground_contact"] = 0
    else:
        f = (ph - duty) / (1.0 - duty)
        st["foot_x"] = back + (front - back) * f
        st["foot_z"] = -0.110 + 0.040 * math.sin(math.pi * f)
        st["swing"] = 1
        # early touchdown: GC already on in the last part of some swings
        st["ground_contact"] = 1 if (cyc % 3 == 2 and f > 0.9) else 0
        st["ms_since_touchdown"] = min(int(ph * period), 0xFFFF)
    # silent windows: each leg drops out for a while at its own time
    t0 = 3000 + 2700 * leg + 500 * recv
    valid = 0 if (t0 % 20000) <= t_ms % 20000 < (t0 % 20000) + 700 else 1
    if leg == recv:
        valid = t_ms // 1000 % 2  # the receiver's own entry: must be ignored
    # quantise to what goes on the bus
    for k in ("foot_x", "foot_z", "pep_x"):
        st[k] = dq(st[k])
    return {"valid": valid, "state": st}


def contributions(cfg, co, nb, v):
    """Which rule contributions of the float model are non-zero (for the flags)."""
    c = cfg["coordination"]
    leg = cfg["leg"]

    def entry(i):
        return None if i == C.NONE or not nb[i]["valid"] else nb[i]["state"]

    cau, ros, con = entry(C.caudal(leg)), entry(C.rostral(leg)), entry(C.contralateral(leg))
    f = 0
    if cau is not None and C.rule1(cfg, c["r1_ipsi"], cau) != 0.0:
        f |= F_R1
    if ros is not None and C.rule1(cfg, c["r1_rostral"], ros) != 0.0:
        f |= F_R1
    if cau is not None and C.rule2_output(c["r2_ipsi"], cau, co.bp_caudal.unit[5]) != 0.0:
        f |= F_R2_IPSI
    if con is not None and C.rule2_output(c["r2_contra"], con, co.bp_contra.unit[5]) != 0.0:
        f |= F_R2_CONTRA
    if ros is not None and C.rule3_ipsi(cfg, v, ros) != 0.0:
        f |= F_R3_IPSI
    if con is not None and C.rule1(cfg, c["r1_contra"], con) != 0.0:
        f |= F_R1_CONTRA
    r3c = C.rule3_contra(cfg, v, con) if con is not None else 0.0
    if r3c != 0.0:
        f |= F_R3_CONTRA
    if r3c < 0.0:
        f |= F_R3_CONTRA_BACK
    if ros is not None and C.rule4(cfg, v, ros) != 0.0:
        f |= F_R4
        if C.rule4(cfg, v, ros) == c["r4_max"]:
            f |= F_R4_CLIP
    pep = cfg["movement"]["pep_x"] + sum(co.shift[:3])
    if pep < c["pep_min_x"]:
        f |= F_PEP_CLIP_LO
    if pep > co.aep_x - c["min_step"]:
        f |= F_PEP_CLIP_HI
    return f


def run(recv):
    cfg = A.default_config(recv)
    co = C.Coordination(cfg)
    rows = []
    for k in range(TICKS):
        now = k * DT
        v = dq(speed(now))
        nb = [sender(i, recv, now, v) for i in range(6)]
        co.step(nb, v)
        rows.append((v, nb, list(co.shift), co.pep_x, co.aep_x, contributions(cfg, co, nb, v),
                     int(co.sender_lifting)))
    return cfg, rows


def main(out):
    L = []
    w = L.append
    w("/* Generated by tools/vectors/coordination.py from the float reference model: do not edit. */")
    w("#ifndef COORDINATION_VECTORS_H\n#define COORDINATION_VECTORS_H\n#include <stdint.h>")
    w(f"#define CV_TICKS {TICKS}\n#define CV_NRECV {len(RECEIVERS)}")
    for name, val in (("R1", F_R1), ("R2_IPSI", F_R2_IPSI), ("R2_CONTRA", F_R2_CONTRA),
                      ("R3_IPSI", F_R3_IPSI), ("R3_CONTRA", F_R3_CONTRA), ("R4", F_R4),
                      ("R4_CLIP", F_R4_CLIP), ("PEP_CLIP_LO", F_PEP_CLIP_LO),
                      ("PEP_CLIP_HI", F_PEP_CLIP_HI), ("R1_CONTRA", F_R1_CONTRA),
                      ("R3_CONTRA_BACK", F_R3_CONTRA_BACK)):
        w(f"#define CV_F_{name} {val}u")
    cfgs = [A.default_config(r) for r in RECEIVERS]  # some weights differ per segment
    w("/* the float model's config per receiver (Q16), checked against wn_config_default */")
    fields = [("pep_x", "movement"), ("aep_x", "movement")]
    fields += [(n, "coordination") for n in COORDINATION_PARAMS]
    for name, part in fields:
        vals = ", ".join(str(q16(cf[part][name])) for cf in cfgs)
        w(f"static const int32_t CV_CFG_{name.upper()}[CV_NRECV] = {{{vals}}};")
    w(f"#define CV_CFG_CONTROL_PERIOD_MS {cfgs[0]['movement']['control_period_ms']}")
    w("typedef struct { uint8_t valid, swing, gc; int32_t foot_x, foot_z, pep_x; uint16_t ms; uint8_t held; } cv_nb_t;")
    w("typedef struct { int32_t v; cv_nb_t nb[6]; int32_t shift[4], pep_x, aep_x; uint16_t flags; "
      "uint8_t yield; } cv_row_t;")
    w("static const uint8_t CV_RECV[CV_NRECV] = {%s};" % ",".join(map(str, RECEIVERS)))
    w("static const cv_row_t CV_ROWS[CV_NRECV][CV_TICKS] = {")
    for recv in RECEIVERS:
        _, rows = run(recv)
        w("{")
        for v, nb, sh, pep, aep, fl, yd in rows:
            nbs = ",".join(
                "{%d,%d,%d,%d,%d,%d,%d,%d}" % (e["valid"], e["state"]["swing"],
                                               e["state"]["ground_contact"], q16(e["state"]["foot_x"]),
                                               q16(e["state"]["foot_z"]), q16(e["state"]["pep_x"]),
                                               e["state"]["ms_since_touchdown"], e["state"]["held_back"])
                for e in nb)
            w("{%d,{%s},{%s},%d,%d,%du,%d}," % (q16(v), nbs, ",".join(str(q16(s)) for s in sh),
                                              q16(pep), q16(aep), fl, yd))
        w("},")
    w("};\n#endif")
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    main(sys.argv[1])
