/*
 * port/common/runner.c - the fixed, integer-only input sequence for the six leg agents
 * (see runner.h). It is test scaffolding, not part of the controller: it drives the
 * agent of walknet/agent.h (Figs 4a, 5 of the paper) through stance, swing, the
 * transitions between them and every kind of neighbour influence.
 *
 * Units: Q16 metres, radians and m/s as in fixed.h; time in integer milliseconds.
 * The plant is ideal: joint angle = last joint target. Ground contact is foot z
 * (direct kinematics, Fig 4b) at or below a stepped terrain, which lies at stance
 * level or up to 3 mm above it, so touchdown times vary from step to step.
 * Speeds are fractions of the default step length L per second, so the sequence
 * keeps its shape when the configured geometry changes.
 */
#include "runner.h"
#include "hexline.h"
#include "walknet/kinematics.h"

enum {
    STAND_TICKS_START = 10,   /* stand still first: the agents start from the sensors */
    STAND_TICKS_END = 20,     /* stand again at the end: finish the swing, then hold */
    SPEED_SEGMENT_TICKS = 100,
    DROPOUT_TICKS = 30,       /* one leg's broadcasts are lost this long (goes stale) */
    DROPOUT_LEG = WN_LEG_R2,
    LINE_MAX = 160
};

/* Speed per segment of the run, in thousandths of L per second. */
static const int32_t speed_permille_l_per_s[] = {1000, 2000, 1500, 2500, 1200};
#define SPEED_SEGMENTS ((uint32_t)(sizeof speed_permille_l_per_s / sizeof speed_permille_l_per_s[0]))

/* Terrain height above stance level, in tenths of a millimetre, per 1/32 m cell. */
static const int32_t terrain_tenth_mm[8] = {0, 20, 5, 30, 10, 0, 25, 15};
#define TERRAIN_CELL_SHIFT 11 /* Q16 m >> 11 = index of a 1/32 m cell */
/* A foot within this distance above the ground counts as touching it: 0.5 mm. */
#define CONTACT_TOLERANCE ((wn_q16_t)((5 * 65536 + 5000) / 10000))

static wn_q16_t q16_from_tenth_mm(int32_t t)
{
    return (wn_q16_t)(((int64_t)t * 65536 + 5000) / 10000);
}

static void body_command(uint32_t tick, uint32_t ticks, const wn_config_t *cfg,
                         wn_body_command_t *cmd)
{
    const int64_t step_len = (int64_t)cfg->movement.aep_x - (int64_t)cfg->movement.pep_x;
    if (tick < STAND_TICKS_START || tick + STAND_TICKS_END >= ticks) {
        cmd->walk = 0u;
        cmd->speed = 0;
        return;
    }
    {
        const uint32_t seg = ((tick - STAND_TICKS_START) / SPEED_SEGMENT_TICKS) % SPEED_SEGMENTS;
        cmd->walk = 1u;
        cmd->speed = (wn_q16_t)(step_len * speed_permille_l_per_s[seg] / 1000);
    }
}

static wn_q16_t ground_z(const wn_runner_t *r, const wn_config_t *cfg, wn_q16_t foot_x)
{
    const int64_t world_x = r->body_x + cfg->geometry.hip_x + foot_x;
    const uint32_t cell = (uint32_t)(world_x >> TERRAIN_CELL_SHIFT) & 7u;
    return (wn_q16_t)(-cfg->movement.stance_height + q16_from_tenth_mm(terrain_tenth_mm[cell]));
}

static void emit(wn_runner_t *r, const wn_runner_hooks_t *h, const char *line)
{
    r->hash = wn_fnv1a(r->hash, line);
    if (h->write != 0) {
        h->write(h->ctx, line);
    }
}

static char *sp_hex(char *p, uint32_t v, unsigned digits)
{
    *p++ = ' ';
    return wn_hex(p, v, digits);
}

static void leg_line(char *p, uint32_t tick, int leg, uint8_t contact, const wn_agent_output_t *o)
{
    int j;
    p = wn_hex(p, tick, 4u);
    p = sp_hex(p, (uint32_t)leg, 1u);
    for (j = 0; j < WN_JOINTS; ++j) {
        p = sp_hex(p, (uint32_t)o->joint_target[j], 8u);
    }
    p = sp_hex(p, o->own.swing, 1u);
    p = sp_hex(p, o->own.ground_contact, 1u);
    p = sp_hex(p, (uint32_t)o->own.foot_x, 8u);
    p = sp_hex(p, (uint32_t)o->own.foot_z, 8u);
    p = sp_hex(p, (uint32_t)o->own.pep_x, 8u);
    p = sp_hex(p, o->own.ms_since_touchdown, 4u);
    p = sp_hex(p, (uint32_t)o->aep_x, 8u);
    p = sp_hex(p, (uint32_t)o->foot_target.x, 8u);
    p = sp_hex(p, (uint32_t)o->foot_target.z, 8u);
    p = sp_hex(p, o->mmc_iterations, 2u);
    p = sp_hex(p, contact, 1u);
    *p++ = '\n';
    *p = '\0';
}

