/*
 * test_board_bxcan.c - the leg board's bxCAN driver (port/stm32f103/can_bxcan.c) compiled for
 * the host against a register file in RAM: WN_REG(addr) points into regs[] instead of the
 * peripheral, and the few registers whose read depends on another (MSR.INAK follows
 * MCR.INRQ) are updated on access. The driver's C is included unchanged.
 *
 * Checked against RM0008 chapter 24 (not against the driver's own constants): the MCR/BTR the
 * init leaves, the filter banks decoded from the 16-bit list format back to exactly the
 * acceptance list, mailbox filling in identifier order, the register writes of a transmit, a
 * received frame, FIFO overrun, transmit-error, error-passive and bus-off counting.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

static volatile uint32_t *test_reg(uint32_t addr);
#define WN_REG(addr) (*test_reg((uint32_t)(addr)))
#include "can_bxcan.c"

#define NREGS 64
static struct {
    uint32_t addr;
    uint32_t value;
} regs[NREGS];
static unsigned nregs;

static volatile uint32_t *slot(uint32_t addr)
{
    unsigned i;
    for (i = 0; i < nregs; ++i) {
        if (regs[i].addr == addr) {
            return &regs[i].value;
        }
    }
    assert_true(nregs < NREGS);
    regs[nregs].addr = addr;
    regs[nregs].value = 0u;
    return &regs[nregs++].value;
}

/* CAN_TSR is rc_w1 (24.9.2): writing RQCPx clears RQCPx, TXOKx, ALSTx and TERRx and leaves
 * the rest. The register file keeps the hardware state in tsr and exposes it in the slot; a
 * slot that differs from what was exposed was written by the driver. */
static uint32_t tsr, tsr_exposed, tsr_last_write;

static void tsr_set(uint32_t v)
{
    tsr_last_write = 0xDEADu;
    tsr = tsr_exposed = v;
    *slot(CAN1_BASE + 0x008u) = v;
}

static volatile uint32_t *test_reg(uint32_t addr)
{
    if (addr == CAN1_BASE + 0x004u) { /* MSR: INAK = MCR.INRQ (the handshake, 24.4.1); SLAK 0 */
        *slot(addr) = (*slot(CAN1_BASE) & 1u) ? 1u : 0u;
    }
    if (addr == CAN1_BASE + 0x008u) {
        volatile uint32_t *p = slot(addr);
        if (*p != tsr_exposed) {
            unsigned m;
            tsr_last_write = *p;
            for (m = 0; m < 3u; ++m) {
                if (tsr_last_write & (1u << (8u * m))) {
                    tsr &= ~(0xFu << (8u * m));
                }
            }
        }
        *p = tsr_exposed = tsr;
    }
    return slot(addr);
}

/* Let the register file see the driver's last TSR write (it looks at the next access). */
static void tsr_sync(void)
{
    (void)test_reg(CAN1_BASE + 0x008u);
}

static uint32_t reg(uint32_t offset)
{
    return *slot(CAN1_BASE + offset);
}

static void set_reg(uint32_t offset, uint32_t v)
{
    *slot(CAN1_BASE + offset) = v;
}

static wn_bxcan_t can;
static wn_ms_t clock_ms;
static const uint32_t accept[14] = {0x001, 0x002, 0x003, 0x004, 0x005, 0x006, 0x007,
                                    0x017, 0x021, 0x022, 0x023, 0x024, 0x025, 0x026};

static void setup_can(unsigned n)
{
    memset(regs, 0, sizeof regs);
    nregs = 0;
    set_reg(0x000, 0x00010002u); /* MCR after reset: SLEEP, DBF (24.9.2) */
    tsr_set(7u << 26);           /* TSR: three empty mailboxes */
    assert_int_equal(wn_bxcan_init(&can, accept, n, &clock_ms), 0);
}

static wn_can_frame_t frame(uint32_t id, uint8_t dlc, uint8_t first)
{
    wn_can_frame_t f;
    unsigned i;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = dlc;
    for (i = 0; i < dlc; ++i) {
        f.data[i] = (uint8_t)(first + i);
    }
    return f;
}

static void test_init_registers(void **st)
{
    (void)st;
    setup_can(14);
    /* MCR: normal mode (INRQ 0), not asleep, TXFP 0, RFLM 0, NART 0, AWUM 0, ABOM 1 */
    assert_int_equal(reg(0x000), 1u << 6);
    assert_int_equal(reg(0x01C), 0x00050008u);     /* BTR of the issue: 500 kbit/s at 36 MHz */
    assert_int_equal(reg(0x014), 0u);              /* IER: no interrupt */
    assert_int_equal(reg(0x200) & 1u, 0u);         /* FMR.FINIT left */
    assert_int_equal(*slot(AFIO_BASE + 4u) & (3u << 13), 0u); /* CAN on PA11/PA12 */
    /* GPIOA_CRH (9.2.2): PA11 CAN_RX input with pull-up (CNF 10, MODE 00), PA12 CAN_TX
     * alternate function push-pull 50 MHz (CNF 10, MODE 11); BSRR sets ODR11 = pull-up */
    assert_int_equal((*slot(GPIOA_BASE + 4u) >> 12) & 0xFu, 0x8u);
    assert_int_equal((*slot(GPIOA_BASE + 4u) >> 16) & 0xFu, 0xBu);
    assert_int_equal(*slot(GPIOA_BASE + 0x10u), 1u << 11);
    assert_true(*slot(RCC_BASE + 0x1Cu) & (1u << 25)); /* RCC_APB1ENR.CAN1EN */
}

