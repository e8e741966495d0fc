/*
 * port/stm32f103/boot_stub.c - the stand-in for the CAN bootloader (next issue) in the
 * 8 KB boot region at 0x08000000.
 *
 * The Cortex-M3 starts from the vector table at 0x08000000 (flash aliased at 0, RM0008
 * 3.4 with BOOT0 = 0). This stub's reset handler does what the bootloader will do once it
 * decides to start the application: point VTOR at the application's vector table
 * (0x08002000), load the application's initial stack pointer into MSP and jump to its
 * reset handler. It uses no RAM, no .data and nothing of the application, so that the
 * application can be rebuilt and relinked without the stub changing behaviour.
 * The application reset handler sets VTOR again itself (startup.c), so it also runs when
 * a debugger starts it directly.
 */
#include <stdint.h>

extern uint32_t _estack[];
void wn_boot_reset(void) __attribute__((naked, noreturn, section(".boot.text")));
void wn_boot_fault(void) __attribute__((naked, noreturn, section(".boot.text")));

void wn_boot_reset(void)
{
    __asm__ volatile(
        "ldr r0, =0x08002000\n"   /* application vector table */
        "ldr r1, =0xE000ED08\n"   /* SCB_VTOR (PM0056 4.4.4) */
        "str r0, [r1]\n"
        "dsb\n"
        "ldr r1, [r0]\n"          /* initial SP of the application */
        "msr msp, r1\n"
        "ldr r0, [r0, #4]\n"      /* its reset vector (Thumb bit set) */
        "bx r0\n"
        ".ltorg\n");
}

/* A fault before the application runs: stop here (the watchdog is not running yet). */
void wn_boot_fault(void)
{
    __asm__ volatile("1: b 1b\n");
}

typedef void (*wn_boot_vector_t)(void);

/* The core's 16 system vectors; the stub enables no interrupt. */
__attribute__((section(".boot.vectors"), used)) static const wn_boot_vector_t wn_boot_vectors[16] = {
    [0] = (wn_boot_vector_t)(uintptr_t)_estack,
    [1] = wn_boot_reset,
    [2 ... 15] = wn_boot_fault,
};
