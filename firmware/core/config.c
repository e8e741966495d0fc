/*
 * config.c - the documented robot-scale defaults of one leg agent (wn_config_default)
 * and the neighbour relations of the coordination network (paper Fig 5).
 *
 * Units: metres, radians, m/s, ms; every number is Q16 (fixed.h) written as integer
 * milli-units, so no floating-point literal appears. L = aep_x - pep_x = 0.080 m is the
 * default step length; the coordination weights of
 * ../shared/reference/walknet-parameters.md are fractions of L and were scaled by it,
 * then tuned on tests/firmware/test_walk_kinematic.c and in the Box2D simulator
 * (docs/firmware.md lists every value, its unit and why). host_sim/walknet_sim/reference/agent.py holds the same numbers;
 * tests/firmware/test_agent.c checks that they agree.
 */
#include "walknet/config.h"

#include <stddef.h>

static const char *const leg_names[WN_LEG_COUNT] = {"L1", "L2", "L3", "R1", "R2", "R3"};

/* Hip x of front, middle, hind legs in the body frame, m. */
static const int32_t hip_x_milli[3] = {150, 0, -150};

void wn_config_default(wn_config_t *cfg, wn_leg_id_t leg)
{
    const int seg = (int)leg % 3; /* 0 front, 1 middle, 2 hind */
    wn_leg_geometry_t *g = &cfg->geometry;
    wn_movement_params_t *m = &cfg->movement;
    wn_coordination_params_t *c = &cfg->coordination;

    cfg->leg = leg;
    cfg->state_net = WN_STATE_NET_EXCITATORY;

    g->hip_x = WN_Q16_MILLI(hip_x_milli[seg]);
    g->hip_z = 0;
    g->seg_len[0] = WN_Q16_MILLI(40);
    g->seg_len[1] = WN_Q16_MILLI(80);
    g->seg_len[2] = WN_Q16_MILLI(100);
    g->joint_min[0] = WN_Q16_MILLI(-2600);
    g->joint_max[0] = WN_Q16_MILLI(-500);
    g->joint_min[1] = WN_Q16_MILLI(0);
    g->joint_max[1] = WN_Q16_MILLI(2800);
    g->joint_min[2] = WN_Q16_MILLI(-2900);
    g->joint_max[2] = WN_Q16_MILLI(-500);
    /* Foot at (0, -0.110): mid-stroke at stance height. */
    g->q_rest[0] = WN_Q16_MILLI(-1571);
    g->q_rest[1] = WN_Q16_MILLI(1454);
    g->q_rest[2] = WN_Q16_MILLI(-2373);

    m->stance_height = WN_Q16_MILLI(110);
    /* The same on both sides: left and right legs are built alike, and whatever
     * breaks the symmetry of a same-x start (Fig 7b) comes from the world. */
    m->pep_x = WN_Q16_MILLI(-40);
    m->aep_x = WN_Q16_MILLI(40);
    m->swing_height = WN_Q16_MILLI(40);
    m->swing_speed = WN_Q16_MILLI(400);
    m->hurry_max = WN_Q16_MILLI(1500);
    m->height_gain = WN_Q16_INT(30);
    m->ground_search = WN_Q16_MILLI(20);
    m->lowpass_tau_ms = WN_Q16_INT(30);
    m->max_lead = WN_Q16_MILLI(10);
    m->control_period_ms = 10;
    m->min_swing_ms = 100;
    /* The leg that cannot lift or land (leg_agent.c, docs/firmware.md section 3): about one
     * normal swing on the ground before a sliding return stroke gives up, and 10 mm of power
     * stroke before the next try. */
    m->blocked_swing_ms = 300;
    m->blocked_back = WN_Q16_MILLI(10);
    m->held_gives_way = 1;
    m->ground_missed_ends = 1;
    m->touchdown_needs_lift = 1;
    m->anchor_until_lift = 1;

    c->r1_ipsi = WN_Q16_MILLI(-60);        /* -0.75 L */
    /* Not in the paper: a leg does not start its return stroke while the leg in front swings
     * either. Without it, a rule-2 pulse from the leg behind could start a middle leg's swing
     * during its front neighbour's, and random starts at fast speed kept front and middle legs
     * swinging together for seconds (docs/experiments.md, experiment 4). */
    c->r1_rostral = WN_Q16_MILLI(-50);     /* -0.625 L: the stronger rule-2 pulse below
                                            * outweighed -0.25 L after a held front leg */
    /* Not in the paper either (its contralateral influences are 2 and 3), but in the later
     * Walknet: a leg does not start its return stroke while its contralateral partner swings.
     * With the lower branch of the contralateral rule 3 (r3_contra_min) it inhibits a leg
     * from its partner's lift-off to the partner's mid-stance, so that contralateral
     * alternation (phase 0.5) attracts from both sides; with excitation alone a second,
     * tetrapod-like pattern at phase 0.28 was stable at slow speed (docs/experiments.md,
     * experiment 3). */
    c->r1_contra = WN_Q16_MILLI(-30);      /* -0.375 L */
    /* Not in the paper: each leg sees its neighbours' last tick, so two legs that reach their
     * PEPs in the same tick both lift, and stay in phase; in the lockstep simulator one
     * random start kept every contralateral pair in phase for 20 s. Rule 1 one tick ahead
     * parts such a tie (docs/experiments.md, experiment 4). A leg waits up to 3 ticks while the
     * sender still looks about to lift: its gap can close a tick later than its rate said, and
     * a leg that waited one tick only then lifted with it (experiment 3). */
    c->r1_yield = 3;
    /* Peak about 0.5 L, the later Walknet's value; a front leg has no rostral neighbour
     * whose rule 3 could help it back into its slot after a disturbance, so it gets more (an
     * addition: the paper gives no leg its own gain; wn_config_paper sets 1.0 for all). */
    c->r2_ipsi = seg == 0 ? WN_Q16_MILLI(1500) : WN_Q16_MILLI(1000);
    /* 0.4 and rule 3 between the middle legs too: with 0.25 and no middle-leg rule 3
     * (the public variants' choice) a same-x start at 0.16-0.18 m/s locked the front and
     * middle pairs nearly in phase in the Box2D world (docs/firmware.md, tuning). */
    c->r2_contra = WN_Q16_MILLI(400);
    c->bp_tau_low_ms = WN_Q16_INT(40);
    c->bp_tau_high_ms = WN_Q16_INT(120);
    c->r3_ipsi = WN_Q16_MILLI(30);          /* 0.375 L */
    c->r3_ipsi_start = WN_Q16_MILLI(500);
    c->r3_ipsi_log_v = WN_Q16_MILLI(250);
    /* Section 2: "Influences (2) and (3) are also active between contralateral legs":
     * every segment, the middle one included. */
    c->r3_contra = WN_Q16_MILLI(30);
    c->r3_contra_start = WN_Q16_MILLI(500);
    c->r3_contra_v = WN_Q16_INT(2);
    /* An addition (0 in wn_config_paper). The NL characteristic's clip (Fig 5) is not given in
     * the paper: clipped below 0 the ramp
     * continues below its threshold, so a partner early in its stance holds the PEP back; at
     * -0.5 (half of r3_contra), with r1_yield 3, no held leg of experiment 3 takes more than 2
     * steps to come back (-1: 1078 of 1080 holds; docs/experiments.md, experiment 3). */
    c->r3_contra_min = -WN_Q16_HALF;
    c->r4_gain = WN_Q16_MILLI(125);
    c->r4_v = WN_Q16_MILLI(500);           /* gain + 0.5 per m/s: 0.25 at 0.25 m/s */
    c->r4_max = WN_Q16_MILLI(10);
    c->v_ref = WN_Q16_MILLI(100);
    c->pep_min_x = WN_Q16_MILLI(-60);
    c->min_step = WN_Q16_MILLI(20);         /* L / 4 */
    c->r3_width = WN_Q16_MILLI(250);
    c->v_min_log = WN_Q16_MILLI(10);

    /* 5: the closure places the tarsus exactly, so accuracy does not depend on the
     * budget (docs/firmware.md sections 3 and 5); each iteration costs ~420 Cortex-M3 instructions.
     * (4 changed the coxa choice enough to fail the Box2D left-obstacle test.) */
    cfg->mmc_iterations = 5;
    cfg->mmc_tol = (wn_q16_t)13;            /* 0.2 mm = 13 LSB */
    /* 20 ms = 2 control periods: stale at the third tick without a frame, exactly when more
     * frames are missing than the ALIVE check tolerates (WN_NODE_ALIVE_MAX_STEP 3), so a
     * silent neighbour stops influencing within 3 ticks (issue 9, docs/faults.md). */
    cfg->stale_after_ms = 20;
}

