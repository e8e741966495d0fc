/*
 * port/stm32f103/crc32.c - CRC-32 IEEE (crc32.h), one nibble at a time.
 *
 * A 16-entry table (64 bytes of flash) instead of the usual 256 entries (1 KB): the config
 * page is 112 bytes and the bootloader checks the image once per boot, so speed does not
 * matter and 1 KB of a 128 KB part does.
 */
#include "crc32.h"

static const uint32_t crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
    0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
};

uint32_t wn_crc32_update(uint32_t crc, const uint8_t *data, uint32_t len)
{
    uint32_t i;
    crc = ~crc;
    for (i = 0u; i < len; ++i) {
        crc ^= data[i];
        crc = (crc >> 4) ^ crc_nibble[crc & 0x0Fu];
        crc = (crc >> 4) ^ crc_nibble[crc & 0x0Fu];
    }
    return ~crc;
}

uint32_t wn_crc32(const uint8_t *data, uint32_t len)
{
    return wn_crc32_update(0u, data, len);
}