static uint16_t add_sat16(uint16_t a, uint16_t b)
{
    const uint32_t s = (uint32_t)a + b;
    return (uint16_t)(s > 0xFFFFu ? 0xFFFFu : s);
}

/* Six agents at their rest posture, nobody heard yet. */
static void runner_init(wn_runner_t *r)
{
    static const wn_leg_state_t never_heard = {0};
    int leg, k;
    for (leg = 0; leg < WN_LEG_COUNT; ++leg) {
        wn_config_t cfg;
        wn_config_default(&cfg, (wn_leg_id_t)leg);
        wn_agent_init(&r->agent[leg], &cfg);
        for (k = 0; k < WN_JOINTS; ++k) {
            r->q[leg][k] = cfg.geometry.q_rest[k];
        }
        r->heard[leg] = never_heard;
        r->age_ms[leg] = WN_MS_SINCE_TOUCHDOWN_MAX;
        r->ever_heard[leg] = 0u;
    }
    r->body_x = 0;
    r->hash = WN_FNV1A_INIT;
}

/* One leg's tick: its sensors from the plant, its neighbour table from the bus of the
 * last tick, the agent step between the hooks, its output line (written into line, of
 * LINE_MAX chars). One clock for all six: leg 0's control period. */
static void runner_step_leg(wn_runner_t *r, const wn_runner_hooks_t *h, uint32_t tick, int leg,
                            const wn_body_command_t *cmd, wn_agent_output_t *out, char *line)
{
    wn_agent_t *a = &r->agent[leg];
    const wn_ms_t now = tick * r->agent[0].cfg.movement.control_period_ms;
    wn_sensors_t s;
    wn_neighbour_table_t nb;
    wn_vec2_t foot;
    int j, k;
    for (k = 0; k < WN_JOINTS; ++k) {
        s.joint_angle[k] = r->q[leg][k];
    }
    foot = wn_dk_foot(&a->cfg.geometry, r->q[leg]);
    s.ground_contact = (uint8_t)(foot.z <= ground_z(r, &a->cfg, foot.x) + CONTACT_TOLERANCE);
    for (j = 0; j < WN_LEG_COUNT; ++j) {
        nb.leg[j].state = r->heard[j];
        nb.leg[j].age_ms = r->age_ms[j];
        nb.leg[j].valid = (uint8_t)(r->ever_heard[j] && j != leg &&
                                    r->age_ms[j] < a->cfg.stale_after_ms);
    }
    if (h->step_begin != 0) {
        h->step_begin(h->ctx);
    }
    wn_agent_step(a, now, &s, cmd, &nb, out);
    if (h->step_end != 0) {
        h->step_end(h->ctx);
    }
    leg_line(line, tick, leg, s.ground_contact, out);
    emit(r, h, line);
}

uint32_t wn_runner_run(wn_runner_t *r, uint32_t ticks, const wn_runner_hooks_t *h)
{
    char line[LINE_MAX];
    wn_agent_output_t out[WN_LEG_COUNT];
    uint16_t dt_ms;
    uint32_t tick;
    int leg, k;

    runner_init(r);
    dt_ms = r->agent[0].cfg.movement.control_period_ms;

    {
        char *p = wn_str(line, "walknet-runner 1 ticks");
        p = sp_hex(p, ticks, 8u);
        p = wn_str(p, " dt_ms");
        p = sp_hex(p, dt_ms, 4u);
        *wn_str(p, "\n") = '\0';
        emit(r, h, line);
    }
    /* Empty brackets: the trace counter subtracts their (constant) cost. */
    for (k = 0; k < WN_RUNNER_CALIBRATION_BRACKETS; ++k) {
        if (h->step_begin != 0) {
            h->step_begin(h->ctx);
        }
        if (h->step_end != 0) {
            h->step_end(h->ctx);
        }
    }

    for (tick = 0; tick < ticks; ++tick) {
        const int dropout = tick >= ticks / 2u && tick < ticks / 2u + DROPOUT_TICKS;
        wn_body_command_t cmd;
        body_command(tick, ticks, &r->agent[0].cfg, &cmd);

        for (leg = 0; leg < WN_LEG_COUNT; ++leg) {
            r->age_ms[leg] = add_sat16(r->age_ms[leg], dt_ms);
        }
        for (leg = 0; leg < WN_LEG_COUNT; ++leg) {
            runner_step_leg(r, h, tick, leg, &cmd, &out[leg], line);
        }
        /* Ideal servos and a bus with one tick of latency. */
        for (leg = 0; leg < WN_LEG_COUNT; ++leg) {
            for (k = 0; k < WN_JOINTS; ++k) {
                r->q[leg][k] = out[leg].joint_target[k];
            }
            if (!(dropout && leg == DROPOUT_LEG)) {
                r->heard[leg] = out[leg].own;
                r->age_ms[leg] = 0u;
                r->ever_heard[leg] = 1u;
            }
        }
        r->body_x += (int64_t)cmd.speed * dt_ms / 1000;
    }

    {
        char *p = wn_str(line, "end hash");
        p = sp_hex(p, r->hash, 8u);
        *wn_str(p, "\n") = '\0';
        if (h->write != 0) {
            h->write(h->ctx, line);
        }
    }
    return r->hash;
}