void wn_config_paper(wn_config_t *cfg, wn_leg_id_t leg)
{
    wn_movement_params_t *m = &cfg->movement;
    wn_coordination_params_t *c = &cfg->coordination;

    wn_config_default(cfg, leg);
    /* leg movement: the integrator unbounded, the swing at its own speed, no shortest swing,
     * and a return stroke that ends on ground contact over the AEP and nothing else */
    m->hurry_max = WN_Q16_ONE;
    m->max_lead = 0;
    m->min_swing_ms = 0;
    m->blocked_swing_ms = 0;
    m->blocked_back = 0;
    m->held_gives_way = 0;
    m->ground_missed_ends = 0;
    m->touchdown_needs_lift = 0;
    m->anchor_until_lift = 0;
    /* coordination: rule 1 from the caudal leg only and without looking ahead; the
     * contralateral rule 3 clipped at 0 from below; one rule 2 gain for every leg */
    c->r1_rostral = 0;
    c->r1_contra = 0;
    c->r1_yield = 0;
    c->r3_contra_min = 0;
    c->r2_ipsi = WN_Q16_MILLI(1000);
}

wn_leg_id_t wn_leg_rostral(wn_leg_id_t leg)
{
    if ((int)leg >= WN_LEG_COUNT || (int)leg % 3 == 0) {
        return WN_LEG_COUNT;
    }
    return (wn_leg_id_t)((int)leg - 1);
}

