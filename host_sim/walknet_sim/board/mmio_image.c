/*
 * The register image of one emulated peripheral page (host_sim/walknet_sim/board/stm32.py):
 * Unicorn's read callback for the bxCAN and GPIO pages, in C, so that the registers the
 * firmware polls every ms (bxCAN RF0R/RF1R/TSR/ESR, GPIO IDR) are read without a call into
 * Python. A word is served from the image while it is valid; the Python model fills it at
 * the first read (fallback) and drops the whole image whenever its state changes, so a
 * read returns what the model's read() returns. Built into build/host/libwnmmio.so
 * (mk/board_emu.mk); without it the board calls Python for every read.
 */
#include <stdint.h>

#define WN_MMIO_WORDS 256u /* a 1 KB page */

typedef uint64_t (*wn_mmio_read_fn)(void *uc, uint64_t offset, unsigned size, void *user_data);
typedef void (*wn_mmio_write_fn)(void *uc, uint64_t offset, unsigned size, uint64_t value, void *user_data);

typedef struct {
    uint32_t word[WN_MMIO_WORDS];
    uint8_t valid[WN_MMIO_WORDS];
    wn_mmio_read_fn fallback;
    wn_mmio_write_fn write_fallback;
} wn_mmio_image_t;

uint64_t wn_mmio_image_read(void *uc, uint64_t offset, unsigned size, void *user_data);

uint64_t wn_mmio_image_read(void *uc, uint64_t offset, unsigned size, void *user_data)
{
    wn_mmio_image_t *m = (wn_mmio_image_t *)user_data;
    unsigned i = (unsigned)(offset >> 2) & (WN_MMIO_WORDS - 1u);
    if (m->valid[i]) {
        uint32_t v = m->word[i] >> (8u * (unsigned)(offset & 3u));
        return size >= 4u ? v : (v & ((1u << (8u * size)) - 1u));
    }
    return m->fallback(uc, offset, size, user_data);
}

/*
 * A GPIO port's write (RM0008 9.2.5, 9.2.6): a word written to BSRR or BRR that leaves ODR
 * as it is (the LED is set every ms) changes nothing and is not passed on; every other
 * write goes to the Python model. ODR is the image's word 0x0C, which the board fills after
 * every write to the port.
 */
void wn_gpio_image_write(void *uc, uint64_t offset, unsigned size, uint64_t value, void *user_data);

void wn_gpio_image_write(void *uc, uint64_t offset, unsigned size, uint64_t value, void *user_data)
{
    wn_mmio_image_t *m = (wn_mmio_image_t *)user_data;
    if (size == 4u && (offset == 0x10u || offset == 0x14u) && m->valid[0x0Cu >> 2]) {
        uint32_t odr = m->word[0x0Cu >> 2];
        uint32_t v = (uint32_t)value;
        uint32_t next = offset == 0x10u ? (((odr & ~(v >> 16)) | (v & 0xFFFFu)) & 0xFFFFu) : (odr & ~v & 0xFFFFu);
        if (next == odr) {
            return;
        }
    }
    m->write_fallback(uc, offset, size, value, user_data);
}

/*
 * SysTick's control register (SYST_CSR, 0xE000E010) of the SCS page: a read with SysTick
 * enabled and no granted ms left ends the run (the board is idle until the next grant,
 * stm32.Board._systick_csr), every ms twice. That read is answered here; the one that
 * consumes a ms, and every other register of the page, go to the Python model (fallback).
 * csr and left are kept equal to the model's SYST_CSR and granted ms left by the board.
 */
typedef int (*wn_emu_stop_fn)(void *uc);

typedef struct {
    uint32_t csr;
    int32_t left;
    uint8_t idle;
    wn_mmio_read_fn fallback;
    wn_emu_stop_fn emu_stop;
} wn_systick_t;

uint64_t wn_systick_read(void *uc, uint64_t offset, unsigned size, void *user_data);

uint64_t wn_systick_read(void *uc, uint64_t offset, unsigned size, void *user_data)
{
    wn_systick_t *s = (wn_systick_t *)user_data;
    if ((offset & ~(uint64_t)3u) == 0x10u && (s->csr & 1u) && s->left <= 0) {
        uint32_t v = s->csr >> (8u * (unsigned)(offset & 3u));
        s->idle = 1u;
        (void)s->emu_stop(uc);
        return size >= 4u ? v : (v & ((1u << (8u * size)) - 1u));
    }
    return s->fallback(uc, offset, size, user_data);
}
