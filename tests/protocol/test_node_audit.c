/*
 * test_node_audit.c - the five defects of the node-layer audit (issue 9), each pinned by a
 * test that failed on the code before its fix:
 *   1. a frame stamped later than the step's time has age 0: it is neither stale nor does a
 *      BODY_COMMAND so stamped time out (a board whose CAN interrupt stamps frames after the
 *      loop read its clock must walk);
 *   2. while the emergency stop is latched, the output's ground contact is 0/1, not the raw
 *      sensor byte;
 *   3. wn_node_init rejects a leg number >= WN_LEG_COUNT (leg 6 used to get the body's node id
 *      and drop every body command as its own); the node is then inert;
 *   4. the 32-bit counters saturate instead of wrapping (the 8-bit DIAGNOSTICS fields must not
 *      fall from 255 to 0);
 *   5. a walking BODY_COMMAND speed outside WN_SPEED_MIN..WN_SPEED_MAX reaches the agent
 *      clipped, and the clip is counted.
 * And what tests/fuzz/ found since (each a test here too):
 *   6. wn_node_request_estop with a reason outside the DBC's REASON values sent a stop that
 *      every other node dropped as RANGE (fuzz_node_rx): it now goes out as node_fault.
 * Rules in walknet/node.h and docs/can_protocol.md.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "walknet/node.h"
#include "walknet_dbc.h"
#include "can_frames.h"

static wn_node_t node; /* large: keep it off the test's stack */
static wn_sensors_t sensors;
static wn_config_t cfg;

static int setup_leg(wn_leg_id_t leg, wn_ms_t now)
{
    int i;
    wn_config_default(&cfg, leg);
    for (i = 0; i < WN_JOINTS; i++) {
        sensors.joint_angle[i] = cfg.geometry.q_rest[i];
    }
    sensors.ground_contact = 1;
    return wn_node_init(&node, &cfg, now);
}

static wn_can_frame_t leg_state_frame(wn_leg_id_t leg, uint8_t alive)
{
    wn_can_frame_t f;
    wn_leg_state_t s;
    memset(&f, 0, sizeof f);
    memset(&s, 0, sizeof s);
    s.ground_contact = 1;
    s.foot_x = WN_Q16_MILLI(10);
    s.foot_z = -WN_Q16_MILLI(110);
    s.pep_x = -WN_Q16_MILLI(40);
    s.ms_since_touchdown = 100;
    f.id = WN_CAN_ID(WN_CAN_FN_LEG_STATE, WN_NODE_ID_OF_LEG(leg));
    f.dlc = 8;
    wn_can_pack_leg_state(f.data, &s, alive);
    return f;
}

static wn_can_frame_t estop_frame(uint8_t node_id, uint8_t stop)
{
    wn_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = WN_CAN_ID(WN_CAN_FN_EMERGENCY_STOP, node_id);
    f.dlc = 2;
    f.data[0] = stop;
    f.data[1] = 1;
    return f;
}

/* Step, take every frame; the last DIAGNOSTICS (if any) into *diag; an ideal servo and a
 * foot that is on the ground exactly when the leg is not in return stroke. */
static unsigned step_collect(wn_ms_t now, struct walknet_dbc_diagnostics_l1_t *diag, int *got_diag)
{
    wn_can_frame_t f;
    unsigned k = 0;
    int i;
    wn_node_step(&node, now, &sensors);
    while (wn_node_tx_pop(&node, &f)) {
        if (WN_CAN_ID_FN(f.id) == WN_CAN_FN_DIAGNOSTICS && diag) {
            assert_int_equal(walknet_dbc_diagnostics_l1_unpack(diag, f.data, f.dlc), 0);
            *got_diag = 1;
        }
        k++;
    }
    for (i = 0; i < WN_JOINTS; i++) {
        sensors.joint_angle[i] = node.out.joint_target[i];
    }
    sensors.ground_contact = (uint8_t)(node.out.own.swing ? 0u : 1u);
    return k;
}