wn_leg_id_t wn_leg_caudal(wn_leg_id_t leg)
{
    if ((int)leg >= WN_LEG_COUNT || (int)leg % 3 == 2) {
        return WN_LEG_COUNT;
    }
    return (wn_leg_id_t)((int)leg + 1);
}

wn_leg_id_t wn_leg_contralateral(wn_leg_id_t leg)
{
    if ((int)leg >= WN_LEG_COUNT) {
        return WN_LEG_COUNT;
    }
    return (wn_leg_id_t)(((int)leg + 3) % WN_LEG_COUNT);
}

const char *wn_leg_name(wn_leg_id_t leg)
{
    if ((unsigned)leg >= (unsigned)WN_LEG_COUNT) {
        return "??";
    }
    return leg_names[leg];
}

/*
 * wn_config_check: one table of legal ranges, read by the simulator's [controller] table
 * (host_sim/walknet_sim/controller.py) through the host library, so that the ranges exist
 * once. Bounds are inclusive, Q16 (or plain integers for the integer fields).
 */
typedef struct {
    const char *name;
    int32_t lo;
    int32_t hi;
} wn_range_t;

static const char *check_ranges(const int32_t *values, const wn_range_t *ranges, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (values[i] < ranges[i].lo || values[i] > ranges[i].hi) {
            return ranges[i].name;
        }
    }
    return NULL;
}

