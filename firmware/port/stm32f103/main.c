/*
 * port/stm32f103/main.c - the leg board's main loop: one leg agent (the controller of one
 * leg, paper Fig 4a/5) on its own board, talking to its neighbours only over CAN.
 *
 * Boot: reset cause, clocks (72 MHz), SysTick, leg I/O (servos off), watchdog, config page
 * check (board_config.h), bxCAN with the node's acceptance list as hardware filters.
 * Then, polled, once per millisecond (SysTick COUNTFLAG, docs/boards.md "Timing"):
 *   - sample the foot switch (debounce.h), drain the CAN FIFOs, refill the mailboxes;
 *   - every 10th ms, the control tick (the LEG_STATE cycle of the DBC):
 *     ADC -> sensors through the calibration; if the reading and the switch are valid,
 *     wn_node_poll (the tick's frames in, one agent step, frames out); servo pulses from
 *     the joint targets; BOARD_DIAGNOSTICS when due; kick the watchdog.
 * Servos stay off (no pulses) until the node has stepped on a valid reading AND has heard
 * a BODY_COMMAND; from then on the node decides (e-stop holds the joints, a lost body
 * command makes the leg stand: node.h). An invalid reading later holds the last pulses and
 * skips the step. A missing or corrupt config page: servos off for good, no leg guessed,
 * BOARD_DIAGNOSTICS_UNCONFIGURED every second, LED flashes the status code.
 * All state lives in one struct (wn_board_t); no heap, no float.
 */
#include "walknet/config.h"
#include "walknet/node.h"
#include "board_config.h"
#include "board_diag.h"
#include "calib.h"
#include "can_bxcan.h"
#include "clock.h"
#include "debounce.h"
#include "leg_io.h"

#define WN_BOARD_TICK_MS 10u /* control tick without a config: the LEG_STATE cycle of the DBC */

typedef struct {
    wn_ms_t ms;                       /* milliseconds since boot (SysTick) */
    wn_board_config_t cfg;            /* the checked config page (valid if cfg_status == OK) */
    uint8_t cfg_status;               /* wn_board_config_status_t */
    uint8_t clock_ok, can_ok;
    uint8_t node_started;             /* wn_node_init done at the first valid tick */
    uint8_t servos_on;
    uint8_t sensor_fault;
    wn_config_t node_cfg;
    wn_node_t node;
    wn_bxcan_t can;
    wn_port_t port;
    wn_debounce_t contact;
    wn_sensors_t sensors;
    uint16_t adc[WN_JOINTS];
    uint16_t pulse_us[WN_JOINTS];
    wn_board_diag_t diag;
    wn_ms_t next_diag_ms;
} wn_board_t;

static wn_board_t board;

static uint8_t node_id(const wn_board_t *b)
{
    return (b->cfg_status == WN_BOARD_CONFIG_OK) ? WN_NODE_ID_OF_LEG(b->cfg.leg) : WN_NODE_ID_UNCONFIGURED;
}

static void send_board_diag(wn_board_t *b)
{
    wn_can_frame_t f;
    b->diag.config_status = b->cfg_status;
    b->diag.sensor_fault = b->sensor_fault;
    b->diag.servos_on = b->servos_on;
    b->diag.can_rx_overruns = b->can.rx_overruns;
    b->diag.can_tx_failures = b->can.tx_failures;
    b->diag.can_error_passive = b->can.error_passive_events;
    b->diag.can_bus_off = b->can.bus_off_events;
    if (wn_board_diag_due(&b->diag)) {
        wn_board_diag_frame(&b->diag, node_id(b), &f);
        (void)wn_bxcan_send(&b->can, &f);
    }
}

