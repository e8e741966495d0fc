/*
 * test_node_fuzz.c - the firmware never trusts a frame: a leg node fed with a long stream of
 * random frames (random ids in and out of the DBC, random DLC up to 15, random flags and
 * payloads, near-valid frames with one field wrong) and stepped in between keeps running.
 * Every frame is accounted for exactly once (accepted, filtered, or dropped by reason), the
 * node's state stays within its ranges, and the joint targets stay within the joint limits.
 * `make test-ubsan` runs it under the undefined-behaviour sanitizer too.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "test_rng.h"

#include "walknet/node.h"
#include "walknet_dbc.h"

#define FRAMES 200000u

static wn_node_t node; /* large: keep it off the test's stack */

static test_rng_t rng = {0x2545F491u};

static uint32_t rnd(void)
{
    return test_rng_next(&rng);
}

/* A DBC id of any function and node (legs 1-6, body 7, and the unused 0, 8-15). */
static uint32_t dbc_like_id(void)
{
    static const uint32_t fns[] = {WN_CAN_FN_EMERGENCY_STOP, WN_CAN_FN_BODY_COMMAND, WN_CAN_FN_LEG_STATE,
                                   WN_CAN_FN_DIAGNOSTICS, WN_CAN_FN_HEARTBEAT};
    return WN_CAN_ID(fns[rnd() % 5u], rnd() % 16u);
}

static void random_frame(wn_can_frame_t *f)
{
    unsigned i;
    const uint32_t kind = rnd() % 4u;
    memset(f, 0, sizeof *f);
    f->id = kind == 0 ? rnd() : (kind == 1 ? (rnd() & 0x7FFu) : dbc_like_id());
    f->flags = (rnd() % 8u == 0) ? (uint8_t)(rnd() & 0xFFu) : 0u;
    if (kind >= 2 && wn_can_expected_dlc(f->id) >= 0 && rnd() % 4u != 0) {
        f->dlc = (uint8_t)wn_can_expected_dlc(f->id); /* right length, random content */
    } else {
        f->dlc = (uint8_t)(rnd() % 16u); /* a CAN FD-style or broken DLC */
    }
    for (i = 0; i < WN_CAN_MAX_DLC; i++) {
        f->data[i] = (uint8_t)rnd();
    }
}

static void test_random_frames_are_all_accounted_for(void **st)
{
    wn_config_t cfg;
    wn_sensors_t sensors;
    uint32_t k, accepted = 0, filtered = 0, dropped = 0, drops_total = 0;
    unsigned i, r;
    wn_ms_t now = 0;
    (void)st;
    wn_config_default(&cfg, WN_LEG_L2);
    wn_node_init(&node, &cfg, 0);
    memset(&sensors, 0, sizeof sensors);
    for (i = 0; i < WN_JOINTS; i++) {
        sensors.joint_angle[i] = cfg.geometry.q_rest[i];
    }
    sensors.ground_contact = 1;
    for (k = 0; k < FRAMES; k++) {
        wn_can_frame_t f, tx;
        random_frame(&f);
        switch (wn_node_receive(&node, now, &f)) {
        case WN_RX_ACCEPTED: accepted++; break;
        case WN_RX_FILTERED: filtered++; break;
        case WN_RX_DROPPED: dropped++; break;
        default: fail_msg("wn_node_receive returned an unknown result");
        }
        if (k % 20u == 19u) { /* a control tick every 20 frames */
            now += cfg.movement.control_period_ms;
            wn_node_step(&node, now, &sensors);
            while (wn_node_tx_pop(&node, &tx)) {
                assert_true(tx.dlc <= WN_CAN_MAX_DLC);
                assert_true(wn_can_id_known(tx.id));
                assert_int_equal(WN_CAN_ID_NODE(tx.id), WN_NODE_ID_OF_LEG(WN_LEG_L2));
            }
            for (i = 0; i < WN_JOINTS; i++) {
                assert_true(node.out.joint_target[i] >= cfg.geometry.joint_min[i]);
                assert_true(node.out.joint_target[i] <= cfg.geometry.joint_max[i]);
                sensors.joint_angle[i] = node.out.joint_target[i]; /* an ideal servo */
            }
            for (i = 0; i < WN_LEG_COUNT; i++) {
                assert_true(node.nb.leg[i].valid <= 1u);
                assert_true(node.nb.leg[i].state.swing <= 1u);
            }
            assert_true(node.estop <= 1u && node.cmd.walk <= 1u);
            assert_true(node.cmd.speed >= 0);
        }
    }
    for (r = 0; r < WN_DROP_REASONS; r++) {
        drops_total += node.drops[r];
    }
    print_message("%u frames: %u accepted, %u filtered, %u dropped (dlc %u, unknown id %u, range %u, "
                  "alive %u, own id %u)\n", (unsigned)FRAMES, (unsigned)accepted, (unsigned)filtered,
                  (unsigned)dropped, (unsigned)node.drops[WN_DROP_DLC],
                  (unsigned)node.drops[WN_DROP_UNKNOWN_ID], (unsigned)node.drops[WN_DROP_RANGE],
                  (unsigned)node.drops[WN_DROP_ALIVE], (unsigned)node.drops[WN_DROP_OWN_ID]);
    assert_int_equal(accepted + filtered + dropped, FRAMES);
    assert_int_equal(node.rx_ok, accepted);
    assert_int_equal(node.filtered, filtered);
    assert_int_equal(drops_total, dropped);
    /* the stream exercised every path */
    assert_true(accepted > 100u && filtered > 100u);
    for (r = 0; r < WN_DROP_REASONS; r++) {
        assert_true(node.drops[r] > 10u);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_frames_are_all_accounted_for),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
