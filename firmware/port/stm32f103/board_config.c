/*
 * port/stm32f103/board_config.c - check of the config page (board_config.h). Portable:
 * the page is read as bytes (little-endian, as it is stored), so the same code runs on
 * the host in tests/firmware/test_board_config.c and on the board against flash.
 *
 * A page that fails any check is not used at all: the board then keeps its servos off and
 * reports the status (main.c); it never falls back to a guessed leg.
 */
#include <stddef.h>
#include "walknet/types.h"
#include "board_config.h"
#include "crc32.h"

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint16_t rd16(const uint8_t *p)
{
    return (uint16_t)(p[0] | p[1] << 8);
}

/* One joint's numbers make sense: a valid reading window inside the 12-bit range that
 * holds the centre, a non-zero slope, a pulse window inside the servo limits that holds
 * the centre, a positive gain, direction +-1, reserved bytes 0. */
static int joint_ok(const wn_board_joint_cal_t *c)
{
    return c->adc_min_counts < c->adc_max_counts && c->adc_max_counts <= WN_BOARD_ADC_MAX_COUNTS &&
           c->adc_centre_counts >= c->adc_min_counts && c->adc_centre_counts <= c->adc_max_counts &&
           c->adc_rad_per_count != 0 &&
           c->pulse_min_us >= WN_BOARD_PULSE_MIN_US && c->pulse_max_us <= WN_BOARD_PULSE_MAX_US &&
           c->pulse_min_us < c->pulse_max_us &&
           c->pulse_centre_us >= c->pulse_min_us && c->pulse_centre_us <= c->pulse_max_us &&
           c->pulse_us_per_rad > 0 && (c->direction == 1 || c->direction == -1) &&
           c->reserved[0] == 0u && c->reserved[1] == 0u && c->reserved[2] == 0u;
}

wn_board_config_status_t wn_board_config_check(const uint8_t *page, uint32_t len, wn_board_config_t *out)
{
    wn_board_config_t cfg;
    uint32_t i;
    int j;
    if (len < sizeof(wn_board_config_t)) {
        return WN_BOARD_CONFIG_MISSING;
    }
    if (rd32(page + offsetof(wn_board_config_t, magic)) == 0xFFFFFFFFu) {
        return WN_BOARD_CONFIG_MISSING;
    }
    if (rd32(page + offsetof(wn_board_config_t, magic)) != (uint32_t)WN_BOARD_CONFIG_MAGIC) {
        return WN_BOARD_CONFIG_BAD_MAGIC;
    }
    if (rd16(page + offsetof(wn_board_config_t, version)) != (uint16_t)WN_BOARD_CONFIG_VERSION ||
        rd16(page + offsetof(wn_board_config_t, size)) != (uint16_t)sizeof(wn_board_config_t)) {
        return WN_BOARD_CONFIG_BAD_VERSION;
    }
    if (wn_crc32(page, (uint32_t)offsetof(wn_board_config_t, crc32)) !=
        rd32(page + offsetof(wn_board_config_t, crc32))) {
        return WN_BOARD_CONFIG_BAD_CRC;
    }
    /* Both targets are little-endian, so the checked bytes are the struct. */
    for (i = 0u; i < (uint32_t)sizeof cfg; ++i) {
        ((uint8_t *)&cfg)[i] = page[i];
    }
    if (cfg.leg >= (uint8_t)WN_LEG_COUNT || cfg.node_id != (uint8_t)(cfg.leg + 1u) || cfg.reserved[0] != 0u ||
        cfg.reserved[1] != 0u) {
        return WN_BOARD_CONFIG_BAD_LEG;
    }
    for (j = 0; j < WN_BOARD_CAL_JOINTS; ++j) {
        if (!joint_ok(&cfg.joint[j])) {
            return WN_BOARD_CONFIG_BAD_CALIBRATION;
        }
    }
    if (out) {
        *out = cfg;
    }
    return WN_BOARD_CONFIG_OK;
}
