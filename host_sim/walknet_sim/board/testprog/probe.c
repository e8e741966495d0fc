/*
 * probe.c - a small Cortex-M3 program for the board model's own tests (tests/board/):
 * clocks, SysTick, bxCAN and IWDG set up by raw register writes as RM0008 describes them,
 * then a loop that obeys commands the test writes into `probe` (RAM): send frames, hang,
 * drain the FIFOs or not. Not the leg firmware: that is firmware/port/stm32f103/.
 */
#include <stdint.h>
#define R(a) (*(volatile uint32_t *)(a))
#define RCC 0x40021000u
#define CAN 0x40006400u
#define STK 0xE000E010u
#define IWDG 0x40003000u

typedef struct {
    uint32_t magic;           /* 0x50524F42 once set up */
    uint32_t ms;              /* SysTick ms seen */
    uint32_t drain;           /* 1 = release FIFO mailboxes each ms */
    uint32_t hang;            /* 1 = stop reading SysTick (a stuck loop) */
    uint32_t nfilter;         /* 16-bit list-mode ids in filter[] */
    uint32_t filter[8];
    uint32_t send_count;      /* frames to load into mailboxes, from send_id[] */
    uint32_t send_id[6];
    uint32_t sent;            /* frames loaded so far */
    uint32_t rx_count;        /* frames taken from the FIFOs */
    uint32_t rx_id[32];
    uint32_t fovr;            /* FIFO overruns seen (FOVR bits) */
    uint32_t txok;            /* TXOK seen */
    uint32_t terr;            /* TERR seen */
    uint32_t boff_events;     /* BOFF 0 -> 1 seen */
    uint32_t last_esr;
    uint32_t boots;
} probe_t;

probe_t probe __attribute__((section(".noinit")));
extern uint32_t _estack;
void reset_handler(void);
__attribute__((section(".vectors"), used)) const void *vectors[2] = {&_estack, (void *)reset_handler};

static void can_init(void)
{
    uint32_t i;
    R(RCC + 0x1C) |= 1u << 25;                 /* CAN1EN */
    R(CAN + 0x00) = 0x41u;                     /* INRQ + ABOM, SLEEP cleared, TXFP = 0 */
    while (!(R(CAN + 0x04) & 1u)) {}
    R(CAN + 0x1C) = 0x00050008u;
    R(CAN + 0x200) |= 1u;                      /* FINIT */
    R(CAN + 0x21C) = 0;
    R(CAN + 0x204) = 0x3FFFu;                  /* list mode */
    R(CAN + 0x20C) = 0;                        /* 16-bit */
    R(CAN + 0x214) = 0;                        /* FIFO 0 */
    for (i = 0; i < probe.nfilter; i += 4) {
        uint32_t f[4], k;
        for (k = 0; k < 4; k++) {
            f[k] = (i + k < probe.nfilter) ? (probe.filter[i + k] << 5) : (probe.filter[i] << 5);
        }
        R(CAN + 0x240 + 8u * (i / 4u)) = f[0] | (f[1] << 16);
        R(CAN + 0x244 + 8u * (i / 4u)) = f[2] | (f[3] << 16);
        R(CAN + 0x21C) |= 1u << (i / 4u);
    }
    R(CAN + 0x200) &= ~1u;
    R(CAN + 0x00) &= ~1u;
    while (R(CAN + 0x04) & 1u) {}
}

void reset_handler(void)
{
    uint32_t was_boff = 0;
    R(RCC + 0x00) |= 1u << 16;
    while (!(R(RCC + 0x00) & (1u << 17))) {}
    R(0x40022000u) = 0x12u;
    R(RCC + 0x04) = (7u << 18) | (1u << 16) | (4u << 8);
    R(RCC + 0x00) |= 1u << 24;
    while (!(R(RCC + 0x00) & (1u << 25))) {}
    R(RCC + 0x04) |= 2u;
    while ((R(RCC + 0x04) & 0xCu) != 0x8u) {}
    R(STK + 4) = 71999u;
    R(STK + 8) = 0;
    R(STK) = 5u;
    if (probe.magic != 0x50524F42u) {
        probe.nfilter = 0;
    }
    probe.boots++;
    can_init();
    R(IWDG) = 0xCCCCu;
    R(IWDG) = 0x5555u;
    R(IWDG + 4) = 4u;
    R(IWDG + 8) = 31u;
    R(IWDG) = 0xAAAAu;
    probe.magic = 0x50524F42u;
    for (;;) {
        uint32_t f, tsr, esr;
        while (probe.hang) {}
        if (!(R(STK) & (1u << 16))) {
            continue;
        }
        probe.ms++;
        R(IWDG) = 0xAAAAu;
        for (f = 0; f < 2; f++) {
            uint32_t rfr = CAN + 0x0C + 4u * f;
            if (R(rfr) & (1u << 4)) {
                probe.fovr++;
                R(rfr) = 1u << 4;
            }
            while (probe.drain && (R(rfr) & 3u)) {
                uint32_t id = R(CAN + 0x1B0 + 16u * f) >> 21;
                if (probe.rx_count < 32u) {
                    probe.rx_id[probe.rx_count] = id;
                }
                probe.rx_count++;
                R(rfr) = 1u << 5;
            }
        }
        tsr = R(CAN + 0x08);
        for (f = 0; f < 3; f++) {
            if (tsr & (1u << (8u * f))) {
                if (tsr & (2u << (8u * f))) {
                    probe.txok++;
                }
                R(CAN + 0x08) = 1u << (8u * f);
            }
            if (tsr & (8u << (8u * f))) {
                probe.terr++;
            }
        }
        esr = R(CAN + 0x18);
        if ((esr & 4u) && !was_boff) {
            probe.boff_events++;
        }
        was_boff = esr & 4u;
        probe.last_esr = esr;
        while (probe.sent < probe.send_count && (R(CAN + 0x08) & (7u << 26))) {
            uint32_t mb = (R(CAN + 0x08) >> 24) & 3u;
            uint32_t base = CAN + 0x180 + 16u * mb;
            R(base + 4) = 8u;
            R(base + 8) = probe.sent;
            R(base + 12) = 0x55AA55AAu;
            R(base) = (probe.send_id[probe.sent % 6u] << 21) | 1u;
            probe.sent++;
        }
    }
}
