/*
 * test_board_loop.c - the leg board's main loop (port/stm32f103/board_loop.c) on the host,
 * with fake I/O and a fake bus: the same C that runs on the STM32F103, minus the registers.
 *
 * What is checked: servos get no pulses until the node has stepped on a valid reading and
 * accepted a BODY_COMMAND, then they follow the joint targets through the calibration; one
 * node step and one watchdog kick per 10 ms; frames before the first step are ignored; an
 * invalid reading holds the pulses, skips the step and is reported; an emergency stop holds the
 * joints; a board without a valid config page never steps or drives a servo and reports itself
 * from the id of no leg (0x060); the LED says which.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "board_loop.h"
#include "calib.h"
#include "crc32.h"
#include "walknet_dbc.h"

#define MAX_TX 4096
#define MAX_RX 64

typedef struct {
    uint16_t adc[WN_JOINTS];
    uint8_t contact;     /* raw switch */
    int bounce;          /* 1 = the switch toggles every sample */
    uint16_t pulses[WN_JOINTS];
    unsigned pulse_writes, nonzero_pulse_writes, kicks, led_on_ms;
    int led;
    wn_can_frame_t rx[MAX_RX];
    unsigned rx_head, rx_count;
    struct {
        wn_ms_t ms;
        wn_can_frame_t f;
    } tx[MAX_TX];
    unsigned tx_count;
    const wn_board_t *board;
    uint32_t bus_off_count;
} fake_t;

static fake_t fk;
static wn_board_t board;
static uint8_t page[WN_BOARD_CONFIG_PAGE_SIZE];

static void f_adc(void *ctx, uint16_t c[WN_JOINTS])
{
    (void)ctx;
    memcpy(c, fk.adc, sizeof fk.adc);
}
static uint8_t f_switch(void *ctx)
{
    (void)ctx;
    if (fk.bounce) {
        fk.contact ^= 1u;
    }
    return fk.contact;
}
static void f_pulses(void *ctx, const uint16_t us[WN_JOINTS])
{
    (void)ctx;
    memcpy(fk.pulses, us, sizeof fk.pulses);
    fk.pulse_writes++;
    if (us[0] || us[1] || us[2]) {
        fk.nonzero_pulse_writes++;
    }
}
static void f_led(void *ctx, int on)
{
    (void)ctx;
    fk.led = on;
    fk.led_on_ms += on ? 1u : 0u;
}
static void f_kick(void *ctx)
{
    (void)ctx;
    fk.kicks++;
}
static void f_nop(void *ctx)
{
    (void)ctx;
}
static void f_counters(void *ctx, wn_board_diag_t *d)
{
    (void)ctx;
    d->can_rx_overruns = d->can_tx_failures = d->can_error_passive = 0u;
    d->can_bus_off = fk.bus_off_count;
}
static int p_send(void *ctx, const wn_can_frame_t *f)
{
    (void)ctx;
    assert_true(fk.tx_count < MAX_TX);
    fk.tx[fk.tx_count].ms = fk.board->ms;
    fk.tx[fk.tx_count].f = *f;
    fk.tx_count++;
    return 0;
}
static int p_receive(void *ctx, wn_can_frame_t *f)
{
    (void)ctx;
    if (fk.rx_count == 0u) {
        return 0;
    }
    *f = fk.rx[fk.rx_head];
    fk.rx_head = (fk.rx_head + 1u) % MAX_RX;
    fk.rx_count--;
    return 1;
}
static wn_ms_t p_now(void *ctx)
{
    (void)ctx;
    return fk.board->ms;
}

static void push_rx(const wn_can_frame_t *f)
{
    assert_true(fk.rx_count < MAX_RX);
    fk.rx[(fk.rx_head + fk.rx_count) % MAX_RX] = *f;
    fk.rx_count++;
}

static void body_command(uint8_t counter, uint8_t walk)
{
    struct walknet_dbc_body_command_t m;
    wn_can_frame_t f;
    memset(&f, 0, sizeof f);
    (void)walknet_dbc_body_command_init(&m);
    m.walk = walk;
    m.counter = (uint8_t)(counter & 15u);
    m.speed = 1000; /* 0.1 m/s */
    f.id = WALKNET_DBC_BODY_COMMAND_FRAME_ID;
    f.dlc = WALKNET_DBC_BODY_COMMAND_LENGTH;
    (void)walknet_dbc_body_command_pack(f.data, &m, 8);
    push_rx(&f);
}

