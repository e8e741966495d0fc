/*
 * test_agent_robust.c - the leg agent on garbage: joint sensors anywhere in the int32 range,
 * flickering ground contact, neighbour tables full of random (but type-valid) states and
 * speed commands from negative to far beyond the supported range. The agent must keep
 * stepping with joint targets inside the joint limits, thresholds that respect their clips
 * (PEP <= AEP - min_step, PEP >= pep_min_x) and a 0/1 swing flag, tick after tick; and once
 * the inputs are sane again it must walk again (its state is not poisoned).
 * `make test-ubsan` runs it under the undefined-behaviour sanitizer too.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "test_rng.h"

#include "walknet/agent.h"
#include "walknet/kinematics.h"

static test_rng_t rng = {0x9E3779B9u};

static uint32_t rnd(void)
{
    return test_rng_next(&rng);
}

static void check_outputs(const wn_config_t *cfg, const wn_agent_output_t *o)
{
    int i;
    for (i = 0; i < WN_JOINTS; i++) {
        assert_true(o->joint_target[i] >= cfg->geometry.joint_min[i]);
        assert_true(o->joint_target[i] <= cfg->geometry.joint_max[i]);
    }
    assert_true(o->own.swing <= 1u && o->own.ground_contact <= 1u);
    assert_true(o->own.pep_x <= o->aep_x - cfg->coordination.min_step);
    assert_true(o->own.pep_x >= cfg->coordination.pep_min_x);
}

static void test_garbage_in_limits_out_then_walks_again(void **st)
{
    static wn_agent_t a;
    wn_config_t cfg;
    wn_sensors_t s;
    wn_body_command_t cmd;
    wn_neighbour_table_t nb;
    wn_agent_output_t o;
    wn_ms_t now = 0;
    uint32_t k, lift_offs = 0;
    int i, last_swing = 0;
    (void)st;
    wn_config_default(&cfg, WN_LEG_R2);
    wn_agent_init(&a, &cfg);
    for (k = 0; k < 20000u; k++) {
        for (i = 0; i < WN_JOINTS; i++) {
            s.joint_angle[i] = (k % 3u == 0) ? (wn_q16_t)rnd()
                                             : cfg.geometry.q_rest[i] + (wn_q16_t)(rnd() % 40000u) - 20000;
        }
        s.ground_contact = (uint8_t)(rnd() & 1u);
        cmd.walk = (uint8_t)(rnd() & 1u);
        cmd.speed = (wn_q16_t)rnd() >> (rnd() % 24u);
        for (i = 0; i < WN_LEG_COUNT; i++) {
            nb.leg[i].valid = (uint8_t)(rnd() & 1u);
            nb.leg[i].age_ms = (uint16_t)rnd();
            nb.leg[i].state.swing = (uint8_t)(rnd() & 1u);
            nb.leg[i].state.ground_contact = (uint8_t)(rnd() & 1u);
            nb.leg[i].state.foot_x = (k % 5u == 0) ? (wn_q16_t)rnd() : (wn_q16_t)(rnd() % 26000u) - 13000;
            nb.leg[i].state.foot_z = (wn_q16_t)rnd();
            nb.leg[i].state.pep_x = (wn_q16_t)rnd();
            nb.leg[i].state.ms_since_touchdown = (uint16_t)rnd();
        }
        now += (rnd() % 16u == 0) ? (wn_ms_t)rnd() : cfg.movement.control_period_ms; /* clock jumps */
        wn_agent_step(&a, now, &s, &cmd, &nb, &o);
        check_outputs(&cfg, &o);
    }
    /* sane again: an ideal plant on flat ground, no neighbours, a medium speed */
    memset(&nb, 0, sizeof nb);
    cmd.walk = 1;
    cmd.speed = WN_Q16_MILLI(120);
    for (i = 0; i < WN_JOINTS; i++) {
        s.joint_angle[i] = a.joint_target[i];
    }
    for (k = 0; k < 1500u; k++) {
        const wn_vec2_t foot = wn_dk_foot(&cfg.geometry, s.joint_angle);
        s.ground_contact = foot.z <= -cfg.movement.stance_height ? 1u : 0u;
        now += cfg.movement.control_period_ms;
        wn_agent_step(&a, now, &s, &cmd, &nb, &o);
        check_outputs(&cfg, &o);
        if (o.own.swing && !last_swing) {
            lift_offs++;
        }
        last_swing = o.own.swing;
        for (i = 0; i < WN_JOINTS; i++) {
            s.joint_angle[i] = o.joint_target[i];
        }
    }
    print_message("after 20000 garbage ticks: %u lift-offs in 15 s of sane walking\n", (unsigned)lift_offs);
    assert_true(lift_offs >= 10u); /* about 18 at 0.12 m/s with a 0.08 m stroke */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_garbage_in_limits_out_then_walks_again),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