static void test_filters_are_the_acceptance_list(void **st)
{
    unsigned n, b, k, banks;
    (void)st;
    for (n = 1; n <= 14; ++n) {
        int fifo_of[0x800]; /* -1 = not accepted, else the FIFO the id goes to */
        unsigned pos = 0;
        setup_can(n);
        banks = ((n + 1u) / 2u + 3u) / 4u + (n / 2u + 3u) / 4u; /* two halves, 4 ids a bank */
        assert_int_equal(reg(0x204), (1u << banks) - 1u); /* FM1R: list mode */
        assert_int_equal(reg(0x20C), 0u);                 /* FS1R: 16-bit */
        assert_int_equal(reg(0x21C), (1u << banks) - 1u); /* FA1R: just those banks */
        assert_int_equal(reg(0x214) & ~((1u << banks) - 1u), 0u);
        for (k = 0; k < 0x800; ++k) {
            fifo_of[k] = -1;
        }
        for (b = 0; b < banks; ++b) {
            const uint32_t w[2] = {reg(0x240 + 8u * b), reg(0x244 + 8u * b)};
            const int fifo = (reg(0x214) >> b) & 1u ? 1 : 0; /* FFA1R */
            for (k = 0; k < 4; ++k) {
                const uint32_t h = (w[k / 2] >> (16u * (k % 2u))) & 0xFFFFu;
                assert_int_equal(h & 0x1Fu, 0u); /* RTR = 0, IDE = 0, EXID = 0: standard data frames */
                assert_true(fifo_of[h >> 5] == -1 || fifo_of[h >> 5] == fifo); /* one FIFO per id */
                fifo_of[h >> 5] = fifo;
            }
        }
        for (k = 0; k < 0x800; ++k) {
            int listed = 0;
            unsigned i;
            for (i = 0; i < n; ++i) {
                listed |= accept[i] == k;
            }
            assert_int_equal(fifo_of[k] >= 0, listed); /* exactly the list: nothing more, nothing less */
            if (listed) {
                /* ascending ids alternate FIFO 0, 1, 0, ...: a burst spreads over both */
                assert_int_equal(fifo_of[k], (int)(pos & 1u));
                pos++;
            }
        }
    }
    setup_can(0);
    assert_int_equal(reg(0x21C), 0u); /* no list: no bank, nothing received */
}

static void test_mailboxes_filled_lowest_id_first(void **st)
{
    const uint32_t ids[4] = {0x075, 0x025, 0x055, 0x005};
    unsigned i;
    wn_port_t port;
    (void)st;
    setup_can(14);
    wn_bxcan_port(&can, &port);
    for (i = 0; i < 4; ++i) {
        const wn_can_frame_t f = frame(ids[i], 8, (uint8_t)(16 * i));
        assert_int_equal(port.send(port.ctx, &f), 0);
    }
    wn_bxcan_poll(&can);
    /* TIR = STID << 21 | TXRQ, written last; TDTR = DLC; data little-endian */
    assert_int_equal(reg(0x180), 0x005u << 21 | 1u);
    assert_int_equal(reg(0x190), 0x025u << 21 | 1u);
    assert_int_equal(reg(0x1A0), 0x055u << 21 | 1u);
    assert_int_equal(reg(0x184), 8u);
    assert_int_equal(reg(0x188), 0x33323130u); /* frame 3 (0x005): bytes 48, 49, ... */
    assert_int_equal(reg(0x18C), 0x37363534u);
    assert_int_equal(can.tx_count, 1); /* 0x075 waits for a mailbox */
    tsr_set(0u); /* all three pending (the hardware clears TMEx on TXRQ) */
    wn_bxcan_poll(&can);
    assert_int_equal(can.tx_count, 1);
    tsr_set(1u << 27 | 1u << 9 | 1u << 8); /* mailbox 1 done: TME1, TXOK1, RQCP1 */
    wn_bxcan_poll(&can);
    tsr_sync();
    assert_int_equal(tsr_last_write, 1u << 8); /* its RQCP1 acknowledged */
    assert_int_equal(reg(0x190), 0x075u << 21 | 1u);
    assert_int_equal(can.tx_count, 0);
    assert_int_equal(can.tx_failures, 0);
}