static void estop(void)
{
    struct walknet_dbc_emergency_stop_t m;
    wn_can_frame_t f;
    memset(&f, 0, sizeof f);
    (void)walknet_dbc_emergency_stop_init(&m);
    m.stop = 1;
    m.reason = 1;
    f.id = WALKNET_DBC_EMERGENCY_STOP_FRAME_ID;
    f.dlc = WALKNET_DBC_EMERGENCY_STOP_LENGTH;
    (void)walknet_dbc_emergency_stop_pack(f.data, &m, 8);
    push_rx(&f);
}

/* The default calibration of calibration.toml for leg R2 (right side: direction +1). */
static void make_page(uint8_t leg)
{
    wn_board_config_t c;
    wn_config_t cfg;
    int j;
    wn_config_default(&cfg, (wn_leg_id_t)leg);
    memset(&c, 0, sizeof c);
    c.magic = (uint32_t)WN_BOARD_CONFIG_MAGIC;
    c.version = WN_BOARD_CONFIG_VERSION;
    c.size = (uint16_t)sizeof c;
    c.leg = leg;
    c.node_id = (uint8_t)(leg + 1u);
    for (j = 0; j < WN_JOINTS; ++j) {
        wn_board_joint_cal_t *k = &c.joint[j];
        k->adc_centre_rad = cfg.geometry.q_rest[j];
        k->adc_rad_per_count = 308907; /* 270 degrees / 4095, Q28 */
        k->pulse_centre_rad = cfg.geometry.q_rest[j];
        k->pulse_us_per_rad = 41721855; /* 2000/pi, Q16 */
        k->adc_centre_counts = 2048;
        k->adc_min_counts = 32;
        k->adc_max_counts = 4063;
        k->pulse_centre_us = 1500;
        k->pulse_min_us = 500;
        k->pulse_max_us = 2500;
        k->direction = 1;
    }
    c.crc32 = wn_crc32((const uint8_t *)&c, (uint32_t)offsetof(wn_board_config_t, crc32));
    memset(page, 0xFF, sizeof page);
    memcpy(page, &c, sizeof c);
}

static void start(int configured)
{
    const wn_board_io_t io = {0, f_adc, f_switch, f_pulses, f_led, f_kick, f_nop, f_nop, f_counters};
    const wn_port_t port = {0, p_send, p_receive, p_now};
    memset(&fk, 0, sizeof fk);
    fk.board = &board;
    fk.adc[0] = fk.adc[1] = fk.adc[2] = 2048; /* rest posture */
    fk.contact = 1;
    if (configured) {
        make_page(WN_LEG_R2);
    } else {
        memset(page, 0xFF, sizeof page);
    }
    wn_board_start(&board, page, sizeof page, 0u, 0x123456u, &io);
    wn_board_attach(&board, &port, 1);
}

static void run_ms(unsigned n)
{
    unsigned i;
    for (i = 0; i < n; ++i) {
        wn_board_ms(&board);
    }
}

static unsigned count_tx(uint32_t id, wn_ms_t from, wn_ms_t to)
{
    unsigned i, n = 0;
    for (i = 0; i < fk.tx_count; ++i) {
        n += (fk.tx[i].f.id == id && fk.tx[i].ms >= from && fk.tx[i].ms <= to) ? 1u : 0u;
    }
    return n;
}

static void test_servos_off_until_body_command(void **st)
{
    const uint32_t leg_state = WN_CAN_ID(WN_CAN_FN_LEG_STATE, WN_NODE_ID_OF_LEG(WN_LEG_R2));
    const uint32_t *ids;
    unsigned i;
    (void)st;
    start(1);
    assert_int_equal(wn_board_accept(&board, &ids), WN_NODE_ACCEPT_MAX);
    run_ms(1000);
    /* the node steps and talks from the first tick on, but no servo gets a pulse */
    assert_int_equal(count_tx(leg_state, 0, 1000), 100);
    assert_int_equal(fk.nonzero_pulse_writes, 0);
    assert_int_equal(fk.pulses[0] | fk.pulses[1] | fk.pulses[2], 0);
    assert_int_equal(fk.kicks, 100);
    assert_int_equal(board.servos_on, 0);
    assert_in_range(fk.led_on_ms, 498, 502); /* 1 Hz blink, half on: waiting */
    /* the first BODY_COMMAND switches them on, at the tick that takes it */
    body_command(0, 1);
    run_ms(9);
    assert_int_equal(fk.nonzero_pulse_writes, 0);
    run_ms(1);
    assert_int_equal(board.servos_on, 1);
    assert_int_equal(fk.nonzero_pulse_writes, 1);
    for (i = 0; i < 30; ++i) {
        if (i % 2 == 0) {
            body_command((uint8_t)(i / 2 + 1), 1);
        }
        run_ms(10);
    }
    assert_int_equal(fk.nonzero_pulse_writes, 31); /* every tick from then on */
    for (i = 0; i < WN_JOINTS; ++i) {
        /* and they are the calibration of the node's joint targets */
        assert_int_equal(fk.pulses[i], wn_calib_rad_to_pulse_us(&board.cfg.joint[i], board.node.out.joint_target[i]));
        assert_in_range(fk.pulses[i], 500, 2500);
    }
    assert_int_equal(fk.led, 1); /* on: running */
    /* a healthy board sends no BOARD_DIAGNOSTICS */
    assert_int_equal(count_tx(WN_CAN_ID(WN_CAN_FN_BOARD_DIAGNOSTICS, 5u), 0, board.ms), 0);
}

