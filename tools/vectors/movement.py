#!/usr/bin/env python3
"""Golden vectors of the tarsus movement (wn_leg_movement_step) from the float model.

The float model (host_sim/walknet_sim/reference/movement.py) drives a small scripted
leg: the measured foot follows the target with a lag (half the error per tick) and
stops at the ground; the stance ends when the foot reaches a PEP that changes from
step to step, the return stroke ends on ground contact after lowering, or when the
lowered foot finds no ground (a hole: ground 15 mm lower). On top: the state outputs
RS/PS are not always 0/1 (ramps after a transition, partial values as a mixed net
gives them), the AEP moves during swings (rule 4), sometimes behind the swinging foot
(lowering at once), the speed command walks through 0 (hold) and 0.03..0.25 m/s, and
now and then a transition happens with the foot away from the target (a slip: the
integrator must re-anchor), and in some power strokes the foot is held for 0.4 s (the
target must stop max_lead behind it). The config is reference/agent.py's default_config (checked
against wn_config_default by test_agent.c and by the test that reads this header).
Every input is rounded to Q16 and the float model is fed the rounded values.

Per row: the inputs, the float outputs (target, lowering flag) and the float state
after the step (the two low-pass outputs), so that the test can also run the C one step
at a time from the float model's state (teacher-forced) to isolate one tick's error.

usage: movement.py OUT.h
"""

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "host_sim"))

from walknet_sim.reference.qformat import dq, q16  # noqa: E402

from walknet_sim.reference import agent as A  # noqa: E402
from walknet_sim.reference import movement as M  # noqa: E402

LEG = 4  # R2 (the movement params are the same for every leg)
TICKS = 4000
DT = 10




def speed(t_ms):
    seq = (0.10, 0.03, 0.25, 0.0, 0.06, 0.18, 0.12, 0.22, 0.04, 0.15, 0.08, 0.20)
    i = (t_ms // 3300) % len(seq)
    if i == 6:  # a ramp inside one segment
        return 0.03 + 0.22 * ((t_ms % 3300) / 3300.0)
    return seq[i]


def main(out):
    cfg = A.default_config(LEG)
    p = cfg["movement"]
    h = p["stance_height"]
    foot = [dq(0.010), dq(-h)]
    mv = M.LegMovement(foot, False)
    rs_state = False  # the scripted state: return stroke?
    cycle = 0
    since = 0  # ticks since the last transition
    target = list(foot)
    rows = []
    for k in range(TICKS):
        now = k * DT
        v = dq(speed(now))
        pep = -0.040 - 0.004 * (cycle % 4)
        aep = 0.040 + (0.0, 0.008, -0.010, 0.004, -0.006)[cycle % 5]
        hole = cycle % 7 == 5  # no ground at the usual height this step
        ground = -h - (0.015 if hole else 0.0)
        # the plant: the foot follows the target with a lag and stops at the ground
        fx = foot[0] + 0.5 * (target[0] - foot[0])
        if not rs_state and cycle % 8 == 6 and 20 <= since < 60:
            fx = foot[0]  # held (Fig 7a): the target may run only max_lead away
        fz = max(foot[1] + 0.5 * (target[1] - foot[1]), ground)
        gc = fz <= ground + 0.0005
        # the state switches (as the state net would, one tick later than the sensor)
        transition = 0
        if not rs_state and fx <= pep and now > 200:
            rs_state, transition = True, 1
        elif rs_state and since >= 10 and mv.lowering and (
                gc or fz <= -(h + p["ground_search"]) + 0.003):
            rs_state, transition = False, 1
            cycle += 1
        # a spurious re-anchor in mid stance with the foot slipped 3 mm forward
        if not rs_state and not transition and cycle % 6 == 3 and since == 40:
            transition = 1
            fx += 0.003
        if transition:
            since = 0
        else:
            since += 1
        foot = [dq(fx), dq(fz)]
        # the state outputs 0..1: binary, or ramping in after a transition, or partial
        if cycle % 5 == 1:
            r = min(1.0, (since + 1) / 4.0)
        else:
            r = 1.0
        if cycle % 5 == 4:
            r *= 0.8
        rs, ps = (r, 1.0 - r) if rs_state else (1.0 - r, r)
        rs, ps = dq(rs), dq(ps)
        # the AEP moves during the swing (rule 4); now and then behind the foot
        aep_x = aep
        if rs_state and cycle % 4 == 2 and since > 8:
            aep_x = aep - 0.030
        elif rs_state and since > 5:
            aep_x = aep + 0.004 * math.sin(since / 3.0)
        aep_x = dq(aep_x)
        # a neighbour held back at its most posterior PEP (the hurry): every third step its
        # stance left runs down from 0.2 s through the lowering allowance to 0
        sl = dq(max(0.20 - 0.01 * since, 0.0)) if cycle % 3 == 1 else -1.0
        t = mv.step(p, foot, 1 if rs_state else 0, transition, rs, ps, v, aep_x, sl)
        target = list(t)
        rows.append((foot, 1 if rs_state else 0, transition, rs, ps, v, aep_x, sl, t, mv.lowering,
                     mv.rs_lp.y, mv.ps_lp.y))

    L = []
    w = L.append
    w("/* Generated by tools/vectors/movement.py from the float reference model: do not edit. */")
    w("#ifndef MOVEMENT_VECTORS_H\n#define MOVEMENT_VECTORS_H\n#include <stdint.h>")
    w(f"#define MV_LEG {LEG}\n#define MV_TICKS {TICKS}")
    w("/* the float model's config (Q16), checked against wn_config_default */")
    for name in ("stance_height", "pep_x", "aep_x", "swing_height", "swing_speed", "hurry_max", "height_gain",
                 "ground_search", "lowpass_tau_ms", "max_lead"):
        w(f"#define MV_CFG_{name.upper()} ({q16(p[name])})")
    w(f"#define MV_CFG_CONTROL_PERIOD_MS {p['control_period_ms']}")
    w(f"#define MV_FOOT0_X ({q16(rows[0][0][0])})\n#define MV_FOOT0_Z ({q16(-h)})")
    w("typedef struct { int32_t fx, fz; uint8_t rstroke, transition; int32_t rs, ps, v, aep_x, sl;")
    w("  int32_t tx, tz; uint8_t lowering; int32_t lrs, lps; } mv_row_t;")
    w("static const mv_row_t MV_ROWS[MV_TICKS] = {")
    for f, rsf, tr, rs, ps, v, aep_x, sl, t, low, lrs, lps in rows:
        w("{%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d,%d}," % (
            q16(f[0]), q16(f[1]), rsf, tr, q16(rs), q16(ps), q16(v), q16(aep_x), q16(sl),
            q16(t[0]), q16(t[1]), low, q16(lrs), q16(lps)))
    w("};\n#endif")
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    main(sys.argv[1])