/* 1. A frame stamped up to a few ms after the time of the step that follows it. */
static void test_future_stamped_frames_have_age_0(void **st)
{
    wn_can_frame_t f;
    (void)st;
    assert_int_equal(setup_leg(WN_LEG_L2, 1000), 0);
    f = leg_state_frame(WN_LEG_L1, 3);
    assert_int_equal(wn_node_receive(&node, 1005, &f), WN_RX_ACCEPTED);
    f = body_frame(1, 1200, 7);
    assert_int_equal(wn_node_receive(&node, 1005, &f), WN_RX_ACCEPTED);
    wn_node_update_links(&node, 1000); /* the step's clock was read before the stamps */
    assert_int_equal(node.nb.leg[WN_LEG_L1].valid, 1);
    assert_int_equal(node.nb.leg[WN_LEG_L1].age_ms, 0);
    assert_int_equal(node.stale_events, 0);
    assert_int_equal(node.body_valid, 1);
    assert_int_equal(node.cmd.walk, 1);
    /* the limits still count from the stamp: valid up to stamp + limit, stale after */
    wn_node_update_links(&node, 1005 + cfg.stale_after_ms);
    assert_int_equal(node.nb.leg[WN_LEG_L1].valid, 1);
    assert_int_equal(node.nb.leg[WN_LEG_L1].age_ms, cfg.stale_after_ms);
    wn_node_update_links(&node, 1006 + cfg.stale_after_ms);
    assert_int_equal(node.nb.leg[WN_LEG_L1].valid, 0);
    assert_int_equal(node.stale_events, 1);
    assert_int_equal(node.body_valid, 1);
    wn_node_update_links(&node, 1006 + WN_NODE_BODY_TIMEOUT_MS);
    assert_int_equal(node.body_valid, 0);
    assert_int_equal(node.cmd.walk, 0);
}

/* The same as a board would see it: every frame of a tick stamped 3 ms after the clock that
 * the loop read for its step. The leg must walk and keep its neighbour. */
static void test_board_with_late_stamps_walks(void **st)
{
    unsigned k, swing_ticks = 0;
    (void)st;
    assert_int_equal(setup_leg(WN_LEG_R2, 0), 0);
    for (k = 0; k < 200; k++) {
        const wn_ms_t now = k * 10u;
        wn_can_frame_t f = leg_state_frame(WN_LEG_R1, (uint8_t)(k & 0x0Fu));
        assert_int_equal(wn_node_receive(&node, now + 3u, &f), WN_RX_ACCEPTED);
        if (k % 2u == 0u) {
            f = body_frame(1, 1200, (uint8_t)((k / 2u) & 0x0Fu));
            assert_int_equal(wn_node_receive(&node, now + 3u, &f), WN_RX_ACCEPTED);
        }
        step_collect(now, NULL, NULL); /* the step's clock, read before the stamps */
        swing_ticks += node.out.own.swing;
    }
    assert_int_equal(node.state, WN_NODE_WALKING);
    assert_int_equal(node.nb.leg[WN_LEG_R1].valid, 1);
    assert_int_equal(node.stale_events, 0);
    assert_true(swing_ticks > 0u); /* it walks: return strokes, not a stand */
    assert_true(node.agent.steps >= 1u);
}

/* 2. E-stop latched: the sensor byte may be any non-zero value for "contact". */
static void test_estop_output_ground_contact_is_boolean(void **st)
{
    wn_can_frame_t f = estop_frame(WN_NODE_ID_BODY, 1);
    unsigned k;
    (void)st;
    assert_int_equal(setup_leg(WN_LEG_L3, 0), 0);
    step_collect(0, NULL, NULL);
    assert_int_equal(wn_node_receive(&node, 5, &f), WN_RX_ACCEPTED);
    for (k = 1; k < 4; k++) {
        sensors.ground_contact = 0x5A;
        step_collect(k * 10u, NULL, NULL);
        assert_int_equal(node.state, WN_NODE_FAULT);
        assert_int_equal(node.out.own.ground_contact, 1);
        sensors.ground_contact = 0;
        step_collect(k * 10u + 5u, NULL, NULL);
        assert_int_equal(node.out.own.ground_contact, 0);
    }
    /* and unlatched the agent already made it 0/1: the same output either way */
    f = estop_frame(WN_NODE_ID_BODY, 0);
    assert_int_equal(wn_node_receive(&node, 50, &f), WN_RX_ACCEPTED);
    sensors.ground_contact = 0x80;
    step_collect(60, NULL, NULL);
    assert_int_equal(node.state, WN_NODE_STANDBY);
    assert_int_equal(node.out.own.ground_contact, 1);
}