static void test_frames_before_first_step_ignored(void **st)
{
    (void)st;
    start(1);
    fk.contact = 0;
    fk.bounce = 1; /* the switch never settles: no valid reading, no step */
    body_command(0, 1);
    run_ms(50);
    assert_int_equal(board.node_started, 0);
    assert_int_equal(fk.tx_count, 0);
    fk.bounce = 0;
    run_ms(10);
    assert_int_equal(board.node_started, 1);
    assert_int_equal(board.node.rx_ok, 0);  /* the early BODY_COMMAND was dropped, not applied */
    assert_int_equal(board.node.body_valid, 0);
    assert_int_equal(board.node.boot_ms, 60); /* the node's time starts at its first step */
}

static void test_invalid_reading_holds_and_reports(void **st)
{
    uint16_t held[WN_JOINTS];
    unsigned tx_before, writes_before, i;
    const uint32_t diag = WN_CAN_ID(WN_CAN_FN_BOARD_DIAGNOSTICS, 5u);
    (void)st;
    start(1);
    for (i = 0; i < 40; ++i) {
        if (i % 2 == 0) {
            body_command((uint8_t)i, 1);
        }
        run_ms(10);
    }
    assert_int_equal(board.servos_on, 1);
    memcpy(held, fk.pulses, sizeof held);
    tx_before = count_tx(WN_CAN_ID(WN_CAN_FN_LEG_STATE, 5u), 0, board.ms);
    writes_before = fk.pulse_writes;
    fk.adc[1] = 4095; /* beta's wiper lost */
    run_ms(700);
    assert_int_equal(board.sensor_fault, 1);
    assert_int_equal(fk.pulse_writes, writes_before); /* pulses held */
    assert_memory_equal(held, fk.pulses, sizeof held);
    assert_int_equal(count_tx(WN_CAN_ID(WN_CAN_FN_LEG_STATE, 5u), 0, board.ms), tx_before); /* no step */
    assert_int_equal(fk.kicks, board.ms / 10u); /* the watchdog still kicked */
    /* reported once a second, SENSOR_FAULT set, from this leg's id */
    assert_int_equal(count_tx(diag, 0, board.ms), 1);
    {
        struct walknet_dbc_board_diagnostics_r2_t m;
        unsigned k;
        for (k = 0; k < fk.tx_count && fk.tx[k].f.id != diag; ++k) {
        }
        assert_int_equal(walknet_dbc_board_diagnostics_r2_unpack(&m, fk.tx[k].f.data, 8), 0);
        assert_int_equal(m.sensor_fault, 1);
        assert_int_equal(m.servos_on, 1);
        assert_int_equal(m.config_status, 0);
    }
    /* back in range: the leg steps and drives again */
    fk.adc[1] = 2048;
    body_command(9, 1);
    run_ms(10);
    assert_int_equal(board.sensor_fault, 0);
    assert_int_equal(fk.pulse_writes, writes_before + 1u);
}

static void test_estop_holds_the_joints(void **st)
{
    uint16_t held[WN_JOINTS];
    unsigned i;
    (void)st;
    start(1);
    for (i = 0; i < 30; ++i) {
        if (i % 2 == 0) {
            body_command((uint8_t)i, 1);
        }
        run_ms(10);
    }
    estop();
    run_ms(10);
    assert_int_equal(board.node.estop, 1);
    memcpy(held, fk.pulses, sizeof held);
    for (i = 0; i < 20; ++i) {
        if (i % 2 == 0) {
            body_command((uint8_t)(i + 1), 1);
        }
        run_ms(10);
        assert_memory_equal(held, fk.pulses, sizeof held); /* the joints hold where they were */
    }
    /* held at the measured angles (2048 counts = the rest posture = the pulse centres) */
    for (i = 0; i < WN_JOINTS; ++i) {
        assert_int_equal(fk.pulses[i], 1500);
    }
    assert_int_equal(board.servos_on, 1);
    run_ms(200);
    assert_true(fk.led_on_ms > 0);
    {
        /* 5 Hz: on 100 ms, off 100 ms */
        unsigned on = 0;
        for (i = 0; i < 200; ++i) {
            run_ms(1);
            on += (unsigned)fk.led;
        }
        assert_int_equal(on, 100);
    }
}

