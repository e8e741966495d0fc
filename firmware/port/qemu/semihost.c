/*
 * port/qemu/semihost.c - SYS_WRITE0 and SYS_EXIT_EXTENDED through BKPT 0xAB.
 * See semihost.h for why newlib's rdimon is not used. No floating point, no heap.
 */
#include <stdint.h>
#include "semihost.h"

enum {
    SYS_WRITE0 = 0x04,
    SYS_EXIT = 0x18,
    SYS_EXIT_EXTENDED = 0x20,
    ADP_STOPPED_APPLICATION_EXIT = 0x20026
};

/* r0 = operation, r1 = parameter (pointer or value); the result comes back in r0. */
static uint32_t semihost_call(uint32_t op, const void *param)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = param;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void wn_semihost_write0(const char *s)
{
    (void)semihost_call(SYS_WRITE0, s);
}

void wn_semihost_exit(int code)
{
    /* The extended call carries the exit code; the plain one (fallback for hosts
     * without it) can only say "success" or "failure". */
    const uint32_t block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)code};
    (void)semihost_call(SYS_EXIT_EXTENDED, block);
    (void)semihost_call(SYS_EXIT, (const void *)(uintptr_t)(code == 0 ? ADP_STOPPED_APPLICATION_EXIT : 0));
    for (;;) {
    }
}
