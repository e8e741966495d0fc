/* mps2-an385 (Cortex-M3) under QEMU: 4 MB SSRAM1 at 0 as flash, 4 MB SSRAM2 at 0x20000000. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
INCLUDE common.ld.inc
