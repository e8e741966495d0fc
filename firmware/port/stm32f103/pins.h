/*
 * port/stm32f103/pins.h - THE pin map of the leg board (Blue Pill, STM32F103CB).
 *
 * One table, read three ways: the port's code (leg_io.c, can_bxcan.c) takes the port and
 * pin of each signal from it, tools/wiring_diagram.py parses the WN_BOARD_PINS lines to
 * draw docs/img/wiring.png, and docs/boards.md shows the same table. Change a pin here and
 * the code and the picture follow. One line per signal:
 *   X(NAME, GPIO port letter, pin number, "MCU function", "wired to")
 * Joints are numbered as the firmware numbers them (types.h): 0 alpha, 1 beta, 2 gamma.
 */
#ifndef WN_PINS_H
#define WN_PINS_H

#define WN_BOARD_PINS(X)                                                                   \
    X(CAN_RX, A, 11, "CAN1_RX", "transceiver RXD (SN65HVD230 R / TJA1051 RXD)")           \
    X(CAN_TX, A, 12, "CAN1_TX", "transceiver TXD (SN65HVD230 D / TJA1051 TXD)")           \
    X(SERVO_ALPHA, B, 6, "TIM4_CH1", "servo 0 (alpha, coxa) signal")                     \
    X(SERVO_BETA, B, 7, "TIM4_CH2", "servo 1 (beta, femur) signal")                      \
    X(SERVO_GAMMA, B, 8, "TIM4_CH3", "servo 2 (gamma, tibia) signal")                    \
    X(POT_ALPHA, A, 0, "ADC1_IN0", "potentiometer 0 (alpha) wiper")                      \
    X(POT_BETA, A, 1, "ADC1_IN1", "potentiometer 1 (beta) wiper")                        \
    X(POT_GAMMA, A, 2, "ADC1_IN2", "potentiometer 2 (gamma) wiper")                      \
    X(FOOT_SWITCH, B, 12, "GPIO in, pull-up", "foot contact switch to GND (low = contact)") \
    X(LED, C, 13, "GPIO out", "status LED, active low (on the Blue Pill)")

/* Port letter and pin number of each signal as enum constants: WN_PIN_<NAME>_PORT is the
 * letter's index (A = 0), WN_PIN_<NAME> the pin. */
#define WN_PIN_PORT_A 0
#define WN_PIN_PORT_B 1
#define WN_PIN_PORT_C 2
#define WN_PIN_ENUM(name, port, pin, fn, to) WN_PIN_##name = (pin), WN_PIN_##name##_PORT = WN_PIN_PORT_##port,
enum wn_board_pin { WN_BOARD_PINS(WN_PIN_ENUM) WN_PIN_END_ };
#undef WN_PIN_ENUM

/* ADC1 channel of each joint's potentiometer: on the F103, INn is PAn for n = 0..7. */
#define WN_ADC_CHANNEL_OF_PA(pin) (pin)

#endif /* WN_PINS_H */
