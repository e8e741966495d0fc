/*
 * port/stm32f103/debounce.h - the foot-contact switch debouncer (the ground contact GC of
 * Fig 4 as a real switch reports it).
 *
 * The switch is sampled once per millisecond; the debounced state changes only after
 * WN_DEBOUNCE_SAMPLES equal raw samples in a row that differ from it (5 ms: a
 * microswitch bounces for 1..3 ms, a control tick is 10 ms, so a clean edge is seen in the
 * same tick). Until the first WN_DEBOUNCE_SAMPLES equal samples the state is not valid,
 * and the board does not step the node. Portable C99 (tests/firmware/test_board_debounce.c).
 */
#ifndef WN_DEBOUNCE_H
#define WN_DEBOUNCE_H

#include <stdint.h>

#define WN_DEBOUNCE_SAMPLES 5u

typedef struct {
    uint8_t state;     /* debounced: 1 = contact */
    uint8_t valid;     /* 1 once the first WN_DEBOUNCE_SAMPLES equal samples were seen */
    uint8_t candidate; /* the raw value being counted */
    uint8_t count;     /* equal samples of candidate in a row */
} wn_debounce_t;

void wn_debounce_init(wn_debounce_t *d);
/* One raw sample (non-zero = contact); returns the debounced state. */
uint8_t wn_debounce_sample(wn_debounce_t *d, uint8_t raw);

#endif /* WN_DEBOUNCE_H */
