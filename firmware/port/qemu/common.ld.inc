/* Sections shared by the QEMU images; the board scripts define FLASH and RAM first. */
ENTRY(wn_reset_handler)

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    _sidata = LOADADDR(.data);
    .data : {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH

    .bss (NOLOAD) : {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
    /* newlib's _sbrk needs `end`; only the float/heap canary links it. */
    end = _ebss;

    /* The stack grows down from the top of RAM; keep at least this much free. */
    _estack = ORIGIN(RAM) + LENGTH(RAM);
    ASSERT(_estack - _ebss >= 8K, "less than 8 KB of RAM left for the stack")
}
