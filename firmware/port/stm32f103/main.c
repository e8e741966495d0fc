/*
 * port/stm32f103/main.c - boot and main loop of the leg board: the hardware half.
 *
 * Boot: reset cause, clocks (72 MHz), SysTick, leg I/O (servos off), watchdog, config page
 * check, bxCAN with the node's acceptance list as hardware filters. Then poll SysTick: every
 * millisecond (COUNTFLAG read as 1) is one wn_board_ms() of the portable loop (board_loop.h,
 * where the rules of the tick, the servos and the config page live), which reaches the
 * hardware only through the wn_board_io_t below and the bxCAN port.
 */
#include "board_loop.h"
#include "can_bxcan.h"
#include "clock.h"
#include "leg_io.h"

typedef struct {
    wn_board_t board; /* everything of the leg: node, agent, calibration, counters */
    wn_bxcan_t can;
} wn_board_hw_t;

static wn_board_hw_t hw;

static void io_read_adc(void *ctx, uint16_t counts[WN_JOINTS])
{
    (void)ctx;
    wn_leg_io_read_adc(counts);
}

static uint8_t io_switch_raw(void *ctx)
{
    (void)ctx;
    return wn_leg_io_switch_raw();
}

static void io_set_pulses(void *ctx, const uint16_t pulse_us[WN_JOINTS])
{
    (void)ctx;
    wn_leg_io_set_pulses(pulse_us);
}

static void io_led(void *ctx, int on)
{
    (void)ctx;
    wn_leg_io_led(on);
}

static void io_kick(void *ctx)
{
    (void)ctx;
    wn_iwdg_kick();
}

static void io_bus_poll(void *ctx)
{
    wn_bxcan_poll(&((wn_board_hw_t *)ctx)->can);
}

static void io_bus_drop_unsent(void *ctx)
{
    wn_bxcan_drop_unsent(&((wn_board_hw_t *)ctx)->can);
}

static void io_bus_counters(void *ctx, wn_board_diag_t *d)
{
    const wn_bxcan_t *c = &((wn_board_hw_t *)ctx)->can;
    d->can_rx_overruns = c->rx_overruns;
    d->can_tx_failures = c->tx_failures;
    d->can_error_passive = c->error_passive_events;
    d->can_bus_off = c->bus_off_events;
}

int main(void)
{
    wn_board_hw_t *h = &hw;
    const wn_board_io_t io = {h, io_read_adc, io_switch_raw, io_set_pulses, io_led, io_kick,
                              io_bus_poll, io_bus_drop_unsent, io_bus_counters};
    const uint8_t reset_cause = (uint8_t)wn_reset_cause();
    const int clock_ok = wn_clock_init() == 0;
    const uint32_t *ids;
    unsigned n;
    int can_ok = 0;
    wn_port_t port;

    wn_systick_init(clock_ok ? 72000000u : 8000000u); /* PLL, or still the 8 MHz HSI */
    wn_leg_io_init();
    wn_iwdg_start();
    wn_board_start(&h->board, (const uint8_t *)(uintptr_t)WN_BOARD_CONFIG_ADDR, WN_BOARD_CONFIG_PAGE_SIZE,
                   reset_cause, wn_chip_uid24(), &io);
    n = wn_board_accept(&h->board, &ids);
    h->can.clock = &h->board.ms;
    h->can.running = 0u;
    /* Without the 72 MHz clock the bit timing is wrong: such a board stays off the bus. */
    if (clock_ok) {
        can_ok = wn_bxcan_init(&h->can, ids, n, &h->board.ms) == 0;
    }
    wn_bxcan_port(&h->can, &port);
    wn_board_attach(&h->board, &port, can_ok);
    for (;;) {
        if (wn_systick_elapsed()) {
            wn_board_ms(&h->board);
        }
    }
}
