"""Float reference of coordination mechanisms 1-4 (paper section 2, Fig 5, Fig 6).

Mirrors firmware/core/coordination.c in double precision (metres, m/s, seconds).
Every influence is a function of the SENDER's broadcast state (a dict or object with
swing, ground_contact, foot_x, foot_z, pep_x, ms_since_touchdown) plus the receiver's
own weights; the sender's default PEP/AEP are the common robot configuration.
"""

import math

from . import filters as _filters

LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")
NONE = 6


def rostral(leg):
    """Next leg in front on the same side (NONE for a front leg)."""
    return NONE if leg % 3 == 0 else leg - 1


def caudal(leg):
    """Next leg behind on the same side (NONE for a hind leg)."""
    return NONE if leg % 3 == 2 else leg + 1


def contralateral(leg):
    return (leg + 3) % 6


def _get(s, name):
    return s[name] if isinstance(s, dict) else getattr(s, name)


def _in_stance(s):
    """The sender is in its power stroke with ground contact (sender_in_stance of
    coordination.c): rules 1 and 3 and rule 1 one tick ahead read this."""
    return not _get(s, "swing") and bool(_get(s, "ground_contact"))


def stance_fraction(cfg, foot_x):
    """How far a sender is through its stance: 0 at the default AEP, 1 at the default PEP."""
    m = cfg["movement"]
    return (m["aep_x"] - foot_x) / (m["aep_x"] - m["pep_x"])


def rule1(cfg, w, s):
    """Rule 1: while the caudal leg has no ground contact / swings, PEP moved back."""
    if _in_stance(s):
        return 0.0
    return w


def rule2_input(cfg, s):
    """Input of the band-pass: the sender's position against its default PEP, gated by GC."""
    if not _get(s, "ground_contact"):
        return 0.0
    return _get(s, "foot_x") - cfg["movement"]["pep_x"]


def rule2_output(w, s, bp_out):
    """Rectified band-pass output times the weight, zero while the sender has no GC."""
    if not _get(s, "ground_contact"):
        return 0.0
    return w * max(bp_out, 0.0)


def _ramp(cfg, gain, frac, threshold, lo=0.0):
    """The NL characteristic of Fig 5: a ramp of width r3_width starting at the
    threshold, clipped to [lo * gain, gain] (gain is the largest shift in m)."""
    c = cfg["coordination"]
    r = (frac - threshold) / c["r3_width"]
    return gain * min(max(r, lo), 1.0)


def rule3_ipsi(cfg, v, s):
    """Rule 3 from the rostral leg: zero while it is lifted; in its power stroke a
    ramp of its stance fraction whose threshold falls logarithmically with v."""
    c = cfg["coordination"]
    if not _in_stance(s):
        return 0.0
    vv = max(v, c["v_min_log"])
    th = c["r3_ipsi_start"] - c["r3_ipsi_log_v"] * math.log2(vv / c["v_ref"])
    return _ramp(cfg, c["r3_ipsi"], stance_fraction(cfg, _get(s, "foot_x")), th)


def rule3_contra(cfg, v, s):
    """Contralateral rule 3: the same ramp, threshold linear in v, clipped below at
    r3_contra_min (< 0: a sender early in its stance moves the PEP back)."""
    c = cfg["coordination"]
    if c["r3_contra"] == 0.0 or not _in_stance(s):
        return 0.0
    th = c["r3_contra_start"] - c["r3_contra_v"] * v
    return _ramp(cfg, c["r3_contra"], stance_fraction(cfg, _get(s, "foot_x")), th,
                 c["r3_contra_min"])


def rule4(cfg, v, s):
    """Rule 4 (targeting): the AEP follows the rostral foot's offset from mid-stroke
    with a gain linear in v (LC), clipped in the positive range only."""
    c = cfg["coordination"]
    m = cfg["movement"]
    if not _in_stance(s):
        return 0.0
    mid = 0.5 * (m["aep_x"] + m["pep_x"])
    gain = c["r4_gain"] + c["r4_v"] * v
    return min(gain * (_get(s, "foot_x") - mid), c["r4_max"])


def _entry(nb, i):
    """The state heard from leg i, None if there is none or it is not valid."""
    if i == NONE or not nb[i]["valid"]:
        return None
    return nb[i]["state"]