/* 3. A leg number that is not a leg. */
static void test_init_rejects_a_leg_that_is_not_one(void **st)
{
    static const unsigned bad[] = {WN_LEG_COUNT, 7u, 15u, 255u};
    wn_can_frame_t f;
    unsigned b, k;
    (void)st;
    for (b = 0; b < sizeof bad / sizeof bad[0]; b++) {
        wn_config_default(&cfg, WN_LEG_L1);
        cfg.leg = (wn_leg_id_t)bad[b];
        assert_int_equal(wn_node_init(&node, &cfg, 0), WN_NODE_ERR_LEG);
        assert_int_not_equal(node.node_id, WN_NODE_ID_BODY);
        assert_int_equal(node.state, WN_NODE_FAULT);
        /* inert: the body's frames are not "own id", nothing is stepped, nothing is sent */
        f = body_frame(1, 1200, 1);
        assert_int_not_equal(wn_node_receive(&node, 0, &f), WN_RX_ACCEPTED);
        assert_int_equal(node.drops[WN_DROP_OWN_ID], 0);
        f = estop_frame(WN_NODE_ID_BODY, 1);
        assert_int_not_equal(wn_node_receive(&node, 0, &f), WN_RX_ACCEPTED);
        for (k = 0; k < 200; k++) { /* two seconds: heartbeats and diagnostics would be due */
            assert_int_equal(step_collect(k * 10u, NULL, NULL), 0);
        }
        wn_node_request_estop(&node, 1);
        assert_int_equal(step_collect(2000, NULL, NULL), 0);
        assert_int_equal(node.agent_ready, 0);
        assert_int_equal(node.state, WN_NODE_FAULT);
    }
    /* every real leg is accepted, with its own id */
    for (b = 0; b < WN_LEG_COUNT; b++) {
        assert_int_equal(setup_leg((wn_leg_id_t)b, 0), 0);
        assert_int_equal(node.node_id, b + 1u);
        assert_int_equal(node.state, WN_NODE_BOOT);
    }
}

/* 4. Counters saturate: the DIAGNOSTICS bytes stay at 255 for ever once there. */
static void test_counters_saturate(void **st)
{
    struct walknet_dbc_diagnostics_l1_t d;
    wn_can_frame_t f = leg_state_frame(WN_LEG_R1, 0);
    int got = 0;
    unsigned k, r;
    (void)st;
    assert_int_equal(setup_leg(WN_LEG_L1, 0), 0);
    for (r = 0; r < WN_DROP_REASONS; r++) {
        node.drops[r] = UINT32_MAX - 1u;
    }
    node.filtered = UINT32_MAX - 1u;
    node.rx_ok = UINT32_MAX - 1u;
    node.overruns = UINT32_MAX - 1u;
    node.tx_errors = UINT32_MAX - 1u;
    node.clipped = UINT32_MAX - 1u;
    f.dlc = 5; /* DLC */
    for (k = 0; k < 3; k++) {
        assert_int_equal(wn_node_receive(&node, 0, &f), WN_RX_DROPPED);
    }
    assert_int_equal(node.drops[WN_DROP_DLC], UINT32_MAX);
    f.id = 0x7F0u; /* UNKNOWN_ID */
    f.dlc = 8;
    for (k = 0; k < 3; k++) {
        assert_int_equal(wn_node_receive(&node, 0, &f), WN_RX_DROPPED);
    }
    assert_int_equal(node.drops[WN_DROP_UNKNOWN_ID], UINT32_MAX);
    f = leg_state_frame(WN_LEG_L1, 0); /* OWN_ID */
    for (k = 0; k < 3; k++) {
        assert_int_equal(wn_node_receive(&node, 0, &f), WN_RX_DROPPED);
    }
    assert_int_equal(node.drops[WN_DROP_OWN_ID], UINT32_MAX);
    f = estop_frame(WN_NODE_ID_BODY, 1);
    f.data[1] = 0xFF; /* RANGE: no such reason */
    for (k = 0; k < 3; k++) {
        assert_int_equal(wn_node_receive(&node, 0, &f), WN_RX_DROPPED);
    }
    assert_int_equal(node.drops[WN_DROP_RANGE], UINT32_MAX);
    for (k = 0; k < 3; k++) { /* ALIVE: the same counter again */
        f = leg_state_frame(WN_LEG_L2, 4);
        (void)wn_node_receive(&node, 0, &f);
    }
    assert_int_equal(node.drops[WN_DROP_ALIVE], UINT32_MAX);
    assert_int_equal(node.rx_ok, UINT32_MAX);
    f.id = WN_CAN_ID(WN_CAN_FN_HEARTBEAT, 2); /* filtered */
    f.dlc = 7;
    for (k = 0; k < 3; k++) {
        assert_int_equal(wn_node_receive(&node, 0, &f), WN_RX_FILTERED);
    }
    assert_int_equal(node.filtered, UINT32_MAX);
    for (k = 0; k < 3; k++) { /* clipped: a walking command far too fast */
        f = body_frame(1, 20000, (uint8_t)(k + 1u));
        assert_int_equal(wn_node_receive(&node, 0, &f), WN_RX_ACCEPTED);
    }
    assert_int_equal(node.clipped, UINT32_MAX);
    /* overruns (steps 100 ms apart) and tx errors (frames left uncollected) */
    for (k = 0; k < 3; k++) {
        wn_node_step(&node, k * 100u, &sensors);
    }
    assert_int_equal(node.overruns, UINT32_MAX);
    assert_int_equal(node.tx_errors, UINT32_MAX);
    for (k = 0; k < 12; k++) { /* up to the first DIAGNOSTICS, 1000 ms after the first step */
        step_collect(300u + k * 100u, &d, &got);
    }
    assert_true(got);
    assert_int_equal(d.drop_dlc, 255);
    assert_int_equal(d.drop_unknown_id, 255);
    assert_int_equal(d.drop_range, 255);
    assert_int_equal(d.drop_alive, 255);
    assert_int_equal(d.drop_own_id, 255);
    assert_int_equal(d.step_overruns, 255);
    assert_int_equal(d.tx_errors, 255);
}

