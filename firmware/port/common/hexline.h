/*
 * port/common/hexline.h - integer-only text formatting for the runner's output lines
 * (no printf: newlib's pulls heap and soft-float code into the Arm images).
 */
#ifndef WALKNET_PORT_HEXLINE_H
#define WALKNET_PORT_HEXLINE_H

#include <stdint.h>

/* Append the low `digits` hex digits of v (lower case) at p; returns the new end. */
char *wn_hex(char *p, uint32_t v, unsigned digits);
/* Append the NUL-terminated string s at p (without the NUL); returns the new end. */
char *wn_str(char *p, const char *s);
/* FNV-1a 32-bit hash of the NUL-terminated string s, continuing from h. */
uint32_t wn_fnv1a(uint32_t h, const char *s);

#define WN_FNV1A_INIT 2166136261u

#endif
