"""Float reference of one leg agent (paper Figs 4a, 5): mirrors firmware/core/leg_agent.c.

One tick: joint sensors -> direct kinematics -> foot; neighbour table -> coordination
-> PEP, AEP; PEP/AEP sensory units -> state net -> low-pass -> leg movement -> tarsus
target -> MMC inverse kinematics -> joint targets; own state for broadcast.

default_config(leg) holds the same numbers as firmware/core/config.c
(wn_config_default) in SI floats; tests/firmware/test_agent.c checks that the two agree
(the vector header carries this config).
"""

from . import coordination as _coord
from . import kinematics as _kin
from . import movement as _move
from . import state_net as _sn

MS_SINCE_TOUCHDOWN_MAX = 0xFFFF
GROUND_MISSED_TOL = 0.003  # m, GROUND_MISSED_TOL of leg_agent.c
HELD_STILL = 0.003         # m, HELD_STILL of leg_agent.c (a held foot moves less)

# Which state net: wn_state_net_kind_t order.
_KIND = {0: "excitatory", 1: "inhibitory", 2: "mixed"}


def default_config(leg):
    """The defaults of wn_config_default(cfg, leg), in SI units (see docs/firmware.md section 3)."""
    seg = leg % 3  # 0 front, 1 middle, 2 hind
    hip_x = (0.150, 0.000, -0.150)[seg]
    L = 0.080
    coord = {
        "r1_ipsi": -0.060,          # 0.75 L back while the caudal leg swings
        "r1_rostral": -0.050,       # 0.625 L back while the rostral leg swings (an addition)
        "r1_contra": -0.030,        # 0.375 L back while the contralateral leg swings (an addition)
        "r1_yield": 3,              # rule 1 one tick ahead (an addition): ticks to wait for a sender about to lift
        "r2_ipsi": 1.500 if seg == 0 else 1.000,  # gain on the rectified band-pass output
        "r2_contra": 0.400,
        "bp_tau_low_ms": 40.0,
        "bp_tau_high_ms": 120.0,
        "r3_ipsi": 0.030,           # largest forward shift, m
        "r3_ipsi_start": 0.500,     # stance fraction where the ramp starts at v_ref
        "r3_ipsi_log_v": 0.250,     # threshold falls by this per doubling of v
        "r3_contra": 0.030,
        "r3_contra_start": 0.500,
        "r3_contra_v": 2.000,       # threshold falls by this per m/s
        "r3_contra_min": -0.500,    # lower clip of the contralateral ramp, units of r3_contra
        "r3_width": 0.250,          # width of the NL ramp, stance fraction
        "r4_gain": 0.125,
        "r4_v": 0.500,             # gain grows by this per m/s (LC), s/m
        "r4_max": 0.010,
        "v_ref": 0.100,
        "v_min_log": 0.010,
        "pep_min_x": -0.060,
        "min_step": 0.020,
    }
    return {
        "leg": leg,
        "state_net": 0,
        "geometry": {
            "hip_x": hip_x,
            "hip_z": 0.0,
            "seg_len": (0.040, 0.080, 0.100),
            "joint_min": (-2.600, 0.000, -2.900),
            "joint_max": (-0.500, 2.800, -0.500),
            "q_rest": (-1.571, 1.454, -2.373),
        },
        "movement": {
            "stance_height": 0.110,
            "pep_x": -L / 2,
            "aep_x": L / 2,
            "swing_height": 0.040,
            "swing_speed": 0.400,
            "hurry_max": 1.5,
            "height_gain": 30.0,
            "ground_search": 0.020,
            "lowpass_tau_ms": 30.0,
            "max_lead": 0.010,
            "control_period_ms": 10,
            "min_swing_ms": 100,
            # the leg that cannot lift or land (additions, leg_agent.c; 0 = off each)
            "blocked_swing_ms": 300,
            "blocked_back": 0.010,
            "held_gives_way": 1,
            "ground_missed_ends": 1,
            "touchdown_needs_lift": 1,
            "anchor_until_lift": 1,
        },
        "coordination": coord,
        "mmc_iterations": 5,
        "mmc_tol": 13 / 65536.0,
        "stale_after_ms": 50,
    }


def paper_config(leg):
    """wn_config_paper(cfg, leg): the defaults with every addition off (config.c)."""
    cfg = default_config(leg)
    cfg["movement"].update(hurry_max=1.0, max_lead=0.0, min_swing_ms=0, blocked_swing_ms=0,
                           blocked_back=0.0, held_gives_way=0, ground_missed_ends=0,
                           touchdown_needs_lift=0, anchor_until_lift=0)
    cfg["coordination"].update(r1_rostral=0.0, r1_contra=0.0, r1_yield=0, r3_contra_min=0.0,
                               r2_ipsi=1.0)
    return cfg


def idle_state():
    return {"swing": 0, "ground_contact": 0, "foot_x": 0.0, "foot_z": 0.0, "pep_x": 0.0,
            "ms_since_touchdown": 0, "held_back": 0}


