/*
 * test_codec.c - the generated C codec and the node's scaling against the golden vectors
 * of can_protocol/golden_vectors.json (made from walknet.dbc with cantools; the pytest
 * side checks the same bytes).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "walknet/node.h"
#include "walknet_golden.h"

/* Every vector: unpack, compare each raw signal, pack, compare the bytes. */
static void test_generated_codec_matches_golden(void **st)
{
    (void)st;
    assert_true(WN_GOLDEN_FRAME_COUNT > 100);
    assert_int_equal(wn_golden_codec_check(), 0);
}

/* The node packs its own state (Q16 metres, ms) into exactly the golden bytes. */
static void test_leg_state_pack_from_q16(void **st)
{
    int i;
    (void)st;
    assert_true(WN_GOLDEN_LEG_STATE_COUNT >= 6 * 7);
    for (i = 0; i < WN_GOLDEN_LEG_STATE_COUNT; i++) {
        const wn_golden_leg_state_t *g = &wn_golden_leg_state[i];
        uint8_t d[8];
        memset(d, 0xEE, sizeof d);
        wn_can_pack_leg_state(d, &g->state, g->alive);
        assert_memory_equal(d, g->data, 8);
    }
}

/* ... and decodes the golden bytes to exactly the golden Q16 numbers. */
static void test_leg_state_unpack_to_q16(void **st)
{
    int i;
    (void)st;
    for (i = 0; i < WN_GOLDEN_LEG_STATE_COUNT; i++) {
        const wn_golden_leg_state_t *g = &wn_golden_leg_state[i];
        wn_leg_state_t s;
        uint8_t alive = 99;
        assert_int_equal(wn_can_unpack_leg_state(g->data, &s, &alive), 0);
        assert_int_equal(alive, g->alive);
        assert_int_equal(s.swing, g->state.swing);
        assert_int_equal(s.ground_contact, g->state.ground_contact);
        assert_int_equal(s.foot_x, g->state.foot_x);
        assert_int_equal(s.foot_z, g->state.foot_z);
        assert_int_equal(s.pep_x, g->state.pep_x);
        assert_int_equal(s.ms_since_touchdown, g->state.ms_since_touchdown);
    }
}

static void test_body_command_speed_scale(void **st)
{
    int i;
    (void)st;
    assert_true(WN_GOLDEN_BODY_COMMAND_COUNT >= 3);
    for (i = 0; i < WN_GOLDEN_BODY_COMMAND_COUNT; i++) {
        const wn_golden_body_command_t *g = &wn_golden_body_command[i];
        int32_t raw = (int32_t)(g->data[1] | (g->data[2] << 8));
        assert_int_equal(wn_can_raw_to_speed(raw), g->cmd.speed);
        assert_int_equal(wn_can_speed_to_raw(g->cmd.speed), raw);
    }
}

/* Lengths beyond the DBC range are clipped on transmit, so own frames stay in range. */
static void test_length_saturates_at_dbc_range(void **st)
{
    (void)st;
    assert_int_equal(wn_can_length_to_raw(WN_Q16_INT(1)), 4000);
    assert_int_equal(wn_can_length_to_raw(-WN_Q16_INT(1)), -4000);
    assert_int_equal(wn_can_length_to_raw(WN_Q16_MAX), 4000);
    assert_int_equal(wn_can_length_to_raw(WN_Q16_MIN), -4000);
    assert_int_equal(wn_can_speed_to_raw(-WN_Q16_ONE), 0);
    assert_int_equal(wn_can_speed_to_raw(WN_Q16_INT(5)), 20000);
    /* rounding to nearest, ties away from zero: 0.00005 m is half an LSB */
    assert_int_equal(wn_can_length_to_raw(WN_Q16_MILLI(123)), 1230);
    assert_int_equal(wn_can_length_to_raw(-WN_Q16_MILLI(123)), -1230);
}

/* A LEG_STATE payload with FOOT_X raw 4001 (just beyond 0.4 m) is refused. */
static void test_unpack_refuses_out_of_range(void **st)
{
    wn_leg_state_t s = {0, 0, 0, 0, 0, 0, 0};
    wn_leg_state_t before;
    uint8_t d[8], alive = 0;
    (void)st;
    wn_can_pack_leg_state(d, &s, 1);
    /* FOOT_X sits at bits 6..18: raw 4001 = 0x0FA1 */
    d[0] = (uint8_t)((d[0] & 0x3Fu) | ((0x0FA1u & 0x03u) << 6));
    d[1] = (uint8_t)((0x0FA1u >> 2) & 0xFFu);
    d[2] = (uint8_t)((d[2] & 0xF8u) | ((0x0FA1u >> 10) & 0x07u));
    s.foot_x = 12345;
    before = s;
    assert_int_equal(wn_can_unpack_leg_state(d, &s, &alive), -1);
    assert_int_equal(s.foot_x, before.foot_x);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_generated_codec_matches_golden),
        cmocka_unit_test(test_leg_state_pack_from_q16),
        cmocka_unit_test(test_leg_state_unpack_to_q16),
        cmocka_unit_test(test_body_command_speed_scale),
        cmocka_unit_test(test_length_saturates_at_dbc_range),
        cmocka_unit_test(test_unpack_refuses_out_of_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
