/*
 * port/stm32f103/calib.c - joint calibration arithmetic (calib.h). Integer only: 64-bit
 * intermediates, round to nearest with ties away from zero as fixed.c does, so that the
 * host build and the Cortex-M3 build give the same angles bit for bit.
 */
#include "calib.h"

typedef char wn_calib_joints_check[(WN_BOARD_CAL_JOINTS == WN_JOINTS) ? 1 : -1];

/* v / 2^shift, rounded to nearest, ties away from zero. */
static int64_t round_shift(int64_t v, unsigned shift)
{
    const int64_t half = (int64_t)1 << (shift - 1u);
    return (v >= 0) ? ((v + half) >> shift) : -((-v + half) >> shift);
}

int wn_calib_adc_to_rad(const wn_board_joint_cal_t *c, uint16_t counts, wn_q16_t *rad)
{
    int64_t delta;
    if (counts < c->adc_min_counts || counts > c->adc_max_counts) {
        return -1;
    }
    /* counts * Q28 rad/count = Q28 rad; >> 12 = Q16 rad. */
    delta = round_shift(((int64_t)counts - (int64_t)c->adc_centre_counts) * (int64_t)c->adc_rad_per_count, 12u);
    *rad = wn_wrap_angle(wn_sat32((int64_t)c->adc_centre_rad + delta));
    return 0;
}

uint16_t wn_calib_rad_to_pulse_us(const wn_board_joint_cal_t *c, wn_q16_t rad)
{
    /* Q16 rad * Q16 us/rad = Q32 us. |delta| <= pi, so the product fits in 64 bits. */
    const wn_q16_t delta = wn_wrap_angle(wn_sub(rad, c->pulse_centre_rad));
    int64_t us = round_shift((int64_t)delta * (int64_t)c->pulse_us_per_rad, 32u);
    if (c->direction < 0) {
        us = -us;
    }
    us += (int64_t)c->pulse_centre_us;
    if (us < (int64_t)c->pulse_min_us) {
        us = (int64_t)c->pulse_min_us;
    }
    if (us > (int64_t)c->pulse_max_us) {
        us = (int64_t)c->pulse_max_us;
    }
    return (uint16_t)us;
}

int wn_calib_sensors(const wn_board_config_t *cfg, const uint16_t counts[WN_JOINTS],
                     uint8_t contact, wn_sensors_t *s)
{
    wn_q16_t q[WN_JOINTS];
    int bad = 0;
    int j;
    for (j = 0; j < WN_JOINTS; ++j) {
        if (wn_calib_adc_to_rad(&cfg->joint[j], counts[j], &q[j]) != 0) {
            bad |= 1 << j;
        }
    }
    if (bad == 0) {
        for (j = 0; j < WN_JOINTS; ++j) {
            s->joint_angle[j] = q[j];
        }
        s->ground_contact = contact ? 1u : 0u;
    }
    return bad;
}

void wn_calib_pulses(const wn_board_config_t *cfg, const wn_q16_t q[WN_JOINTS],
                     uint16_t pulse_us[WN_JOINTS])
{
    int j;
    for (j = 0; j < WN_JOINTS; ++j) {
        pulse_us[j] = wn_calib_rad_to_pulse_us(&cfg->joint[j], q[j]);
    }
}
