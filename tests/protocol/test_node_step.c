/*
 * test_node_step.c - the node's control tick: LEG_STATE every step, heartbeat and
 * diagnostics at their DBC cycle times, the emergency-stop hold, the body-command stand,
 * overruns, uncollected frames, and wn_node_poll through a port (walknet/node.h).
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

static wn_node_t node;
static wn_sensors_t sensors;

static void setup_leg(wn_leg_id_t leg)
{
    wn_config_t cfg;
    int i;
    wn_config_default(&cfg, leg);
    wn_node_init(&node, &cfg, 0);
    for (i = 0; i < WN_JOINTS; i++) {
        sensors.joint_angle[i] = cfg.geometry.q_rest[i];
    }
    sensors.ground_contact = 1;
}

/* Step at now, collect the frames, count them by function; ideal servo. */
static unsigned step_collect(wn_ms_t now, unsigned count[8], wn_can_frame_t *last_state)
{
    wn_can_frame_t f;
    unsigned n = 0;
    int i;
    wn_node_step(&node, now, &sensors);
    while (wn_node_tx_pop(&node, &f)) {
        assert_int_equal(WN_CAN_ID_NODE(f.id), node.node_id);
        assert_int_equal((int)f.dlc, wn_can_expected_dlc(f.id));
        count[WN_CAN_ID_FN(f.id)]++;
        if (WN_CAN_ID_FN(f.id) == WN_CAN_FN_LEG_STATE && last_state) {
            *last_state = f;
        }
        n++;
    }
    for (i = 0; i < WN_JOINTS; i++) {
        sensors.joint_angle[i] = node.out.joint_target[i];
    }
    return n;
}

static void test_cycle_times(void **st)
{
    unsigned count[8] = {0}, k;
    uint8_t last_alive = 0xFF;
    wn_can_frame_t ls;
    (void)st;
    setup_leg(WN_LEG_R2);
    for (k = 0; k < 120; k++) { /* 0 .. 1190 ms */
        step_collect(k * 10u, count, &ls);
        if (last_alive != 0xFF) {
            assert_int_equal((ls.data[0] >> 2) & 0x0F, (last_alive + 1) & 0x0F);
        }
        last_alive = (uint8_t)((ls.data[0] >> 2) & 0x0F);
    }
    assert_int_equal(count[WN_CAN_FN_LEG_STATE], 120);
    assert_int_equal(count[WN_CAN_FN_HEARTBEAT], 12);
    assert_int_equal(count[WN_CAN_FN_DIAGNOSTICS], 1);
    assert_int_equal(count[WN_CAN_FN_EMERGENCY_STOP], 0);
    assert_int_equal(node.tx_errors, 0);
    assert_int_equal(node.overruns, 0);
}

static void test_heartbeat_content(void **st)
{
    wn_can_frame_t f;
    struct walknet_dbc_heartbeat_l1_t hb;
    unsigned k, found = 0;
    (void)st;
    setup_leg(WN_LEG_L1);
    for (k = 0; k <= 10; k++) {
        wn_can_frame_t b = body_frame(1, 1000, (uint8_t)k);
        wn_node_receive(&node, k * 10u, &b);
        wn_node_step(&node, k * 10u, &sensors);
        while (wn_node_tx_pop(&node, &f)) {
            if (WN_CAN_ID_FN(f.id) == WN_CAN_FN_HEARTBEAT && k == 10) {
                walknet_dbc_heartbeat_l1_unpack(&hb, f.data, f.dlc);
                assert_int_equal(hb.state, WN_NODE_WALKING);
                assert_int_equal(hb.fw_version, WN_FW_VERSION);
                assert_int_equal(hb.uptime, 100);
                found++;
            }
        }
    }
    assert_int_equal(found, 1);
}

