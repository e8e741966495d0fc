"""Float reference of the tarsus movement of one leg (paper section 2, Figs 2, 4a).

Mirrors firmware/core/leg_movement.c in double precision (m, m/s, s). The commanded
tarsus position is the integrator of Fig 2; it is re-anchored to the measured foot at
every state transition so it cannot wind up.
"""

from . import filters as _filters

HURRY_LOWER_S = 0.040  # HURRY_LOWER_MS of leg_movement.c


def swing_speed(p, x, aep_x, stance_left):
    """wn_leg_movement_swing_speed: swing_speed, or, while a neighbour must lift in
    stance_left s (>= 0), the speed that reaches the AEP HURRY_LOWER_S before then, at most
    hurry_max * swing_speed (the hurry, an addition to the paper)."""
    fastest = p["swing_speed"] * p["hurry_max"]
    dist = aep_x - x
    if stance_left < 0.0 or dist <= 0.0:
        return p["swing_speed"]
    t = stance_left - HURRY_LOWER_S
    if t <= 0.0:
        return fastest
    return max(p["swing_speed"], min(dist / t, fastest))


class LegMovement:
    def __init__(self, foot, in_return_stroke):
        self.rs_lp = _filters.LowPass(1.0 if in_return_stroke else 0.0)
        self.ps_lp = _filters.LowPass(0.0 if in_return_stroke else 1.0)
        self.target = [foot[0], foot[1]]
        self.lowering = 0

    def step(self, p, foot, return_stroke, transition, rs, ps, v, aep_x, stance_left=-1.0):
        """One tick. p: movement params (dict, SI units); foot: measured (x, z);
        rs, ps: state outputs 0..1; v: speed command (0 = hold); aep_x: current AEP;
        stance_left: s until a neighbour must lift (Coordination.stance_left), -1 none.
        Returns the tarsus target (x, z)."""
        dt_ms = p["control_period_ms"]
        dt = dt_ms / 1000.0
        lrs = self.rs_lp.step(rs, p["lowpass_tau_ms"], dt_ms)
        lps = self.ps_lp.step(ps, p["lowpass_tau_ms"], dt_ms)
        if transition:
            self.target = [foot[0], foot[1]]
            self.lowering = 0
        k = min(p["height_gain"] * dt, 1.0)
        tx, tz = self.target
        if not return_stroke:
            tx = tx - v * lps * dt
            if p["max_lead"] > 0:  # 0: unbounded (the paper)
                tx = min(max(tx, foot[0] - p["max_lead"]), foot[0] + p["max_lead"])
            tz = tz + k * (-p["stance_height"] - tz)
        else:
            if not self.lowering and tx >= aep_x:
                self.lowering = 1
            if tx < aep_x:
                tx = min(tx + swing_speed(p, tx, aep_x, stance_left) * lrs * dt, aep_x)
            if self.lowering:
                zref = -p["stance_height"] - p["ground_search"]
            else:
                zref = -p["stance_height"] + p["swing_height"]
            tz = tz + k * (zref - tz)
        self.target = [tx, tz]
        return (tx, tz)
