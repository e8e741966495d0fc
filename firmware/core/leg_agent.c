/*
 * leg_agent.c - one leg agent: the whole controller of one leg (paper Figs 4a, 5).
 *
 * One tick: joint sensors -> direct kinematics (Fig 4b) -> measured foot; neighbour
 * table -> coordination 1-4 -> PEP, AEP; sensory units -> state net (Fig 3) -> leg
 * movement (low-pass, velocity / height control, Fig 2 integrator) -> MMC inverse
 * kinematics (warm start, bounded iterations) -> joint targets; own state to broadcast.
 *
 * Sensory units (why the gating): the PEP unit fires only in power stroke and the AEP
 * unit only in return stroke, so a sensor held on does not push the net back.
 *   PEP unit = power stroke && walk && foot_x <= PEP
 *   AEP unit = return stroke && time in return stroke >= min_swing_ms &&
 *              ((touchdown && (lowering || foot_x >= AEP)) || ground missed)
 * where a touchdown is ground contact after the foot has been off the ground in this
 * return stroke: a leg that cannot lift (held, or stuck) keeps trying, it does not take the
 * contact it never lost for the end of its swing.
 * Ground contact ends the return stroke, but only once the leg is over the AEP (or
 * lowering) and has swung for min_swing_ms: a foot still touching at lift-off must not
 * end the swing it just started. A foot that has lowered to the end of its search
 * (ground_search below stance level, GROUND_MISSED_TOL) without finding ground ends its
 * return stroke too, so that a leg over a hole or beside an obstacle does not hang in the
 * air for ever: the power stroke then carries it back to try again from its next swing.
 * A return stroke whose foot has not left the ground is blocked (it ends where it is and
 * the leg takes up its power stroke, so that it supports the body instead of hanging on in
 * a return stroke that cannot end)
 *  - after blocked_swing_ms if the foot moves (a leg folded to its joint limit on top of an
 *    obstacle, where the body is too low, slides along it), or
 *  - whether it moves or not, once a neighbour must lift (its PEP at its own limit, which
 *    its frame says: HELD_BACK, coordination.c), but, like every return stroke, not before
 *    min_swing_ms.
 * A foot that does not move at all (HELD_STILL: a leg held, Fig 7a) gives up only so: until
 * then the held leg keeps trying, so that its return stroke goes on inhibiting its
 * neighbours (rule 1) and it swings the moment it is let go, in its own place of the
 * stepping pattern; a neighbour that can wait no longer then steps on a leg that supports
 * the body.
 * That power stroke starts no new return stroke before the foot has moved blocked_back back
 * from where it gave up (even if it is behind its PEP), so that a leg that stays blocked
 * does not flap between the two states. All are additions to the paper (docs/firmware.md),
 * each with its switch in cfg.movement (0 = off, wn_config_paper sets them all off):
 *   touchdown_needs_lift (the touchdown must follow a lift), min_swing_ms, ground_missed_ends,
 *   blocked_swing_ms, held_gives_way (the two ways to give up), blocked_back (the lock-out),
 *   anchor_until_lift (below). With all off the AEP unit is the paper's: return stroke and
 *   ground contact over the AEP (or lowering from it).
 * Rule 1 one tick ahead (coordination.c): a leg whose PEP unit would fire in the tick in
 * which its caudal leg, or a contralateral partner further along (a smaller gap foot_x - pep_x
 * in the last tick than this leg's), starts its return stroke waits, at most r1_yield ticks
 * in a row, so that a sender that stays behind its PEP without lifting (blocked, or its own
 * rule 1) delays it by at most r1_yield ticks; once the sender is in the air its swing holds
 * the leg through rule 1 itself (an addition to the paper).
 * Units: m, rad, m/s, ms; Q16.
 */
#include "walknet/agent.h"

#include <string.h>

