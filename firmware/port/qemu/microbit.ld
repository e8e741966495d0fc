/* BBC micro:bit (nRF51822, Cortex-M0) under QEMU: 256 KB flash at 0, 16 KB RAM at 0x20000000. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}
INCLUDE common.ld.inc