static void control_tick(wn_board_t *b)
{
    wn_sensors_t s = b->sensors;
    int bad;
    wn_bxcan_drop_unsent(&b->can);
    if (b->cfg_status != WN_BOARD_CONFIG_OK) {
        return;
    }
    wn_leg_io_read_adc(b->adc);
    bad = wn_calib_sensors(&b->cfg, b->adc, b->contact.state, &s);
    b->sensor_fault = (bad != 0 || !b->contact.valid) ? 1u : 0u;
    if (b->sensor_fault) {
        return; /* hold: the last pulses stay, the node is not stepped on a bad reading */
    }
    b->sensors = s;
    if (!b->node_started) {
        /* The node's time starts with its first step, as in a host run. */
        wn_node_init(&b->node, &b->node_cfg, b->ms);
        b->node_started = 1u;
    }
    wn_node_poll(&b->node, &b->port, &b->sensors);
    if (!b->servos_on && b->node.body_valid) {
        b->servos_on = 1u;
    }
    if (b->servos_on) {
        wn_calib_pulses(&b->cfg, b->node.out.joint_target, b->pulse_us);
        wn_leg_io_set_pulses(b->pulse_us);
    }
}

/* The agent's control period (10 ms by default, wn_config_t); 10 ms without a config. */
static wn_ms_t tick_ms(const wn_board_t *b)
{
    const wn_ms_t p = (b->cfg_status == WN_BOARD_CONFIG_OK) ? b->node_cfg.movement.control_period_ms : 0u;
    return (p > 0u) ? p : WN_BOARD_TICK_MS;
}

static wn_led_mode_t led_mode(const wn_board_t *b)
{
    if (b->cfg_status != WN_BOARD_CONFIG_OK) {
        return WN_LED_NO_CONFIG;
    }
    if (!b->can_ok || b->sensor_fault || (b->node_started && b->node.estop)) {
        return (b->servos_on || !b->can_ok) ? WN_LED_HOLD : WN_LED_WAITING;
    }
    return b->servos_on ? WN_LED_RUNNING : WN_LED_WAITING;
}

static void one_ms(wn_board_t *b)
{
    (void)wn_debounce_sample(&b->contact, wn_leg_io_switch_raw());
    wn_bxcan_poll(&b->can);
    if (!b->node_started) {
        /* Nothing listens yet: frames before the first step are not this node's business. */
        wn_can_frame_t f;
        while (b->port.receive(b->port.ctx, &f) == 1) {
        }
    }
    if (b->ms % tick_ms(b) == 0u) {
        control_tick(b);
        if (b->ms >= b->next_diag_ms) {
            b->next_diag_ms = b->ms + WN_BOARD_DIAG_PERIOD_MS;
            send_board_diag(b);
        }
        wn_bxcan_poll(&b->can); /* the tick's frames into free mailboxes now */
        wn_iwdg_kick();
    }
    wn_leg_io_led(wn_board_led(led_mode(b), b->cfg_status, b->ms));
}

int main(void)
{
    wn_board_t *b = &board;
    b->diag.reset_cause = (uint8_t)wn_reset_cause();
    b->clock_ok = (wn_clock_init() == 0) ? 1u : 0u;
    wn_systick_init(b->clock_ok ? 72000000u : 8000000u); /* PLL, or still the 8 MHz HSI */
    wn_leg_io_init();
    wn_iwdg_start();
    wn_debounce_init(&b->contact);
    b->diag.uid24 = wn_chip_uid24();
    b->next_diag_ms = WN_BOARD_DIAG_PERIOD_MS;

    b->cfg_status = (uint8_t)wn_board_config_check((const uint8_t *)(uintptr_t)WN_BOARD_CONFIG_ADDR,
                                                   WN_BOARD_CONFIG_PAGE_SIZE, &b->cfg);
    if (b->cfg_status == WN_BOARD_CONFIG_OK) {
        wn_config_default(&b->node_cfg, (wn_leg_id_t)b->cfg.leg);
        wn_node_init(&b->node, &b->node_cfg, 0u); /* for its acceptance list */
    }
    b->can.clock = &b->ms;
    wn_bxcan_port(&b->can, &b->port);
    /* Without the 72 MHz clock the bit timing is wrong: such a board stays off the bus. */
    if (b->clock_ok) {
        const unsigned n = (b->cfg_status == WN_BOARD_CONFIG_OK) ? b->node.accept_count : 0u;
        b->can_ok = (wn_bxcan_init(&b->can, b->node.accept, n, &b->ms) == 0) ? 1u : 0u;
    }
    for (;;) {
        if (wn_systick_elapsed()) {
            b->ms++;
            one_ms(b);
        }
    }
}
