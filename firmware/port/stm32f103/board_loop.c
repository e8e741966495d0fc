/*
 * port/stm32f103/board_loop.c - the leg board's main loop, register-free (board_loop.h).
 */
#include "board_loop.h"
#include "calib.h"

static uint8_t node_id(const wn_board_t *b)
{
    return (b->cfg_status == WN_BOARD_CONFIG_OK) ? WN_NODE_ID_OF_LEG(b->cfg.leg) : WN_NODE_ID_UNCONFIGURED;
}

void wn_board_start(wn_board_t *b, const uint8_t *page, uint32_t len, uint8_t reset_cause, uint32_t uid24,
                    const wn_board_io_t *io)
{
    static const uint16_t off[WN_JOINTS] = {WN_CALIB_PULSE_OFF, WN_CALIB_PULSE_OFF, WN_CALIB_PULSE_OFF};
    int j;
    b->ms = 0u;
    b->io = *io;
    b->can_ok = 0u;
    b->node_started = 0u;
    b->servos_on = 0u;
    b->sensor_fault = 0u;
    b->port.ctx = 0;
    for (j = 0; j < WN_JOINTS; ++j) {
        b->pulse_us[j] = WN_CALIB_PULSE_OFF;
        b->adc[j] = 0u;
        b->sensors.joint_angle[j] = 0;
    }
    b->sensors.ground_contact = 0u;
    wn_debounce_init(&b->contact);
    b->diag.config_status = 0u;
    b->diag.reset_cause = reset_cause;
    b->diag.sensor_fault = 0u;
    b->diag.servos_on = 0u;
    b->diag.can_rx_overruns = b->diag.can_tx_failures = 0u;
    b->diag.can_error_passive = b->diag.can_bus_off = 0u;
    b->diag.uid24 = uid24;
    b->next_diag_ms = WN_BOARD_DIAG_PERIOD_MS;
    b->io.set_pulses(b->io.ctx, off);

    b->cfg_status = (uint8_t)wn_board_config_check(page, len, &b->cfg);
    b->node.accept_count = 0u;
    if (b->cfg_status == WN_BOARD_CONFIG_OK) {
        wn_config_default(&b->node_cfg, (wn_leg_id_t)b->cfg.leg);
        wn_node_init(&b->node, &b->node_cfg, 0u); /* for its acceptance list; again at the first step */
    }
}

unsigned wn_board_accept(const wn_board_t *b, const uint32_t **ids)
{
    *ids = b->node.accept;
    return (b->cfg_status == WN_BOARD_CONFIG_OK) ? b->node.accept_count : 0u;
}

void wn_board_attach(wn_board_t *b, const wn_port_t *port, int can_ok)
{
    b->port = *port;
    b->can_ok = can_ok ? 1u : 0u;
}

static void send_board_diag(wn_board_t *b)
{
    wn_can_frame_t f;
    b->diag.config_status = b->cfg_status;
    b->diag.sensor_fault = b->sensor_fault;
    b->diag.servos_on = b->servos_on;
    b->io.bus_counters(b->io.ctx, &b->diag);
    if (wn_board_diag_due(&b->diag)) {
        wn_board_diag_frame(&b->diag, node_id(b), &f);
        (void)b->port.send(b->port.ctx, &f);
    }
}

static void control_tick(wn_board_t *b)
{
    wn_sensors_t s = b->sensors;
    b->io.bus_drop_unsent(b->io.ctx);
    if (b->cfg_status != WN_BOARD_CONFIG_OK) {
        return;
    }
    b->io.read_adc(b->io.ctx, b->adc);
    b->sensor_fault = (wn_calib_sensors(&b->cfg, b->adc, b->contact.state, &s) != 0 || !b->contact.valid) ? 1u : 0u;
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
        b->io.set_pulses(b->io.ctx, b->pulse_us);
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

void wn_board_ms(wn_board_t *b)
{
    b->ms++;
    (void)wn_debounce_sample(&b->contact, b->io.switch_raw(b->io.ctx));
    b->io.bus_poll(b->io.ctx);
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
        b->io.bus_poll(b->io.ctx); /* the tick's frames into free mailboxes now */
        b->io.kick_watchdog(b->io.ctx);
    }
    b->io.led(b->io.ctx, wn_board_led(led_mode(b), b->cfg_status, b->ms));
}
