/*
 * fuzz_agent.c - libFuzzer harness over wn_agent_step (walknet/agent.h), the whole
 * controller of one leg, with random sensors, neighbour tables and body commands.
 *
 * Input: byte 0 picks the leg and the state network (Fig 2, Fig 3a, Table 1), then one
 * record per tick: a control byte (which parts come from the input, how the clock moves),
 * then the parts it asks for. Sensors come from the input (any int32 angle, any contact
 * byte, or a small offset from the rest posture) or from an ideal servo fed with the last
 * joint targets; the neighbour table keeps its entries unless the input overwrites one.
 *
 * Rules: the outputs documented in agent.h / docs/firmware.md, after every tick (abort on
 * violation):
 *   - joint targets inside [joint_min, joint_max];
 *   - swing and ground contact 0/1, ground contact = the sensor's contact as 0/1;
 *   - the broadcast foot is the direct kinematics of the sensed joint angles (Fig 4b);
 *   - PEP >= pep_min_x and PEP <= AEP - min_step; AEP <= default AEP + r4_max (rule 4 is
 *     clipped in its positive range), or pep_min_x + min_step if that is larger;
 *   - MMC iterations <= cfg.mmc_iterations; the broadcast PEP and AEP are the output's.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_input.h"
#include "walknet/agent.h"
#include "walknet/kinematics.h"

static wn_agent_t agent; /* large: not on the stack */

static void read_neighbour(fuzz_in_t *in, wn_neighbour_t *e)
{
    e->valid = fuzz_u8(in);
    e->age_ms = fuzz_u16(in);
    e->state.swing = fuzz_u8(in);
    e->state.ground_contact = fuzz_u8(in);
    e->state.foot_x = (wn_q16_t)fuzz_u32(in);
    e->state.foot_z = (wn_q16_t)fuzz_u32(in);
    e->state.pep_x = (wn_q16_t)fuzz_u32(in);
    e->state.ms_since_touchdown = fuzz_u16(in);
}

static void check_outputs(const wn_config_t *cfg, const wn_sensors_t *s, const wn_agent_output_t *o)
{
    const wn_vec2_t foot = wn_dk_foot(&cfg->geometry, s->joint_angle);
    const wn_q16_t aep_hi = cfg->movement.aep_x + cfg->coordination.r4_max;
    const wn_q16_t aep_lo = cfg->coordination.pep_min_x + cfg->coordination.min_step;
    int i;
    for (i = 0; i < WN_JOINTS; i++) {
        FUZZ_CHECK(o->joint_target[i] >= cfg->geometry.joint_min[i]);
        FUZZ_CHECK(o->joint_target[i] <= cfg->geometry.joint_max[i]);
    }
    FUZZ_CHECK(o->own.swing <= 1u);
    FUZZ_CHECK(o->own.ground_contact == (s->ground_contact ? 1u : 0u));
    FUZZ_CHECK(o->own.foot_x == foot.x && o->own.foot_z == foot.z);
    FUZZ_CHECK(o->own.pep_x >= cfg->coordination.pep_min_x);
    FUZZ_CHECK(o->own.pep_x <= o->aep_x - cfg->coordination.min_step);
    FUZZ_CHECK(o->aep_x >= aep_lo);
    FUZZ_CHECK(o->aep_x <= (aep_hi > aep_lo ? aep_hi : aep_lo));
    FUZZ_CHECK(o->mmc_iterations <= cfg->mmc_iterations);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size};
    wn_config_t cfg;
    wn_sensors_t s;
    wn_body_command_t cmd;
    wn_neighbour_table_t nb;
    wn_agent_output_t o;
    const uint8_t pick = fuzz_u8(&in);
    wn_ms_t now = fuzz_u32(&in);
    unsigned ticks = 0;
    int i, stepped = 0;

    wn_config_default(&cfg, (wn_leg_id_t)(pick % WN_LEG_COUNT));
    cfg.state_net = (wn_state_net_kind_t)((pick / WN_LEG_COUNT) % 3u);
    wn_agent_init(&agent, &cfg);
    memset(&nb, 0, sizeof nb);
    memset(&o, 0, sizeof o);
    for (i = 0; i < WN_JOINTS; i++) {
        s.joint_angle[i] = cfg.geometry.q_rest[i];
    }
    s.ground_contact = 1;
    cmd.walk = 1;
    cmd.speed = WN_Q16_MILLI(120);

    while (fuzz_more(&in) && ticks++ < 2048u) {
        const uint8_t ctl = fuzz_u8(&in);
        switch (ctl & 3u) { /* the clock */
        case 0: now += cfg.movement.control_period_ms; break;
        case 1: now += fuzz_u8(&in); break;
        case 2: now -= fuzz_u8(&in); break; /* backwards */
        default: now += fuzz_u32(&in); break; /* a jump, it may wrap */
        }
        switch ((ctl >> 2) & 3u) { /* the sensors */
        case 0: /* ideal servo: the last targets; contact when not swinging */
            if (stepped) {
                for (i = 0; i < WN_JOINTS; i++) {
                    s.joint_angle[i] = o.joint_target[i];
                }
                s.ground_contact = (uint8_t)(o.own.swing ? 0u : 1u);
            }
            break;
        case 1: /* near the rest posture, +-0.5 rad */
            for (i = 0; i < WN_JOINTS; i++) {
                s.joint_angle[i] = cfg.geometry.q_rest[i] + (wn_q16_t)(int16_t)fuzz_u16(&in);
            }
            s.ground_contact = fuzz_u8(&in);
            break;
        case 2: /* anything */
            for (i = 0; i < WN_JOINTS; i++) {
                s.joint_angle[i] = (wn_q16_t)fuzz_u32(&in);
            }
            s.ground_contact = fuzz_u8(&in);
            break;
        default: /* the same as the last tick */
            break;
        }
        if (ctl & 0x10u) { /* a new command: any walk byte, any speed */
            cmd.walk = fuzz_u8(&in);
            cmd.speed = (wn_q16_t)fuzz_u32(&in);
        }
        if (ctl & 0x20u) { /* one neighbour entry rewritten */
            read_neighbour(&in, &nb.leg[fuzz_u8(&in) % WN_LEG_COUNT]);
        }
        if (ctl & 0x40u) { /* the whole table rewritten */
            for (i = 0; i < WN_LEG_COUNT; i++) {
                read_neighbour(&in, &nb.leg[i]);
            }
        }
        if (ctl & 0x80u) { /* a restart, as the node does after an e-stop release */
            wn_agent_init(&agent, &cfg);
        }
        wn_agent_step(&agent, now, &s, &cmd, &nb, &o);
        check_outputs(&cfg, &s, &o);
        stepped = 1;
    }
    return 0;
}
