/*
 * port/stm32f103/debounce.c - counter debouncer of the foot switch (debounce.h).
 */
#include "debounce.h"

void wn_debounce_init(wn_debounce_t *d)
{
    d->state = 0u;
    d->valid = 0u;
    d->candidate = 0u;
    d->count = 0u;
}

uint8_t wn_debounce_sample(wn_debounce_t *d, uint8_t raw)
{
    const uint8_t v = raw ? 1u : 0u;
    if (d->valid && v == d->state) {
        d->count = 0u; /* a bounce back to the stable state restarts the count */
        return d->state;
    }
    if (d->count == 0u || v != d->candidate) {
        d->candidate = v;
        d->count = 1u;
    } else if (d->count < WN_DEBOUNCE_SAMPLES) {
        d->count++;
    }
    if (d->count >= WN_DEBOUNCE_SAMPLES) {
        d->state = v;
        d->valid = 1u;
        d->count = 0u;
    }
    return d->state;
}
