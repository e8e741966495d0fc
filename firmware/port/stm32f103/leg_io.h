/*
 * port/stm32f103/leg_io.h - the leg's sense organs and muscles on the board (pins.h):
 * three joint-angle potentiometers on ADC1, the foot-contact switch, three servo pulses
 * on TIM4 and the status LED. Raw values only (ADC counts, microseconds, pin levels): the
 * calibration (calib.h) turns them into the agent's units.
 */
#ifndef WN_LEG_IO_H
#define WN_LEG_IO_H

#include <stdint.h>
#include "walknet/types.h"

/* GPIO, TIM4 (1 MHz count, 20 ms period, outputs low = servos off) and ADC1 (powered,
 * calibrated). */
void wn_leg_io_init(void);
/* One single regular conversion of each joint's channel: 12-bit counts. A conversion that
 * does not finish gives 0xFFFF (outside every valid window). */
void wn_leg_io_read_adc(uint16_t counts[WN_JOINTS]);
/* Raw foot switch: 1 = contact (pin low: the switch closes to GND). */
uint8_t wn_leg_io_switch_raw(void);
/* Pulse widths in us (CCR1..3); 0 = no pulses (servo limp). */
void wn_leg_io_set_pulses(const uint16_t pulse_us[WN_JOINTS]);
void wn_leg_io_servos_off(void);
void wn_leg_io_led(int on);

#endif /* WN_LEG_IO_H */
