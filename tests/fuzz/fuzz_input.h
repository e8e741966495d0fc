/*
 * fuzz_input.h - reading a libFuzzer input as a stream of small integers, and the one way
 * the harnesses report a broken rule (abort, so libFuzzer records the input as a crash).
 * Past the end of the input every read returns 0, so that every input is a whole run.
 */
#ifndef WALKNET_FUZZ_INPUT_H
#define WALKNET_FUZZ_INPUT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

typedef struct {
    const uint8_t *p;
    size_t left;
} fuzz_in_t;

static inline int fuzz_more(const fuzz_in_t *in)
{
    return in->left > 0u;
}

static inline uint8_t fuzz_u8(fuzz_in_t *in)
{
    if (in->left == 0u) {
        return 0u;
    }
    in->left--;
    return *in->p++;
}

static inline uint16_t fuzz_u16(fuzz_in_t *in)
{
    const uint16_t lo = fuzz_u8(in);
    return (uint16_t)(lo | (uint16_t)(fuzz_u8(in) << 8));
}

static inline uint32_t fuzz_u32(fuzz_in_t *in)
{
    const uint32_t lo = fuzz_u16(in);
    return lo | ((uint32_t)fuzz_u16(in) << 16);
}

/* A violated rule: say which, then abort (libFuzzer saves the input as crash-<sha1>). */
#define FUZZ_CHECK(cond)                                                                   \
    do {                                                                                   \
        if (!(cond)) {                                                                     \
            fprintf(stderr, "%s:%d: rule broken: %s\n", __FILE__, __LINE__, #cond);       \
            abort();                                                                       \
        }                                                                                  \
    } while (0)

#endif
