/*
 * port/stm32f103/stm32f103cb.ld - memory map of the leg board (docs/boards.md):
 *
 *   0x08000000  8 KB  BOOT    boot region: the boot stub (boot_stub.c) until the CAN
 *                             bootloader of the next issue replaces it
 *   0x08002000 119 KB APP     the application: its own vector table first
 *   0x0801FC00  1 KB  CONFIG  the config page (board_config.h), written by `make flash`
 *                             from config-<LEG>.bin, never by this image
 *   0x20000000 20 KB  RAM
 *
 * The ELF holds boot stub + application, so that it boots from the reset vector at
 * 0x08000000 (what `make flash` writes and the emulator loads).
 */
MEMORY
{
    BOOT (rx)   : ORIGIN = 0x08000000, LENGTH = 8K
    APP (rx)    : ORIGIN = 0x08002000, LENGTH = 119K
    CONFIG (r)  : ORIGIN = 0x0801FC00, LENGTH = 1K
    RAM (rwx)   : ORIGIN = 0x20000000, LENGTH = 20K
}

_estack = ORIGIN(RAM) + LENGTH(RAM);
wn_config_page = ORIGIN(CONFIG);
wn_app_base = ORIGIN(APP);
ENTRY(wn_boot_reset)

SECTIONS
{
    .boot : {
        KEEP(*(.boot.vectors))
        *(.boot.text*)
    } > BOOT

    .text : {
        wn_app_vectors_start = .;
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > APP

    .ARM.exidx : { *(.ARM.exidx*) } > APP
    _etext = .;

    /* One word always: an empty .data gets LMA = VMA (0x20000000), and objcopy -O binary
     * would then pad the .bin up to it (384 MB). */
    .data : AT(_etext) {
        _sdata = .;
        *(.data*)
        LONG(0x57414C4B)
        . = ALIGN(4);
        _edata = .;
    } > RAM
    _sidata = LOADADDR(.data);
    ASSERT(_sidata + SIZEOF(.data) <= ORIGIN(APP) + LENGTH(APP), "application does not fit before the config page")

    .bss (NOLOAD) : {
        _sbss = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM

    /* Stack: what is left above .bss; the check keeps at least 4 KB for it. */
    ASSERT(_estack - _ebss >= 4096, "less than 4 KB of RAM left for the stack")
    ASSERT(wn_app_vectors_start == ORIGIN(APP), "application vector table not at 0x08002000")
}
