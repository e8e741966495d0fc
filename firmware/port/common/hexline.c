/*
 * port/common/hexline.c - hex digits, string append and FNV-1a for the runner's lines.
 * Integers only; no library calls, so the same bytes come out of every build.
 */
#include "hexline.h"

char *wn_hex(char *p, uint32_t v, unsigned digits)
{
    static const char digit[16] = {'0', '1', '2', '3', '4', '5', '6', '7',
                                   '8', '9', 'a', 'b', 'c', 'd', 'e', 'f'};
    unsigned i;
    for (i = digits; i > 0u; --i) {
        p[i - 1u] = digit[v & 0xFu];
        v >>= 4;
    }
    return p + digits;
}

char *wn_str(char *p, const char *s)
{
    while (*s != '\0') {
        *p++ = *s++;
    }
    return p;
}

uint32_t wn_fnv1a(uint32_t h, const char *s)
{
    while (*s != '\0') {
        h ^= (uint8_t)*s++;
        h *= 16777619u;
    }
    return h;
}
