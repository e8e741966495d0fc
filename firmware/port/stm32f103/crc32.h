/*
 * port/stm32f103/crc32.h - CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320,
 * initial value and final XOR 0xFFFFFFFF): the same number as Python's zlib.crc32, so
 * that tools/leg_config.py and the board agree on the config page (board_config.h).
 * The CAN bootloader of the next issue checks the application image with it too.
 * Portable C99, no registers: compiled for the host and unit-tested there.
 */
#ifndef WN_CRC32_H
#define WN_CRC32_H

#include <stdint.h>

/* Continue a CRC: crc = wn_crc32_update(0, a, n) then wn_crc32_update(crc, b, m) equals the
 * CRC of a followed by b (as zlib.crc32(b, zlib.crc32(a))). */
uint32_t wn_crc32_update(uint32_t crc, const uint8_t *data, uint32_t len);
/* CRC of one buffer: wn_crc32((const uint8_t *)"123456789", 9) == 0xCBF43926. */
uint32_t wn_crc32(const uint8_t *data, uint32_t len);

#endif /* WN_CRC32_H */