/* How close to the bottom of its search a lowering foot counts as "no ground here", m. */
#define GROUND_MISSED_TOL WN_Q16_MILLI(3)
/* A return stroke whose foot has moved less than this (x and z) since lift-off is held, m. */
#define HELD_STILL WN_Q16_MILLI(3)

/* Blocked (see above): a return stroke with ground contact whose foot never left the ground,
 * given up after blocked_swing_ms if the foot moves (0: never), or for a neighbour that must
 * lift (held_gives_way). */
static int return_stroke_blocked(const wn_agent_t *a, wn_ms_t now, wn_vec2_t foot)
{
    const wn_movement_params_t *m = &a->cfg.movement;
    const wn_ms_t t = (wn_ms_t)(now - a->liftoff_ms);
    const int moved = wn_abs(wn_sub(foot.x, a->liftoff_foot.x)) >= HELD_STILL ||
                      wn_abs(wn_sub(foot.z, a->liftoff_foot.z)) >= HELD_STILL;
    return (m->blocked_swing_ms != 0 && moved && t >= m->blocked_swing_ms) ||
           (m->held_gives_way && a->coord.neighbour_must_lift);
}

void wn_agent_init(wn_agent_t *a, const wn_config_t *cfg)
{
    memset(a, 0, sizeof(*a));
    a->cfg = *cfg;
    wn_coordination_init(&a->coord, &a->cfg);
}

/* First tick: the state follows what the leg senses, the integrator and the MMC net
 * start at the measured posture. */
static void start_from_sensors(wn_agent_t *a, wn_ms_t now, const wn_sensors_t *sensors,
                               wn_vec2_t foot)
{
    const int rs = !sensors->ground_contact;
    int i;
    wn_state_net_init(&a->net, a->cfg.state_net, rs);
    wn_leg_movement_init(&a->move, foot, rs);
    wn_mmc_init(&a->mmc, &a->cfg.geometry, sensors->joint_angle);
    for (i = 0; i < WN_JOINTS; i++) {
        a->joint_target[i] = sensors->joint_angle[i];
    }
    a->touchdown_ms = now;
    a->liftoff_ms = now;
    a->liftoff_foot = foot;
    a->left_ground = (uint8_t)rs;
    a->last_gap = wn_sub(foot.x, a->cfg.movement.pep_x);
    a->started = 1;
}

/* The PEP unit (see above): power stroke, walk, foot at or behind the PEP (and, after a
 * given-up return stroke, blocked_back behind where it gave up); rule 1 one tick ahead
 * (coordination.c) holds it for the caudal leg, and for a partner further along (its gap of
 * the last tick smaller than this leg's), at most r1_yield ticks in a row. */
static int pep_unit(wn_agent_t *a, int swing, int walk, wn_vec2_t foot)
{
    const wn_config_t *cfg = &a->cfg;
    const int reached = !swing && walk && foot.x <= a->coord.pep_x &&
                        (!a->after_block ||
                         foot.x <= wn_sub(a->block_x, cfg->movement.blocked_back));
    if (reached && a->yielded < cfg->coordination.r1_yield &&
        (a->coord.sender_lifting || a->coord.partner_gap < a->last_gap)) {
        a->yielded++;
        return 0;
    }
    a->yielded = 0;
    return reached;
}

/* The AEP unit (see above): in return stroke, for min_swing_ms at least, a ground missed, a
 * blocked return stroke (*blocked), or a touchdown over the AEP or while lowering. */
static int aep_unit(const wn_agent_t *a, wn_ms_t now, int swing, int gc, wn_vec2_t foot,
                    int *blocked)
{
    const wn_movement_params_t *m = &a->cfg.movement;
    const wn_q16_t bottom = wn_add(wn_neg(wn_add(m->stance_height, m->ground_search)),
                                   GROUND_MISSED_TOL);
    const int ground_missed = m->ground_missed_ends && a->move.lowering && !gc && foot.z <= bottom;
    const int touchdown = gc && (a->left_ground || !m->touchdown_needs_lift);
    *blocked = swing && gc && !a->left_ground && return_stroke_blocked(a, now, foot);
    return swing &&
           (ground_missed || *blocked ||
            (touchdown && (a->move.lowering || foot.x >= a->coord.aep_x))) &&
           (wn_ms_t)(now - a->liftoff_ms) >= m->min_swing_ms;
}