static void test_unconfigured_board_never_guesses(void **st)
{
    const uint32_t *ids;
    unsigned i, flashes = 0;
    int last = 0;
    struct walknet_dbc_board_diagnostics_unconfigured_t m;
    (void)st;
    start(0);
    assert_int_equal(board.cfg_status, WN_BOARD_CONFIG_MISSING);
    assert_int_equal(wn_board_accept(&board, &ids), 0); /* the filters let nothing in */
    body_command(0, 1);
    for (i = 1; i < 2000; ++i) { /* ms 1 .. 1999: one period of the pattern */
        run_ms(1);
        flashes += (fk.led && !last) ? 1u : 0u;
        last = fk.led;
    }
    assert_int_equal(flashes, 1); /* one flash per 2 s: status 1, missing */
    run_ms(1);
    assert_int_equal(fk.nonzero_pulse_writes, 0);
    assert_int_equal(fk.kicks, 200);
    /* the only frames: BOARD_DIAGNOSTICS_UNCONFIGURED at 1 s and 2 s */
    assert_int_equal(fk.tx_count, 2);
    assert_int_equal(fk.tx[0].f.id, 0x060u);
    assert_int_equal(fk.tx[0].ms, 1000);
    assert_int_equal(fk.tx[1].ms, 2000);
    assert_int_equal(walknet_dbc_board_diagnostics_unconfigured_unpack(&m, fk.tx[0].f.data, 8), 0);
    assert_int_equal(m.config_status, WN_BOARD_CONFIG_MISSING);
    assert_int_equal(m.uid, 0x123456);
    /* a corrupt page: the same, with its own status */
    start(1);
    page[30] ^= 1u;
    {
        const wn_board_io_t io = board.io;
        wn_board_start(&board, page, sizeof page, 0u, 0u, &io);
    }
    assert_int_equal(board.cfg_status, WN_BOARD_CONFIG_BAD_CRC);
    run_ms(1000);
    assert_int_equal(fk.tx_count, 1);
    assert_int_equal(fk.tx[0].f.id, 0x060u);
}

static void first_board_diag(struct walknet_dbc_board_diagnostics_r2_t *m)
{
    unsigned k;
    const uint32_t diag = WN_CAN_ID(WN_CAN_FN_BOARD_DIAGNOSTICS, 5u);
    for (k = 0; k < fk.tx_count && fk.tx[k].f.id != diag; ++k) {
    }
    assert_true(k < fk.tx_count);
    assert_int_equal(walknet_dbc_board_diagnostics_r2_unpack(m, fk.tx[k].f.data, 8), 0);
}

static void test_watchdog_reset_and_bus_off_are_reported(void **st)
{
    const wn_board_io_t io = {0, f_adc, f_switch, f_pulses, f_led, f_kick, f_nop, f_nop, f_counters};
    const wn_port_t port = {0, p_send, p_receive, p_now};
    struct walknet_dbc_board_diagnostics_r2_t m;
    (void)st;
    start(1);
    wn_board_start(&board, page, sizeof page, 2u /* watchdog */, 0u, &io);
    wn_board_attach(&board, &port, 1);
    run_ms(2000);
    assert_int_equal(count_tx(WN_CAN_ID(WN_CAN_FN_BOARD_DIAGNOSTICS, 5u), 0, 2000), 2);
    first_board_diag(&m);
    assert_int_equal(m.reset_cause, 2);
    assert_int_equal(m.can_bus_off, 0);
    /* after a power-on reset only a bus event makes it talk */
    start(1);
    run_ms(1000);
    assert_int_equal(count_tx(WN_CAN_ID(WN_CAN_FN_BOARD_DIAGNOSTICS, 5u), 0, 1000), 0);
    fk.bus_off_count = 3;
    run_ms(1000);
    assert_int_equal(count_tx(WN_CAN_ID(WN_CAN_FN_BOARD_DIAGNOSTICS, 5u), 0, 2000), 1);
    first_board_diag(&m);
    assert_int_equal(m.reset_cause, 0);
    assert_int_equal(m.can_bus_off, 3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_servos_off_until_body_command),
        cmocka_unit_test(test_frames_before_first_step_ignored),
        cmocka_unit_test(test_invalid_reading_holds_and_reports),
        cmocka_unit_test(test_estop_holds_the_joints),
        cmocka_unit_test(test_unconfigured_board_never_guesses),
        cmocka_unit_test(test_watchdog_reset_and_bus_off_are_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