class Agent:
    """One leg; step() is the float twin of wn_agent_step()."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.started = False
        self.coord = _coord.Coordination(cfg)
        self.net = None
        self.move = None
        self.mmc = None
        self.foot = (0.0, 0.0)
        self.ground_contact = 0
        self.touchdown_ms = 0
        self.liftoff_ms = 0
        self.liftoff_foot = (0.0, 0.0)
        self.left_ground = 0
        self.after_block = False
        self.block_x = 0.0
        self.yielded = 0
        self.last_gap = 0.0  # foot_x - pep_x of the last tick, m
        self.steps = 0

    def _blocked(self, now, foot):
        """return_stroke_blocked of leg_agent.c, for a return stroke still on the ground."""
        p = self.cfg["movement"]
        t = now - self.liftoff_ms
        moved = (abs(foot[0] - self.liftoff_foot[0]) >= HELD_STILL or
                 abs(foot[1] - self.liftoff_foot[1]) >= HELD_STILL)
        return ((p["blocked_swing_ms"] != 0 and moved and t >= p["blocked_swing_ms"]) or
                bool(p["held_gives_way"] and self.coord.neighbour_must_lift))

    def step(self, now, joint_angle, ground_contact, walk, speed, nb):
        """nb: 6 entries {'valid': 0/1, 'state': dict}. Returns a dict like wn_agent_output_t."""
        cfg = self.cfg
        g = cfg["geometry"]
        p = cfg["movement"]
        foot = _kin.dk_foot(g, joint_angle)
        gc = 1 if ground_contact else 0
        if not self.started:
            self.started = True
            rs = not gc
            self.net = _sn.StateNet(_KIND[cfg["state_net"]], start_in_return_stroke=rs)
            self.move = _move.LegMovement(foot, rs)
            self.mmc = _kin.Mmc(g, joint_angle)
            self.touchdown_ms = now
            self.liftoff_ms = now
            self.liftoff_foot = foot
            self.left_ground = 1 if rs else 0
            self.last_gap = foot[0] - p["pep_x"]
        self.foot = foot
        self.ground_contact = gc
        v = max(speed, 0.0) if walk else 0.0
        pep_x, aep_x = self.coord.step(nb, v)
        swing = self.net.in_return_stroke()
        if swing and not gc:
            self.left_ground = 1  # a touchdown needs a foot that was off the ground
        # after a blocked return stroke, the next starts only once the foot has moved back
        pep_reached = ((not swing) and walk and foot[0] <= pep_x and
                       (not self.after_block or foot[0] <= self.block_x - p["blocked_back"]))
        # rule 1 one tick ahead: wait, at most r1_yield ticks in a row, for a sender about to lift
        if (pep_reached and self.yielded < cfg["coordination"]["r1_yield"] and
                (self.coord.sender_lifting or
                 (self.coord.partner_gap is not None and self.coord.partner_gap < self.last_gap))):
            pep_reached, self.yielded = False, self.yielded + 1
        else:
            self.yielded = 0
        # a foot lowered to the end of its search without ground ends the return stroke
        ground_missed = (p["ground_missed_ends"] and self.move.lowering and not gc and
                         foot[1] <= -(p["stance_height"] + p["ground_search"]) + GROUND_MISSED_TOL)
        # a return stroke whose foot never left the ground ends after blocked_swing_ms if the
        # foot moves, and once a neighbour must lift whether it moves or not (min_swing_ms below)
        blocked = swing and gc and not self.left_ground and self._blocked(now, foot)
        touchdown = gc and (self.left_ground or not p["touchdown_needs_lift"])
        aep_reached = (swing and (ground_missed or blocked or
                                  (touchdown and (self.move.lowering or foot[0] >= aep_x)))
                       and now - self.liftoff_ms >= p["min_swing_ms"])
        self.net.step(bool(pep_reached), bool(aep_reached))
        swing_now = self.net.in_return_stroke()
        transition = swing_now != swing
        if transition:
            if swing_now:
                self.liftoff_ms = now
                self.liftoff_foot = foot
                self.left_ground = 0 if gc else 1
            else:
                self.touchdown_ms = now
                self.steps += 1
                self.after_block = bool(blocked)
                self.block_x = foot[0]
        # a return stroke whose foot is still on the ground stays anchored to the foot
        reanchor = transition or bool(p["anchor_until_lift"] and swing_now and not self.left_ground)
        target = self.move.step(p, foot, swing_now, reanchor, self.net.rs01(),
                                self.net.ps01(), v, aep_x, self.coord.stance_left)
        q, iters = self.mmc.inverse(g, target, cfg["mmc_iterations"], cfg["mmc_tol"])
        since = min(now - self.touchdown_ms, MS_SINCE_TOUCHDOWN_MAX)
        self.last_gap = foot[0] - pep_x
        return {
            "joint_target": tuple(q),
            "own": {"swing": 1 if swing_now else 0, "ground_contact": gc,
                    "foot_x": foot[0], "foot_z": foot[1], "pep_x": pep_x,
                    "ms_since_touchdown": since,
                    "held_back": 1 if pep_x <= cfg["coordination"]["pep_min_x"] else 0},
            "aep_x": aep_x,
            "foot_target": target,
            "mmc_iterations": iters,
        }
