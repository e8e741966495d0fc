"""Q16 conversions of the test-vector generators (tools/vectors/*.py), in one place.

q16() rounds to nearest with ties away from zero, as fixed.h does, so a vector's input is
exactly the integer the C code is given; dq() is the float value of that integer.
"""

import math

ONE = 65536.0

COORDINATION_PARAMS = ("r1_ipsi", "r1_rostral", "r1_contra", "r2_ipsi", "r2_contra", "bp_tau_low_ms",
                       "bp_tau_high_ms", "r3_ipsi", "r3_ipsi_start", "r3_ipsi_log_v", "r3_contra",
                       "r3_contra_start", "r3_contra_v", "r3_contra_min", "r4_gain", "r4_v", "r4_max",
                       "v_ref", "pep_min_x", "min_step", "r3_width", "v_min_log")
"""The Q16 fields of wn_coordination_params_t, in the order the vector headers list them."""


def q16(v: float) -> int:
    s = v * ONE
    return int(math.floor(s + 0.5)) if s >= 0 else -int(math.floor(-s + 0.5))


def dq(v: float) -> float:
    """The float value of the Q16 number nearest to v."""
    return q16(v) / ONE
