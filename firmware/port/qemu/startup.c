/*
 * port/qemu/startup.c - vector table and reset handler for the Cortex-M0/M3 QEMU images
 * (mps2-an385: Cortex-M3; microbit: nRF51, Cortex-M0).
 *
 * The reset handler copies .data from flash, zeroes .bss and calls main(); main's
 * return value leaves QEMU as the exit code through semihosting. Every fault ends
 * the run with a distinct code (100 + exception number) instead of hanging, so a
 * crash on the Arm side shows up as a failed test. Symbols come from the linker
 * scripts (mps2_an385.ld, microbit.ld). No floating point, no heap.
 */
#include <stdint.h>
#include "semihost.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];
int main(void);

typedef void (*wn_vector_t)(void);

void wn_reset_handler(void) __attribute__((noreturn));
void wn_reset_handler(void)
{
    const uint32_t *src = _sidata;
    uint32_t *dst = _sdata;
    while (dst < _edata) {
        *dst++ = *src++;
    }
    for (dst = _sbss; dst < _ebss; ++dst) {
        *dst = 0u;
    }
    wn_semihost_exit(main());
}

static void fault_exit(void) __attribute__((noreturn));
static void fault_exit(void)
{
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    wn_semihost_exit(100 + (int)(ipsr & 0x1FFu));
}

/* 16 system exceptions and 32 interrupts cover both boards; all but reset end the run. */
__attribute__((section(".vectors"), used)) static const wn_vector_t vectors[16 + 32] = {
    [0] = (wn_vector_t)(uintptr_t)_estack,
    [1] = wn_reset_handler,
    [2 ... 47] = fault_exit,
};
