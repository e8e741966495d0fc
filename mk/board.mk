# mk/board.mk - the STM32F103CB leg board (issue 7, engineer "D1"). See docs/boards.md.
#
#   make board                      $(BUILD)/stm32f103/walknet-leg.{elf,bin,hex} (boot stub + application)
#   make leg-config [LEG=R2] [CAL=file.toml]   config page(s) $(BUILD)/stm32f103/config-<LEG>.{bin,hex}
#   make flash LEG=R2 [PROBE=interface/stlink.cfg]   image + config page through OpenOCD
#   make wiring-diagram             docs/img/wiring.png from the pin map (pins.h)
#
# The portable part of the port (config page check, calibration, debouncer, CRC32) is also
# compiled into the host library, so that the host can use the board's sensor quantisation
# and tests/firmware/test_board_*.c can test it with cmocka.

BOARD_SRC_DIR := firmware/port/stm32f103
BOARD_DIR     := $(BUILD)/stm32f103
BOARD_PORTABLE_SRC := $(addprefix $(BOARD_SRC_DIR)/,board_config.c calib.c crc32.c debounce.c)

HOST_EXTRA_SRC += $(BOARD_PORTABLE_SRC)
TEST_CFLAGS += -I$(BOARD_SRC_DIR)
$(patsubst %.c,$(BUILD)/host/extra/%.o,$(BOARD_PORTABLE_SRC)): $(wildcard $(BOARD_SRC_DIR)/*.h)
