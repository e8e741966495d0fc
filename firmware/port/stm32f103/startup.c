/*
 * port/stm32f103/startup.c - the application's vector table (at 0x08002000, RM0008 10.1.2
 * Table 63: 16 system exceptions + 43 interrupts on medium-density devices) and its reset
 * handler: VTOR, .data copied from flash, .bss zeroed, main().
 *
 * The port uses no interrupt (everything is polled, docs/boards.md), so every vector but
 * reset goes to one fault handler. That handler turns the LED on and keeps reading
 * SYST_CSR without kicking the watchdog: the IWDG then resets the board within ~51 ms,
 * and a board that is emulated sees time pass (the emulator advances time on SYST_CSR
 * reads only) instead of spinning forever.
 */
#include <stdint.h>
#include "stm32f103.h"
#include "pins.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];
int main(void);

typedef void (*wn_vector_t)(void);

void wn_reset_handler(void) __attribute__((noreturn));
void wn_fault_handler(void) __attribute__((noreturn));

void wn_reset_handler(void)
{
    const uint32_t *src = _sidata;
    uint32_t *dst = _sdata;
    SCB_VTOR = FLASH_APP_ADDR;
    /* _sdata .. _edata and _sbss .. _ebss each bound one section (the linker script), as in
     * every crt0; to the C model they are separate objects. */
    /* cppcheck-suppress comparePointers */
    while (dst < _edata) {
        *dst++ = *src++;
    }
    /* cppcheck-suppress comparePointers */
    for (dst = _sbss; dst < _ebss; ++dst) {
        *dst = 0u;
    }
    (void)main();
    wn_fault_handler();
}

void wn_fault_handler(void)
{
    GPIO_BRR(GPIOC_BASE) = 1u << WN_PIN_LED; /* active low: on */
    for (;;) {
        (void)SYST_CSR;
    }
}

__attribute__((section(".vectors"), used)) static const wn_vector_t wn_vectors[16 + 43] = {
    [0] = (wn_vector_t)(uintptr_t)_estack,
    [1] = wn_reset_handler,
    [2 ... 58] = wn_fault_handler,
};