/* 5. The speed of a walking command is clipped to the supported range, and counted. */
static void test_body_speed_clipped_to_supported_range(void **st)
{
    static const struct {
        uint8_t walk;
        uint16_t raw; /* 0.1 mm/s */
        wn_q16_t expect;
        uint32_t clipped; /* count after this frame */
    } cases[] = {
        {1, 1500, WN_Q16_MILLI(150), 0},  /* inside: untouched */
        {1, 300, WN_SPEED_MIN, 0},        /* the limits themselves are inside */
        {1, 2500, WN_SPEED_MAX, 0},
        {1, 20000, WN_SPEED_MAX, 1},      /* the DBC's 2.0 m/s */
        {1, 2501, WN_SPEED_MAX, 2},
        {1, 299, WN_SPEED_MIN, 3},
        {1, 0, WN_SPEED_MIN, 4},          /* "walk at 0" is not a supported command */
        {0, 20000, 0, 4},                 /* stand: the speed is not used, not counted */
        {0, 0, 0, 4},
    };
    unsigned c;
    wn_can_frame_t f;
    (void)st;
    assert_int_equal(setup_leg(WN_LEG_R3, 0), 0);
    for (c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        f = body_frame(cases[c].walk, cases[c].raw, (uint8_t)(c + 1u));
        assert_int_equal(wn_node_receive(&node, c * 20u, &f), WN_RX_ACCEPTED);
        assert_int_equal(node.cmd.walk, cases[c].walk);
        assert_int_equal(node.cmd.speed, cases[c].expect);
        assert_int_equal(node.clipped, cases[c].clipped);
        assert_int_equal(node.drops[WN_DROP_RANGE], 0);
    }
    /* what the agent is given: the clipped command, also after a step */
    f = body_frame(1, 20000, 12);
    assert_int_equal(wn_node_receive(&node, 200, &f), WN_RX_ACCEPTED);
    step_collect(200, NULL, NULL);
    assert_int_equal(node.cmd.speed, WN_SPEED_MAX);
    assert_int_equal(node.state, WN_NODE_WALKING);
}

/* 6. The stop a leg requests must be a frame the others accept, whatever the reason given. */
static void test_requested_estop_with_unknown_reason_is_accepted_by_all(void **st)
{
    static wn_node_t other;
    wn_config_t ocfg;
    wn_can_frame_t f;
    unsigned reason, seen;
    (void)st;
    wn_config_default(&ocfg, WN_LEG_L1);
    for (reason = 0; reason < 256u; reason += 17u) {
        assert_int_equal(setup_leg(WN_LEG_R1, 0), 0);
        assert_int_equal(wn_node_init(&other, &ocfg, 0), 0);
        wn_node_request_estop(&node, (uint8_t)reason);
        seen = 0;
        while (wn_node_tx_pop(&node, &f)) {
            assert_int_equal(f.id, WN_CAN_ID(WN_CAN_FN_EMERGENCY_STOP, 4));
            assert_int_equal(f.data[1], reason <= 4u ? reason : 2u); /* else node_fault */
            assert_int_equal(wn_node_receive(&other, 0, &f), WN_RX_ACCEPTED);
            assert_int_equal(other.estop, 1);
            assert_int_equal(other.estop_reason, f.data[1]);
            seen++;
        }
        assert_int_equal(seen, 1);
        assert_int_equal(node.estop_reason, reason <= 4u ? reason : 2u);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_future_stamped_frames_have_age_0),
        cmocka_unit_test(test_board_with_late_stamps_walks),
        cmocka_unit_test(test_estop_output_ground_contact_is_boolean),
        cmocka_unit_test(test_init_rejects_a_leg_that_is_not_one),
        cmocka_unit_test(test_counters_saturate),
        cmocka_unit_test(test_body_speed_clipped_to_supported_range),
        cmocka_unit_test(test_requested_estop_with_unknown_reason_is_accepted_by_all),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
