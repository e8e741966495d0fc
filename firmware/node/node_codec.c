/*
 * node_codec.c - the node's units <-> the raw values of can_protocol/walknet.dbc.
 *
 * Bit packing is the generated cantools codec (walknet_dbc.c, built from the DBC); this
 * file only scales: lengths Q16 m <-> 0.1 mm (DBC scale 0.0001 m), speed Q16 m/s <->
 * 0.1 mm/s, TIME_SINCE_TOUCHDOWN ms <-> ms (scale 0.001 s). Rounding is to nearest, ties
 * away from zero, as in fixed.h. The golden vectors (q16 field) check these scales
 * against the DBC. The six LEG_STATE_<leg> entries share one layout (can_protocol/tools/
 * make_dbc.py writes them from one template), so the L1 codec serves every leg; the
 * golden vectors of all six legs are checked against it.
 */
#include "walknet/node.h"
#include "walknet_dbc.h"

#define RAW_PER_UNIT 10000 /* 1 m = 10000 x 0.1 mm; 1 m/s = 10000 x 0.1 mm/s */

/* num / den rounded to nearest, ties away from zero; den > 0. */
static int64_t div_round(int64_t num, int64_t den)
{
    return (num >= 0) ? (num + den / 2) / den : -((-num + den / 2) / den);
}

static int32_t clip(int64_t v, int32_t lo, int32_t hi)
{
    return (v < lo) ? lo : (v > hi) ? hi : (int32_t)v;
}

int32_t wn_can_length_to_raw(wn_q16_t m)
{
    /* Saturate at the DBC range so that our own frames are never out of range. */
    return clip(div_round((int64_t)m * RAW_PER_UNIT, 65536), -4000, 4000);
}

wn_q16_t wn_can_raw_to_length(int32_t raw)
{
    return (wn_q16_t)div_round((int64_t)raw * 65536, RAW_PER_UNIT);
}

int32_t wn_can_speed_to_raw(wn_q16_t v)
{
    return clip(div_round((int64_t)v * RAW_PER_UNIT, 65536), 0, 20000);
}

wn_q16_t wn_can_raw_to_speed(int32_t raw)
{
    return (wn_q16_t)div_round((int64_t)raw * 65536, RAW_PER_UNIT);
}

void wn_can_pack_leg_state(uint8_t data[8], const wn_leg_state_t *s, uint8_t alive)
{
    struct walknet_dbc_leg_state_l1_t m;
    m.swing = (uint8_t)(s->swing ? 1u : 0u);
    m.ground_contact = (uint8_t)(s->ground_contact ? 1u : 0u);
    m.alive = (uint8_t)(alive & 0x0Fu);
    m.foot_x = (int16_t)wn_can_length_to_raw(s->foot_x);
    m.foot_z = (int16_t)wn_can_length_to_raw(s->foot_z);
    m.pep_x = (int16_t)wn_can_length_to_raw(s->pep_x);
    m.time_since_touchdown = s->ms_since_touchdown;
    m.held_back = (uint8_t)(s->held_back ? 1u : 0u);
    (void)walknet_dbc_leg_state_l1_pack(data, &m, 8u);
}

int wn_can_unpack_leg_state(const uint8_t data[8], wn_leg_state_t *s, uint8_t *alive)
{
    struct walknet_dbc_leg_state_l1_t m;
    if (walknet_dbc_leg_state_l1_unpack(&m, data, 8u) != 0) {
        return -1;
    }
    if (!walknet_dbc_leg_state_l1_foot_x_is_in_range(m.foot_x) ||
        !walknet_dbc_leg_state_l1_foot_z_is_in_range(m.foot_z) ||
        !walknet_dbc_leg_state_l1_pep_x_is_in_range(m.pep_x) ||
        !walknet_dbc_leg_state_l1_time_since_touchdown_is_in_range(m.time_since_touchdown)) {
        return -1;
    }
    s->swing = m.swing;
    s->ground_contact = m.ground_contact;
    s->foot_x = wn_can_raw_to_length(m.foot_x);
    s->foot_z = wn_can_raw_to_length(m.foot_z);
    s->pep_x = wn_can_raw_to_length(m.pep_x);
    s->ms_since_touchdown = m.time_since_touchdown;
    s->held_back = m.held_back;
    *alive = m.alive;
    return 0;
}
