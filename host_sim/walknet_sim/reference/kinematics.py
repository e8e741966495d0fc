"""Float reference of the leg kinematics: mirrors firmware/core/kinematics.c step for step.

Direct kinematics (Fig 4b): the tarsus is the sum of the three segment vectors, each
from the cosine and sine of the summed joint angles.

Inverse kinematics: the MMC net (Steinkuehler & Cruse 1998; walknet-parameters.md) with
R held at the target, damping d = 4 (weights 1/4 and 1/2), warm-started from the last
tick. The planar three-segment leg is redundant (three joints, two coordinates); the
net resolves the redundancy and a weak pull of the coxa vector L1 towards its rest
direction (1/16 per iteration) keeps the posture from drifting over step cycles. After
the bounded relaxation a closure step places femur and tibia exactly on the target
(the two-segment problem that remains once the net has chosen the coxa), so the
tarsus error does not depend on how far the relaxation got. Joint angles come from the
segment directions (atan2) and are clipped to the limits.

Units: m, rad (SI floats). Geometry: a dict with seg_len, joint_min, joint_max,
q_rest (as wn_leg_geometry_t), or any object with those attributes.
"""

import math

D = 4.0                # MMC damping: X' = (c1 + c2) / d + (d - 2) / d * X
PULL = 1.0 / 16.0      # coxa pull towards its rest direction, per iteration
NEWTON_BAND = 1.0 / 8.0  # |s - 1| within this: one Newton step of 1/sqrt, else exact
TARGET_CLAMP = 8.0     # target components clipped to +-8 m (keeps Q16 sums in range)


def _g(g, key):
    return g[key] if isinstance(g, dict) else getattr(g, key)


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1])


