/*
 * port/stm32f103/board_loop.h - the leg board's main loop without its registers: one leg
 * agent (the controller of one leg, paper Fig 4a/5) on its own board, talking to its
 * neighbours only over CAN (docs/boards.md, "Timing and the main loop").
 *
 * Portable: main.c gives it the board's I/O (wn_board_io_t: ADC, switch, servo pulses, LED,
 * watchdog, bus driver) and a wn_port_t; tests/firmware/test_board_loop.c gives it fakes and
 * checks the rules below on the host.
 *
 * Once per millisecond (wn_board_ms): sample the foot switch (debounce.h), poll the bus
 * driver; every control period (10 ms), after that sample, the control tick:
 *   - frames still unsent from the last tick are dropped (and counted by the driver);
 *   - ADC counts -> sensors through the config page's calibration (calib.h);
 *   - only with all three readings valid and the switch debounced: wn_node_poll (the tick's
 *     frames in, one node + agent step, frames out); the node's time starts at its first step;
 *   - servo pulses from the node's joint targets, but only once the node has stepped on a
 *     valid reading AND accepted a BODY_COMMAND (before: no pulses, servos limp); from then on
 *     the node decides (e-stop holds, a lost body command stands: node.h); an invalid reading
 *     later skips the step and keeps the last pulses;
 *   - BOARD_DIAGNOSTICS when due (board_diag.h); the bus driver polled; the watchdog kicked.
 * A missing or corrupt config page: no node, no pulses ever, no leg guessed,
 * BOARD_DIAGNOSTICS_UNCONFIGURED every second, the LED flashes the status.
 * All state in one wn_board_t; no heap, no float.
 */
#ifndef WN_BOARD_LOOP_H
#define WN_BOARD_LOOP_H

#include <stdint.h>
#include "walknet/config.h"
#include "walknet/node.h"
#include "walknet/port.h"
#include "board_config.h"
#include "board_diag.h"
#include "debounce.h"

#define WN_BOARD_TICK_MS 10u /* control tick without a config: the LEG_STATE cycle of the DBC */

/* What the loop needs from the hardware (leg_io.h, can_bxcan.h, clock.h on the board). */
typedef struct {
    void *ctx;
    void (*read_adc)(void *ctx, uint16_t counts[WN_JOINTS]);
    uint8_t (*switch_raw)(void *ctx);                            /* 1 = contact */
    void (*set_pulses)(void *ctx, const uint16_t pulse_us[WN_JOINTS]);
    void (*led)(void *ctx, int on);
    void (*kick_watchdog)(void *ctx);
    void (*bus_poll)(void *ctx);        /* once per ms and after the tick's frames are queued */
    void (*bus_drop_unsent)(void *ctx); /* at each tick, before the node runs */
    void (*bus_counters)(void *ctx, wn_board_diag_t *d); /* the four CAN counters into d */
} wn_board_io_t;

typedef struct {
    wn_ms_t ms;                 /* milliseconds since boot */
    wn_board_config_t cfg;      /* the checked config page (used only if cfg_status == OK) */
    uint8_t cfg_status;         /* wn_board_config_status_t */
    uint8_t can_ok;             /* the bus driver runs */
    uint8_t node_started;       /* wn_node_init done at the first valid tick */
    uint8_t servos_on;
    uint8_t sensor_fault;       /* the last tick's reading was not valid */
    wn_config_t node_cfg;
    wn_node_t node;
    wn_board_io_t io;
    wn_port_t port;
    wn_debounce_t contact;
    wn_sensors_t sensors;
    uint16_t adc[WN_JOINTS];
    uint16_t pulse_us[WN_JOINTS];
    wn_board_diag_t diag;
    wn_ms_t next_diag_ms;
} wn_board_t;

/* Check the config page (page, len bytes) and set the board up; servos off. */
void wn_board_start(wn_board_t *b, const uint8_t *page, uint32_t len, uint8_t reset_cause, uint32_t uid24,
                    const wn_board_io_t *io);
/* The ids the bus filters must let in (the node's acceptance list; none without a config). */
unsigned wn_board_accept(const wn_board_t *b, const uint32_t **ids);
/* The bus driver's port (its now_ms should return b->ms) and whether the driver runs. */
void wn_board_attach(wn_board_t *b, const wn_port_t *port, int can_ok);
/* One millisecond has passed. */
void wn_board_ms(wn_board_t *b);

#endif /* WN_BOARD_LOOP_H */
