"""Processor-in-the-loop: the leg board images (build/stm32f103/walknet-boot.hex +
walknet-leg-probe.hex + a config page, exactly what `make flash` writes) on an emulated
STM32F103CB (Unicorn Cortex-M3 and register models of RM0008), as the second firmware
backend of the simulator and the target of walknet-flash (rig.py).

    stm32.py        the chip: memory map, boot from the reset vector, time grants, resets
    periph.py       RCC, GPIO, ADC1, IWDG, SysTick/SCB models
    bxcan.py        bxCAN: mailboxes, FIFOs, filters, error states
    flash.py        the flash controller (FPEC): unlock, NOR programming, erase, stall, power cut
    canwire.py      the bit-timed wire between the cells: arbitration, delivery, faults
    mmio_image.c    the registers polled every ms answered in C (build/host/libwnmmio.so)
    config_page.py  the config page through cffi, the plant side of the calibration
    network.py      six boards + body node + sniffer with bus.LegNetwork's interface
    rig.py          six boards on the wire bridged to a python-can bus in real time (walknet-flash)
    probe.py        a register-level test program for the model's own tests
See docs/boards.md, "Emulated board".
"""
