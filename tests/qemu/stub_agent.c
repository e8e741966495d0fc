/*
 * tests/qemu/stub_agent.c - a stand-in for the leg agent, used only to test the Arm
 * build, QEMU and no-float machinery before (or independently of) firmware/core:
 * `make BUILD=build/x ARM_STUB=1 test-arm`. It implements the four functions the
 * runner calls with a crude integer stance/swing oscillator; it is not Walknet.
 */
#include "walknet/agent.h"

void wn_config_default(wn_config_t *cfg, wn_leg_id_t leg)
{
    int i;
    wn_config_t z = {0};
    *cfg = z;
    cfg->leg = leg;
    cfg->geometry.hip_x = WN_Q16_MILLI(100) - (wn_q16_t)(leg % 3) * WN_Q16_MILLI(100);
    for (i = 0; i < WN_JOINTS; ++i) {
        cfg->geometry.seg_len[i] = WN_Q16_MILLI(50);
    }
    cfg->geometry.q_rest[0] = -WN_Q16_HALF_PI;
    cfg->movement.stance_height = WN_Q16_MILLI(150);
    cfg->movement.pep_x = WN_Q16_MILLI(-40);
    cfg->movement.aep_x = WN_Q16_MILLI(40);
    cfg->movement.control_period_ms = 10u;
    cfg->stale_after_ms = 50u;
}

wn_vec2_t wn_dk_foot(const wn_leg_geometry_t *g, const wn_q16_t q[WN_JOINTS])
{
    /* Not trigonometry: x from q[1], z from q[0] (enough to drive the contact logic). */
    wn_vec2_t f;
    (void)g;
    f.x = q[1];
    f.z = (wn_q16_t)(((int64_t)q[0] * 150) / 1000 * 1000 / 1571 / 100) - WN_Q16_MILLI(56);
    return f;
}

void wn_agent_init(wn_agent_t *a, const wn_config_t *cfg)
{
    wn_agent_t z = {0};
    *a = z;
    a->cfg = *cfg;
}

void wn_agent_step(wn_agent_t *a, wn_ms_t now, const wn_sensors_t *s,
                   const wn_body_command_t *cmd, const wn_neighbour_table_t *nb,
                   wn_agent_output_t *out)
{
    wn_agent_output_t z = {{0, 0, 0}, {0, 0, 0, 0, 0, 0}, 0, {0, 0}, 0};
    int i, swinging = 0;
    *out = z;
    for (i = 0; i < WN_LEG_COUNT; ++i) {
        swinging += nb->leg[i].valid && nb->leg[i].state.swing;
    }
    a->steps += (uint32_t)(cmd->speed >> 8) + (uint32_t)swinging;
    out->own.swing = (uint8_t)(((now / 10u + a->cfg.leg * 37u) % 100u) < 40u);
    out->own.ground_contact = s->ground_contact;
    out->own.foot_x = (wn_q16_t)a->steps;
    out->own.pep_x = (wn_q16_t)(a->steps * 2654435761u);
    out->aep_x = (wn_q16_t)(a->steps & 0xFFu); /* varies, as rule 4 would */
    for (i = 0; i < WN_JOINTS; ++i) {
        out->joint_target[i] = s->joint_angle[i] + (out->own.swing ? 300 : -300) * (i + 1);
    }
    out->mmc_iterations = (uint8_t)(swinging + 1);
}