static void test_estop_holds_the_joints(void **st)
{
    unsigned count[8] = {0}, k;
    wn_q16_t held[WN_JOINTS];
    wn_can_frame_t f;
    int i;
    (void)st;
    setup_leg(WN_LEG_L3);
    for (k = 0; k < 5; k++) {
        step_collect(k * 10u, count, NULL);
    }
    for (i = 0; i < WN_JOINTS; i++) {
        held[i] = node.last_q[i];
    }
    memset(&f, 0, sizeof f);
    f.id = WN_CAN_ID(WN_CAN_FN_EMERGENCY_STOP, WN_NODE_ID_BODY);
    f.dlc = 2;
    f.data[0] = 1;
    f.data[1] = 1;
    assert_int_equal(wn_node_receive(&node, 55, &f), WN_RX_ACCEPTED);
    for (k = 6; k < 20; k++) {
        for (i = 0; i < WN_JOINTS; i++) {
            sensors.joint_angle[i] += WN_Q16_MILLI(5); /* someone pushes the leg */
        }
        wn_node_step(&node, k * 10u, &sensors);
        while (wn_node_tx_pop(&node, &f)) {
        }
        for (i = 0; i < WN_JOINTS; i++) {
            assert_int_equal(node.out.joint_target[i], held[i]);
        }
        assert_int_equal(node.state, WN_NODE_FAULT);
        {
            /* what it broadcasts is where the pushed leg is now, not where it stopped */
            const wn_vec2_t foot = wn_dk_foot(&node.cfg.geometry, sensors.joint_angle);
            assert_int_equal(node.out.own.foot_x, foot.x);
            assert_int_equal(node.out.own.foot_z, foot.z);
            /* and a stopped leg: no return stroke, the default PEP, time running on */
            assert_int_equal(node.out.own.swing, 0);
            assert_int_equal(node.out.own.pep_x, node.cfg.movement.pep_x);
            assert_int_equal(node.out.own.ms_since_touchdown,
                             (uint16_t)(k * 10u - node.agent.touchdown_ms));
        }
    }
    memset(&f, 0, sizeof f); /* release from the body */
    f.id = WN_CAN_ID(WN_CAN_FN_EMERGENCY_STOP, WN_NODE_ID_BODY);
    f.dlc = 2;
    wn_node_receive(&node, 200, &f);
    wn_node_step(&node, 200, &sensors);
    assert_int_equal(node.estop, 0);
    assert_int_equal(node.agent_ready, 1);
    assert_true(node.state != WN_NODE_FAULT);
}

static void test_body_silence_gives_stand_command(void **st)
{
    unsigned count[8] = {0}, k;
    (void)st;
    setup_leg(WN_LEG_R1);
    for (k = 0; k < 30; k++) {
        if (k < 5) {
            wn_can_frame_t b = body_frame(1, 2000, (uint8_t)k);
            wn_node_receive(&node, k * 10u, &b);
        }
        step_collect(k * 10u, count, NULL);
        if (k < 14) { /* last command at 40 ms, valid up to 140 ms */
            assert_int_equal(node.cmd.walk, 1);
            assert_int_equal(node.state, WN_NODE_WALKING);
        } else if (k >= 15) {
            assert_int_equal(node.cmd.walk, 0);
            assert_int_equal(node.state, WN_NODE_STANDBY);
        }
    }
}

static void test_overrun_and_uncollected(void **st)
{
    (void)st;
    setup_leg(WN_LEG_L2);
    wn_node_step(&node, 0, &sensors);
    wn_node_step(&node, 10, &sensors); /* the first step's frames were never taken */
    assert_true(node.tx_errors >= 2);  /* LEG_STATE + HEARTBEAT of the first step */
    wn_node_step(&node, 25, &sensors); /* 15 ms: still fine */
    assert_int_equal(node.overruns, 0);
    wn_node_step(&node, 41, &sensors); /* 16 ms > 1.5 periods */
    assert_int_equal(node.overruns, 1);
}

static void test_requested_estop_survives_the_next_step(void **st)
{
    wn_can_frame_t f;
    int seen = 0;
    (void)st;
    setup_leg(WN_LEG_R3);
    wn_node_step(&node, 0, &sensors);
    while (wn_node_tx_pop(&node, &f)) {
    }
    wn_node_request_estop(&node, 2);
    wn_node_step(&node, 10, &sensors);
    while (wn_node_tx_pop(&node, &f)) {
        if (f.id == WN_CAN_ID(WN_CAN_FN_EMERGENCY_STOP, 6)) {
            assert_int_equal(f.data[0] & 1, 1);
            assert_int_equal(f.data[1], 2);
            seen = 1;
        }
    }
    assert_true(seen);
    assert_int_equal(node.estop, 1);
}

/* A port made of two small queues and a settable clock. */
typedef struct {
    wn_can_frame_t rx[8];
    int rx_n, rx_i;
    wn_can_frame_t tx[8];
    int tx_n;
    wn_ms_t now;
    int fail_send;
} mem_port_t;

