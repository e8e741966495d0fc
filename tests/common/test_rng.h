/*
 * test_rng.h - the pseudo-random stream of the robustness tests: xorshift32, the same
 * numbers on every machine and compiler, so that a failure can be replayed.
 */
#ifndef WALKNET_TEST_RNG_H
#define WALKNET_TEST_RNG_H

#include <stdint.h>

typedef struct {
    uint32_t state; /* never 0 */
} test_rng_t;

static inline uint32_t test_rng_next(test_rng_t *r)
{
    uint32_t x = r->state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    r->state = x;
    return x;
}

#endif