void wn_agent_step(wn_agent_t *a, wn_ms_t now, const wn_sensors_t *sensors,
                   const wn_body_command_t *cmd, const wn_neighbour_table_t *nb,
                   wn_agent_output_t *out)
{
    const wn_config_t *cfg = &a->cfg;
    const wn_vec2_t foot = wn_dk_foot(&cfg->geometry, sensors->joint_angle);
    const int gc = sensors->ground_contact ? 1 : 0;
    const wn_q16_t v = cmd->walk ? wn_max(cmd->speed, 0) : 0;
    int swing, swing_now, pep_reached, aep_reached, blocked, transition, reanchor, i;
    wn_ms_t since;
    wn_vec2_t target;

    if (!a->started) {
        start_from_sensors(a, now, sensors, foot);
    }
    a->foot = foot;
    a->ground_contact = (uint8_t)gc;

    wn_coordination_step(&a->coord, cfg, nb, v);

    swing = wn_state_net_in_return_stroke(&a->net);
    if (swing && !gc) {
        a->left_ground = 1;
    }
    pep_reached = pep_unit(a, swing, cmd->walk, foot);
    aep_reached = aep_unit(a, now, swing, gc, foot, &blocked);
    wn_state_net_step(&a->net, pep_reached, aep_reached);
    swing_now = wn_state_net_in_return_stroke(&a->net);
    transition = swing_now != swing;
    if (transition) {
        if (swing_now) {
            a->liftoff_ms = now;
            a->liftoff_foot = foot;
            a->left_ground = (uint8_t)!gc;
        } else {
            a->touchdown_ms = now;
            a->steps++;
            a->after_block = (uint8_t)blocked;
            a->block_x = foot.x;
        }
    }

    /* A return stroke whose foot has not left the ground yet keeps its target anchored to
     * the measured foot (still lifting, still reaching forward), so that a leg that is held
     * or stuck does not integrate a swing it is not making and, once free, lifts from where
     * it is instead of sliding along the ground towards a target far ahead. */
    reanchor = transition || (cfg->movement.anchor_until_lift && swing_now && !a->left_ground);
    target = wn_leg_movement_step(&a->move, &cfg->movement, foot, swing_now, reanchor,
                                  wn_state_net_rs(&a->net), wn_state_net_ps(&a->net), v,
                                  a->coord.aep_x, a->coord.stance_left);
    out->mmc_iterations = (uint8_t)wn_mmc_inverse(&a->mmc, &cfg->geometry, target,
                                                  cfg->mmc_iterations, cfg->mmc_tol,
                                                  a->joint_target);
    for (i = 0; i < WN_JOINTS; i++) {
        out->joint_target[i] = a->joint_target[i];
    }

    since = (wn_ms_t)(now - a->touchdown_ms);
    out->own.swing = (uint8_t)swing_now;
    out->own.ground_contact = (uint8_t)gc;
    out->own.foot_x = foot.x;
    out->own.foot_z = foot.z;
    out->own.pep_x = a->coord.pep_x;
    out->own.held_back = (uint8_t)(a->coord.pep_x <= cfg->coordination.pep_min_x);
    out->own.ms_since_touchdown =
        since >= WN_MS_SINCE_TOUCHDOWN_MAX ? WN_MS_SINCE_TOUCHDOWN_MAX : (uint16_t)since;
    out->aep_x = a->coord.aep_x;
    a->last_gap = wn_sub(foot.x, a->coord.pep_x);
    out->foot_target = target;
}