static int mem_send(void *c, const wn_can_frame_t *f)
{
    mem_port_t *p = c;
    if (p->fail_send || p->tx_n >= 8) {
        return -1;
    }
    p->tx[p->tx_n++] = *f;
    return 0;
}

static int mem_receive(void *c, wn_can_frame_t *f)
{
    mem_port_t *p = c;
    if (p->rx_i >= p->rx_n) {
        return 0;
    }
    *f = p->rx[p->rx_i++];
    return 1;
}

static wn_ms_t mem_now(void *c)
{
    return ((mem_port_t *)c)->now;
}

static void test_poll_through_a_port(void **st)
{
    static mem_port_t mp;
    wn_port_t port = {&mp, mem_send, mem_receive, mem_now};
    (void)st;
    memset(&mp, 0, sizeof mp);
    setup_leg(WN_LEG_L1);
    mp.rx[mp.rx_n++] = body_frame(1, 500, 0);
    mp.now = 0;
    wn_node_poll(&node, &port, &sensors);
    assert_int_equal(node.rx_ok, 1);
    assert_int_equal(node.cmd.walk, 1);
    assert_int_equal(mp.tx_n, 2); /* LEG_STATE_L1 + HEARTBEAT_L1 */
    assert_int_equal(mp.tx[0].id, 0x021);
    assert_int_equal(mp.tx[1].id, 0x071);
    mp.fail_send = 1;
    mp.now = 10;
    wn_node_poll(&node, &port, &sensors);
    assert_int_equal(node.tx_errors, 1);
}

static wn_can_frame_t swing_frame(wn_leg_id_t leg, uint8_t alive)
{
    wn_can_frame_t f;
    wn_leg_state_t st;
    memset(&f, 0, sizeof f);
    memset(&st, 0, sizeof st);
    st.swing = 1; /* return stroke: rule 1 moves the rostral leg's PEP back */
    st.foot_x = 0;
    st.foot_z = -WN_Q16_MILLI(80);
    st.pep_x = -WN_Q16_MILLI(40);
    f.id = WN_CAN_ID(WN_CAN_FN_LEG_STATE, WN_NODE_ID_OF_LEG(leg));
    f.dlc = 8;
    wn_can_pack_leg_state(f.data, &st, alive);
    return f;
}

/* PEP of L1 after running from t0 to t1, with L2 (its caudal neighbour) swinging on the bus
 * until t_silent. */
static wn_q16_t pep_with_caudal_swing(wn_ms_t t_silent, wn_ms_t t_end)
{
    unsigned count[8] = {0};
    wn_ms_t t;
    uint8_t alive = 0;
    setup_leg(WN_LEG_L1);
    for (t = 0; t <= t_end; t += 10) {
        wn_can_frame_t b = body_frame(1, 500, (uint8_t)(t / 10u));
        wn_node_receive(&node, t, &b);
        if (t < t_silent) {
            wn_can_frame_t f = swing_frame(WN_LEG_L2, alive++);
            wn_node_receive(&node, t, &f);
        }
        step_collect(t, count, NULL);
    }
    return node.out.own.pep_x;
}

/* A stale neighbour has no influence: the PEP is the one without that neighbour. */
static void test_stale_neighbour_has_no_influence(void **st)
{
    wn_q16_t alone, influenced, after_stale;
    (void)st;
    alone = pep_with_caudal_swing(0, 1000);
    influenced = pep_with_caudal_swing(2000, 1000);
    after_stale = pep_with_caudal_swing(500, 1000);
    assert_true(influenced < alone); /* rule 1 acts while the neighbour is valid */
    assert_int_equal(node.nb.leg[WN_LEG_L2].valid, 0);
    assert_int_equal(after_stale, alone);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cycle_times),
        cmocka_unit_test(test_heartbeat_content),
        cmocka_unit_test(test_estop_holds_the_joints),
        cmocka_unit_test(test_body_silence_gives_stand_command),
        cmocka_unit_test(test_overrun_and_uncollected),
        cmocka_unit_test(test_requested_estop_survives_the_next_step),
        cmocka_unit_test(test_poll_through_a_port),
        cmocka_unit_test(test_stale_neighbour_has_no_influence),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
