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

typedef struct {
    uint32_t word[WN_MMIO_WORDS];
    uint8_t valid[WN_MMIO_WORDS];
    wn_mmio_read_fn fallback;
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