def _scale(a, s):
    return (a[0] * s, a[1] * s)


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def _wrap(a):
    """Into (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def segment_vectors(g, q):
    """L1, L2, L3 of the posture q (absolute angles are the running sums)."""
    lens = _g(g, "seg_len")
    out, a = [], 0.0
    for length, qi in zip(lens, q):
        a += qi
        out.append((length * math.cos(a), length * math.sin(a)))
    return out


def dk_foot(g, q):
    """Direct kinematics net of Fig 4b: tarsus (x, z) relative to the hip."""
    l1, l2, l3 = segment_vectors(g, q)
    return _add(_add(l1, l2), l3)


def angles_of(g, l1, l2, l3):
    """Joint angles from the segment directions, clipped to the joint limits.
    Returns (q, clipped)."""
    p1 = math.atan2(l1[1], l1[0])
    p2 = math.atan2(l2[1], l2[0])
    p3 = math.atan2(l3[1], l3[0])
    raw = (p1, _wrap(p2 - p1), _wrap(p3 - p2))
    lo, hi = _g(g, "joint_min"), _g(g, "joint_max")
    q = tuple(min(max(r, a), b) for r, a, b in zip(raw, lo, hi))
    return q, q != raw


def _rescale(v, length):
    """Back to the segment length: one Newton step of 1/sqrt when close (the usual
    case, lengths drift little per iteration), the exact factor otherwise."""
    s = _dot(v, v) / (length * length)
    if abs(s - 1.0) <= NEWTON_BAND:
        f = (3.0 - s) * 0.5
    else:
        n = math.sqrt(_dot(v, v))
        if n == 0.0:
            return (length, 0.0)
        f = min(length / n, 2.0)  # the C factor saturates just below 2 (Q30 in int32)
    return _scale(v, f)


def two_segment(base_to_target, a, b, sigma):
    """Closure: the first of two segments (lengths a, b) from a base to a target,
    with the second bent by the sign sigma of its relative joint angle.
    first = u W - sigma v W_perp with u = (a^2 - b^2 + |W|^2) / (2 |W|^2),
    v = sqrt(a^2 / |W|^2 - u^2) (the law of cosines without acos).
    Returns (first, reachable)."""
    w = base_to_target
    w2 = _dot(w, w)
    if w2 == 0.0:
        return (a, 0.0), False
    u = (a * a - b * b + w2) / (2.0 * w2)
    v2 = a * a / w2 - u * u
    wp = (-w[1], w[0])
    if v2 <= 0.0:  # out of reach (stretched or folded): segments along W
        n = math.sqrt(w2)
        u = a / n if u > 0.0 else -a / n
        return _scale(w, u), False
    v = math.sqrt(v2)
    return _sub(_scale(w, u), _scale(wp, sigma * v)), True


def repair_limits(g, target, q):
    """A femur or tibia angle was clipped: keep the coxa and come as close to the
    target as the limits allow (mirrors repair_limits in kinematics.c)."""
    lens, lo, hi = _g(g, "seg_len"), _g(g, "joint_min"), _g(g, "joint_max")
    q = list(q)
    l1 = (lens[0] * math.cos(q[0]), lens[0] * math.sin(q[0]))
    w = _sub(target, l1)
    aw = math.atan2(w[1], w[0])
    if q[2] in (lo[2], hi[2]):
        v = (lens[1] + lens[2] * math.cos(q[2]), lens[2] * math.sin(q[2]))
        q[1] = min(max(_wrap(aw - math.atan2(v[1], v[0]) - q[0]), lo[1]), hi[1])
    a2 = _wrap(q[0] + q[1])
    r3 = _sub(w, (lens[1] * math.cos(a2), lens[1] * math.sin(a2)))
    q[2] = min(max(_wrap(math.atan2(r3[1], r3[0]) - a2), lo[2]), hi[2])
    return tuple(q)


class Mmc:
    """The MMC state of wn_mmc_t: L1 L2 L3 D1 D2 R."""

    def __init__(self, g, q):
        self.init(g, q)

    def init(self, g, q):
        self.l = segment_vectors(g, q)
        self.d1 = _add(self.l[0], self.l[1])
        self.d2 = _add(self.l[1], self.l[2])
        self.r = _add(self.d1, self.l[2])

    def residual(self, target):
        """Largest coordinate of (L1 + L2 + L3) - target (the early-stop test)."""
        s = _add(_add(self.l[0], self.l[1]), self.l[2])
        return max(abs(s[0] - target[0]), abs(s[1] - target[1]))

    def iterate(self, g, target, l1_rest, hold_l3=None, pull=True):
        """One MMC step with R held at target (and L3 held if given)."""
        l1, l2, l3 = self.l
        d1, d2, r = self.d1, self.d2, target
        w, m = 1.0 / D, (D - 2.0) / D
        n1 = _add(_scale(_add(_sub(d1, l2), _sub(r, d2)), w), _scale(l1, m))
        n2 = _add(_scale(_add(_sub(d1, l1), _sub(d2, l3)), w), _scale(l2, m))
        n3 = _add(_scale(_add(_sub(d2, l2), _sub(r, d1)), w), _scale(l3, m))
        nd1 = _add(_scale(_add(_add(l1, l2), _sub(r, l3)), w), _scale(d1, m))
        nd2 = _add(_scale(_add(_sub(r, l1), _add(l2, l3)), w), _scale(d2, m))
        lens = _g(g, "seg_len")
        if pull:
            n1 = _add(n1, _scale(_sub(l1_rest, n1), PULL))
        if hold_l3 is None:
            n3 = _rescale(n3, lens[2])
        else:
            n3 = hold_l3
        self.l = [_rescale(n1, lens[0]), _rescale(n2, lens[1]), n3]
        self.d1, self.d2, self.r = nd1, nd2, target

    def _solve(self, g, target, max_iter, tol, hold_l3_angle):
        target = tuple(min(max(c, -TARGET_CLAMP), TARGET_CLAMP) for c in target)
        lens = _g(g, "seg_len")
        qr = _g(g, "q_rest")
        l1_rest = (lens[0] * math.cos(qr[0]), lens[0] * math.sin(qr[0]))
        hold = None
        if hold_l3_angle is not None:
            hold = (lens[2] * math.cos(hold_l3_angle), lens[2] * math.sin(hold_l3_angle))
            self.l[2] = hold
        # the pull only where the leg is redundant: targets within the total length
        pull = hold is None and _dot(target, target) < sum(lens) ** 2
        used = 0
        while used < max_iter and self.residual(target) > tol:
            self.iterate(g, target, l1_rest, hold, pull)
            used += 1
        # Closure: the net chose the proximal segment (the coxa direction, clipped to
        # its limits, at its exact length); place femur and tibia exactly.
        if hold is None:
            q0 = math.atan2(self.l[0][1], self.l[0][0])
            q0 = min(max(q0, _g(g, "joint_min")[0]), _g(g, "joint_max")[0])
            l1 = (lens[0] * math.cos(q0), lens[0] * math.sin(q0))
            l2, ok = two_segment(_sub(target, l1), lens[1], lens[2], -1.0)
            l3 = _sub(_sub(target, l1), l2)
        else:
            l3 = hold
            l1, ok = two_segment(_sub(target, l3), lens[0], lens[1], 1.0)
            l2 = _sub(_sub(target, l3), l1)
        q, clipped = angles_of(g, l1, l2, l3)
        if clipped and hold is None:
            q = repair_limits(g, target, q)
        if clipped or not ok:
            self.init(g, q)
        else:
            self.l = [l1, l2, l3]
            self.d1 = _add(l1, l2)
            self.d2 = _add(l2, l3)
            self.r = target
        return q, used

    def inverse(self, g, target, max_iter, tol):
        """wn_mmc_inverse: returns (q, iterations used)."""
        return self._solve(g, target, max_iter, tol, None)

    def inverse_hold_l3(self, g, target, l3_angle, max_iter, tol):
        """wn_mmc_inverse_hold_l3: the mixed problem, R and the tibia direction held."""
        return self._solve(g, target, max_iter, tol, l3_angle)

    def angles(self, g):
        return angles_of(g, *self.l)[0]