const char *wn_config_check(const wn_config_t *cfg)
{
    const wn_movement_params_t *m = &cfg->movement;
    const wn_coordination_params_t *c = &cfg->coordination;
    const char *bad;
    const int32_t move_v[] = {m->stance_height, m->pep_x, m->aep_x, m->swing_height,
                              m->swing_speed, m->hurry_max, m->height_gain, m->ground_search,
                              m->lowpass_tau_ms, m->max_lead, (int32_t)m->control_period_ms,
                              (int32_t)m->min_swing_ms, (int32_t)m->blocked_swing_ms,
                              m->blocked_back, (int32_t)m->held_gives_way,
                              (int32_t)m->ground_missed_ends, (int32_t)m->touchdown_needs_lift,
                              (int32_t)m->anchor_until_lift};
    static const wn_range_t move_r[] = {
        {"movement.stance_height", WN_Q16_MILLI(10), WN_Q16_MILLI(1000)},
        {"movement.pep_x", -WN_Q16_INT(1), WN_Q16_INT(1)},
        {"movement.aep_x", -WN_Q16_INT(1), WN_Q16_INT(1)},
        {"movement.swing_height", 0, WN_Q16_MILLI(500)},
        {"movement.swing_speed", WN_Q16_MILLI(10), WN_Q16_INT(10)},
        {"movement.hurry_max", WN_Q16_ONE, WN_Q16_INT(4)},  /* 1 = no hurry; 4x at most */
        {"movement.height_gain", 0, WN_Q16_INT(1000)},
        {"movement.ground_search", 0, WN_Q16_MILLI(500)},
        {"movement.lowpass_tau_ms", WN_Q16_INT(1), WN_Q16_INT(10000)},
        {"movement.max_lead", 0, WN_Q16_INT(1)},             /* 0 = no bound */
        {"movement.control_period_ms", 1, 100},
        {"movement.min_swing_ms", 0, 10000},
        {"movement.blocked_swing_ms", 0, 10000},             /* 0 = never by time */
        {"movement.blocked_back", 0, WN_Q16_MILLI(100)},
        {"movement.held_gives_way", 0, 1},                   /* switches: 0 or 1 */
        {"movement.ground_missed_ends", 0, 1},
        {"movement.touchdown_needs_lift", 0, 1},
        {"movement.anchor_until_lift", 0, 1},
    };
    const int32_t coord_v[] = {c->r1_ipsi, c->r1_rostral, c->r1_contra, c->r2_ipsi, c->r2_contra,
                               c->bp_tau_low_ms, c->bp_tau_high_ms, c->r3_ipsi, c->r3_ipsi_start,
                               c->r3_ipsi_log_v, c->r3_contra, c->r3_contra_start,
                               c->r3_contra_v, c->r3_contra_min, c->r4_gain, c->r4_v, c->r4_max, c->v_ref,
                               c->pep_min_x, c->min_step, c->r3_width, c->v_min_log,
                               (int32_t)c->r1_yield};
    static const wn_range_t coord_r[] = {
        {"coordination.r1_ipsi", -WN_Q16_INT(1), 0},         /* rule 1 inhibits: PEP back */
        {"coordination.r1_rostral", -WN_Q16_INT(1), 0},
        {"coordination.r1_contra", -WN_Q16_INT(1), 0},
        {"coordination.r2_ipsi", 0, WN_Q16_INT(100)},        /* rule 2 excites: PEP forward */
        {"coordination.r2_contra", 0, WN_Q16_INT(100)},
        {"coordination.bp_tau_low_ms", WN_Q16_INT(1), WN_Q16_INT(10000)},
        {"coordination.bp_tau_high_ms", WN_Q16_INT(1), WN_Q16_INT(10000)},
        {"coordination.r3_ipsi", 0, WN_Q16_INT(1)},          /* rule 3 excites */
        {"coordination.r3_ipsi_start", 0, WN_Q16_INT(1)},    /* a fraction of stance travel */
        {"coordination.r3_ipsi_log_v", -WN_Q16_INT(10), WN_Q16_INT(10)},
        {"coordination.r3_contra", 0, WN_Q16_INT(1)},
        {"coordination.r3_contra_start", 0, WN_Q16_INT(1)},
        {"coordination.r3_contra_v", -WN_Q16_INT(100), WN_Q16_INT(100)},
        {"coordination.r3_contra_min", -WN_Q16_INT(1), 0},    /* the lower clip, <= 0 */
        {"coordination.r4_gain", 0, WN_Q16_INT(10)},
        {"coordination.r4_v", -WN_Q16_INT(100), WN_Q16_INT(100)},
        {"coordination.r4_max", 0, WN_Q16_INT(1)},           /* clipped in the positive range */
        {"coordination.v_ref", WN_Q16_MILLI(1), WN_Q16_INT(10)},
        {"coordination.pep_min_x", -WN_Q16_INT(1), WN_Q16_INT(1)},
        {"coordination.min_step", WN_Q16_MILLI(1), WN_Q16_INT(1)},
        {"coordination.r3_width", WN_Q16_MILLI(1), WN_Q16_INT(1)},
        {"coordination.v_min_log", WN_Q16_MILLI(1), WN_Q16_INT(10)},
        {"coordination.r1_yield", 0, 10},                     /* ticks, not Q16 */
    };
    const int32_t top_v[] = {(int32_t)cfg->state_net, (int32_t)cfg->mmc_iterations,
                             cfg->mmc_tol, (int32_t)cfg->stale_after_ms};
    const wn_range_t top_r[] = {
        {"state_net", (int32_t)WN_STATE_NET_EXCITATORY, (int32_t)WN_STATE_NET_MIXED},
        {"mmc_iterations", 1, 64},
        {"mmc_tol", 0, WN_Q16_MILLI(10)},
        /* a neighbour must be allowed to miss at least one of its cycles */
        {"stale_after_ms", 2 * (int32_t)m->control_period_ms, 10000},
    };
    bad = check_ranges(move_v, move_r, sizeof move_r / sizeof move_r[0]);
    if (bad == NULL) {
        bad = check_ranges(coord_v, coord_r, sizeof coord_r / sizeof coord_r[0]);
    }
    if (bad == NULL) {
        bad = check_ranges(top_v, top_r, sizeof top_r / sizeof top_r[0]);
    }
    if (bad == NULL && m->pep_x >= m->aep_x) {
        bad = "movement.pep_x"; /* a power stroke runs from the AEP back to the PEP */
    }
    if (bad == NULL && c->pep_min_x > m->pep_x) {
        bad = "coordination.pep_min_x";
    }
    return bad;
}
