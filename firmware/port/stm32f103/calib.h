/*
 * port/stm32f103/calib.h - a leg board's joint calibration: ADC counts -> joint angle,
 * joint angle -> servo pulse width (formulas and Q formats in board_config.h).
 *
 * Portable C99 without register access: the board image uses it in its control tick, the
 * host library compiles the same file so that a host run can be given exactly the board's
 * sensor quantisation (issue 7), and tests/firmware/test_board_calib.c tests it.
 * Angles in Q16 rad (fixed.h), wrapped into (-pi, pi] as the agent expects them.
 */
#ifndef WN_CALIB_H
#define WN_CALIB_H

#include <stdint.h>
#include "walknet/types.h"
#include "board_config.h"

/* Pulse width that means "servo off": no pulses at all (hobby servos go limp). */
#define WN_CALIB_PULSE_OFF 0u

/* One ADC reading -> joint angle (Q16 rad) in *rad. 0 = valid, -1 = counts outside
 * [adc_min_counts, adc_max_counts] (no valid reading: *rad untouched). */
int wn_calib_adc_to_rad(const wn_board_joint_cal_t *c, uint16_t counts, wn_q16_t *rad);

/* Joint target (Q16 rad) -> pulse width in us, rounded to nearest and clipped to
 * [pulse_min_us, pulse_max_us]. The angle difference to pulse_centre_rad is wrapped into
 * (-pi, pi] first, so a target just across the +-pi seam does not swing the servo round. */
uint16_t wn_calib_rad_to_pulse_us(const wn_board_joint_cal_t *c, wn_q16_t rad);

/* All three joints and the (debounced) contact into one sensor record: 0 = every reading
 * valid, else bit j set for each joint j whose reading was invalid (s untouched then). */
int wn_calib_sensors(const wn_board_config_t *cfg, const uint16_t counts[WN_JOINTS],
                     uint8_t contact, wn_sensors_t *s);

/* Joint targets -> three pulse widths. */
void wn_calib_pulses(const wn_board_config_t *cfg, const wn_q16_t q[WN_JOINTS],
                     uint16_t pulse_us[WN_JOINTS]);

#endif /* WN_CALIB_H */