class Coordination:
    """Receiver-side state of the coordination mechanisms of one leg."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.bp_caudal = _filters.BandPass()
        self.bp_contra = _filters.BandPass()
        self.shift = [0.0, 0.0, 0.0, 0.0]
        self.pep_x = cfg["movement"]["pep_x"]
        self.aep_x = cfg["movement"]["aep_x"]
        self.yield_gap = [None, None]  # foot_x - pep_x last heard: caudal, contralateral sender
        self.sender_lifting = False    # rule 1 one tick ahead: see _senders_lifting()
        self.partner_gap = None        # m, the gap of a partner about to lift (None: none)
        self.neighbour_must_lift = False  # a neighbour lifts now, whatever holds it: _must_lift()
        self.stance_left = -1.0  # s until a neighbour held back at pep_min_x must lift: step()

    def step(self, nb, v):
        """nb: list of 6 entries (dict with 'valid' and 'state') indexed by leg."""
        cfg = self.cfg
        c = cfg["coordination"]
        m = cfg["movement"]
        dt = m["control_period_ms"]
        leg = cfg["leg"]
        s = [0.0, 0.0, 0.0, 0.0]
        cau, ros, con = caudal(leg), rostral(leg), contralateral(leg)

        e_cau, e_ros, e_con = _entry(nb, cau), _entry(nb, ros), _entry(nb, con)
        # Rule 2: the band-pass nets run every tick; an invalid sender feeds 0.
        x_cau = rule2_input(cfg, e_cau) if e_cau is not None else 0.0
        x_con = rule2_input(cfg, e_con) if e_con is not None else 0.0
        bp_cau = self.bp_caudal.step(x_cau, c["bp_tau_low_ms"], c["bp_tau_high_ms"], dt)
        bp_con = self.bp_contra.step(x_con, c["bp_tau_low_ms"], c["bp_tau_high_ms"], dt)
        if e_cau is not None:
            s[0] += rule1(cfg, c["r1_ipsi"], e_cau)
            s[1] += rule2_output(c["r2_ipsi"], e_cau, bp_cau)
        if e_con is not None:
            s[0] += rule1(cfg, c["r1_contra"], e_con)  # an addition to the paper
            s[1] += rule2_output(c["r2_contra"], e_con, bp_con)
            s[2] += rule3_contra(cfg, v, e_con)
        if e_ros is not None:
            s[0] += rule1(cfg, c["r1_rostral"], e_ros)  # an addition to the paper
            s[2] += rule3_ipsi(cfg, v, e_ros)
            s[3] += rule4(cfg, v, e_ros)
        self.shift = s
        # influence 4 is clipped in the positive range (r4_max); the negative range is bounded
        # by the workspace: AEP >= pep_min_x + min_step (coordination.c)
        self.aep_x = max(m["aep_x"] + s[3], c["pep_min_x"] + c["min_step"])
        pep = m["pep_x"] + s[0] + s[1] + s[2]
        self.pep_x = min(max(pep, c["pep_min_x"]), self.aep_x - c["min_step"])
        self.sender_lifting, self.partner_gap = self._senders_lifting(e_cau, e_con, v)
        self.neighbour_must_lift = any(self._must_lift(e, v) for e in (e_cau, e_ros, e_con))
        gaps = [max(_get(e, "foot_x") - _get(e, "pep_x"), 0.0) for e in (e_cau, e_ros, e_con) if self._held_back(e)]
        # stance_left of coordination.c: the nearest held-back neighbour's travel over v
        self.stance_left = min(gaps) / v if gaps and v >= 0.001 else -1.0
        return self.pep_x, self.aep_x

    def _travel(self, v):
        """v dt, m (v clipped to [0, 100 m/s], as coordination.c does)."""
        return min(max(v, 0.0), 100.0) * self.cfg["movement"]["control_period_ms"] / 1000.0

    def _held_back(self, s):
        """held_back of coordination.c: the neighbour s, in stance, says that its PEP is at its
        own most posterior position (held_back in its state)."""
        return s is not None and _in_stance(s) and bool(_get(s, "held_back"))

    def _must_lift(self, s, v):
        """must_lift of coordination.c: s is held back and its foot within one tick of travel
        of its PEP."""
        return self._held_back(s) and _get(s, "foot_x") - _get(s, "pep_x") <= self._travel(v)

    def _lift_gap(self, k, s, v, w):
        """sender_lift_gap of coordination.c: if the sender, in stance, closes the gap
        between its foot and the PEP it broadcast within one tick (at the rate it closed in the
        last tick, at least v dt), that gap; else None. k: its slot in the gap memory; w: the
        weight of the rule 1 anticipated (0: off)."""
        if s is None or not _in_stance(s):
            self.yield_gap[k] = None
            return None
        gap = _get(s, "foot_x") - _get(s, "pep_x")
        closing = self._travel(v)
        if self.yield_gap[k] is not None:
            closing = max(closing, self.yield_gap[k] - gap)
        self.yield_gap[k] = gap
        return gap if (w != 0.0 and gap <= closing) else None

    def _senders_lifting(self, e_cau, e_con, v):
        """senders_lifting of coordination.c: (sender_lifting, partner_gap) from the caudal
        leg e_cau and the contralateral partner e_con (partner_gap None: not lifting); off when
        r1_yield is 0. Both every tick, so that their gaps stay current."""
        c = self.cfg["coordination"]
        cau = self._lift_gap(0, e_cau, v, c["r1_ipsi"])
        con = self._lift_gap(1, e_con, v, c["r1_contra"])
        on = bool(c["r1_yield"])
        return on and cau is not None, con if on else None