static void test_queue_limits_and_drops_count(void **st)
{
    unsigned i;
    (void)st;
    setup_can(14);
    tsr_set(0u); /* no free mailbox: everything queues */
    for (i = 0; i < WN_BXCAN_TX_QUEUE; ++i) {
        const wn_can_frame_t f = frame(0x021, 8, 0);
        assert_int_equal(wn_bxcan_send(&can, &f), 0);
    }
    {
        const wn_can_frame_t f = frame(0x021, 8, 0);
        assert_int_equal(wn_bxcan_send(&can, &f), -1);
    }
    assert_int_equal(can.tx_failures, 1);
    wn_bxcan_drop_unsent(&can);
    assert_int_equal(can.tx_count, 0);
    assert_int_equal(can.tx_failures, 1u + WN_BXCAN_TX_QUEUE);
}

static void test_receive_standard_and_extended(void **st)
{
    wn_port_t port;
    wn_can_frame_t f;
    (void)st;
    setup_can(14);
    wn_bxcan_port(&can, &port);
    set_reg(0x00C, 1u);                /* RF0R: FMP0 = 1 */
    set_reg(0x1B0, 0x017u << 21);      /* RI0R: standard id 0x017, data frame */
    set_reg(0x1B4, 3u | 0x1234u << 16); /* RDT0R: DLC 3, a time stamp */
    set_reg(0x1B8, 0x00E80341u);
    set_reg(0x1BC, 0xFFFFFFFFu);
    wn_bxcan_poll(&can);
    assert_int_equal(reg(0x00C), 1u << 5); /* RFOM0 written: output mailbox released */
    assert_int_equal(port.receive(port.ctx, &f), 1);
    assert_int_equal(f.id, 0x017);
    assert_int_equal(f.dlc, 3);
    assert_int_equal(f.flags, 0);
    assert_int_equal(f.data[0], 0x41);
    assert_int_equal(f.data[1], 0x03);
    assert_int_equal(f.data[2], 0xE8);
    assert_int_equal(port.receive(port.ctx, &f), 0);
    /* FIFO 1, a 29-bit remote frame with a DLC above 8 */
    set_reg(0x010, 1u);
    set_reg(0x1C0, 0x12345678u << 3 | 1u << 2 | 1u << 1);
    set_reg(0x1C4, 15u);
    wn_bxcan_poll(&can);
    assert_int_equal(port.receive(port.ctx, &f), 1);
    assert_int_equal(f.id, 0x12345678u & 0x1FFFFFFFu);
    assert_int_equal(f.flags, WN_CAN_FLAG_EXTENDED | WN_CAN_FLAG_RTR);
    assert_int_equal(f.dlc, 8);
    clock_ms = 4242;
    assert_int_equal(port.now_ms(port.ctx), 4242);
}

static void test_overrun_error_passive_bus_off_counted(void **st)
{
    (void)st;
    setup_can(14);
    set_reg(0x00C, 1u << 4); /* FOVR0 */
    wn_bxcan_poll(&can);
    assert_int_equal(can.rx_overruns, 1);
    assert_int_equal(reg(0x00C), 1u << 4); /* written back to clear (rc_w1) */
    set_reg(0x00C, 0u);
    wn_bxcan_poll(&can);
    assert_int_equal(can.rx_overruns, 1);

    set_reg(0x018, 1u << 1); /* ESR.EPVF */
    wn_bxcan_poll(&can);
    wn_bxcan_poll(&can);
    assert_int_equal(can.error_passive_events, 1); /* an entry, not a duration */
    set_reg(0x018, 1u << 1 | 1u << 2); /* and bus-off */
    wn_bxcan_poll(&can);
    assert_int_equal(can.bus_off_events, 1);
    set_reg(0x018, 0u); /* ABOM recovered */
    wn_bxcan_poll(&can);
    set_reg(0x018, 1u << 2);
    wn_bxcan_poll(&can);
    assert_int_equal(can.bus_off_events, 2);
    assert_int_equal(can.error_passive_events, 1);

    set_reg(0x018, 0u);
    tsr_set(1u << 11 | 1u << 10); /* TERR1 and ALST1: mailbox 1 failed (and lost arbitration) */
    wn_bxcan_poll(&can);
    tsr_sync();
    assert_int_equal(can.tx_failures, 1);
    assert_int_equal(tsr_last_write, 1u << 8); /* RQCP1 written: clears TXOK/ALST/TERR of mailbox 1 */
    assert_int_equal(tsr, 0u);
    wn_bxcan_poll(&can);
    assert_int_equal(can.tx_failures, 1); /* counted once */
    tsr_set(1u << 2 | 1u << 26 | 1u << 27 | 1u << 28); /* ALST0 alone is arbitration, not a failure */
    wn_bxcan_poll(&can);
    assert_int_equal(can.tx_failures, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_registers),
        cmocka_unit_test(test_filters_are_the_acceptance_list),
        cmocka_unit_test(test_mailboxes_filled_lowest_id_first),
        cmocka_unit_test(test_queue_limits_and_drops_count),
        cmocka_unit_test(test_receive_standard_and_extended),
        cmocka_unit_test(test_overrun_error_passive_bus_off_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
