# mk/board.mk - the STM32F103CB leg board (issue 7, engineer "D1"; bootloader and sealed
# images: issue 8, engineer "B1"). See docs/boards.md and docs/flashing.md.
#
# The files (in $(BUILD)/stm32f103/; what `make flash` writes is what the emulator loads):
#   walknet-boot.elf/.bin/.hex   the CAN bootloader, 0x08000000, within the 8 KB boot region
#   walknet-leg.elf              the sealed application (header length + CRC32, state unconfirmed), with symbols
#   walknet-leg.bin/.hex         the application alone from 0x08002000, state unconfirmed:
#                                what walknet-flash sends over the bus
#   walknet-leg-probe.hex        the same with state = VALID: what `make flash` writes
#   config-<LEG>.bin/.hex        the leg's config page at 0x0801FC00 (make leg-config)
# `make flash LEG=R2` programs walknet-boot.hex + walknet-leg-probe.hex + config-R2.hex.
#
#   make board [WN_APP_VERSION=1.2.0] [WN_BOOT_VERSION=1.0.0]   the files above
#   make board-size                 flash and RAM of the bootloader and of the application
#   make leg-config [LEG=R2] [CAL=file.toml]   config page(s) $(BUILD)/stm32f103/config-<LEG>.{bin,hex}
#   make flash LEG=R2 [PROBE=interface/stlink.cfg]   bootloader + application + config page (OpenOCD)
#   make wiring-diagram             docs/img/wiring.png from the pin map (pins.h)
#
# The portable part of the port (config page check, calibration, debouncer, CRC32, main loop)
# is also compiled into the host library, so that the host can use the board's sensor
# quantisation and tests/firmware/test_board_*.c can test it with cmocka.

BOARD_SRC_DIR := firmware/port/stm32f103
BOARD_DIR     := $(BUILD)/stm32f103
BOARD_PORTABLE_SRC := $(addprefix $(BOARD_SRC_DIR)/,board_config.c board_diag.c board_loop.c calib.c crc32.c debounce.c)

# board_loop.c runs the application's UDS server (firmware/boot/uds_app.c and what it calls).
BOARD_HOST_UDS_SRC := $(addprefix firmware/boot/,uds_app.c uds_server.c isotp.c image.c)
HOST_EXTRA_SRC += $(BOARD_PORTABLE_SRC) $(BOARD_HOST_UDS_SRC)
HOST_CFLAGS += -Ifirmware/boot -I$(BOARD_SRC_DIR)
TEST_CFLAGS += -I$(BOARD_SRC_DIR) -Ifirmware/boot
$(patsubst %.c,$(BUILD)/host/extra/%.o,$(BOARD_PORTABLE_SRC) $(BOARD_HOST_UDS_SRC)): $(wildcard $(BOARD_SRC_DIR)/*.h firmware/boot/*.h)
$(BUILD)/tests/firmware/test_board_flash: $(BOARD_SRC_DIR)/flash_f1.c

# ---- versions: major.minor.patch, each 0..255 (image_header.h); HEARTBEAT FW_VERSION follows ----
WN_APP_VERSION  ?= 1.0.0
WN_BOOT_VERSION ?= 1.0.0
board_version_parts = $(if $(filter-out 3,$(words $(subst ., ,$(1)))),$(error $(2)=$(1): give major.minor.patch, e.g. 1.2.0),$(subst ., ,$(1)))
board_stamp_flags = -DWN_STAMP_MAGIC=$(1) -DWN_STAMP_MAJOR=$(word 1,$(2)) -DWN_STAMP_MINOR=$(word 2,$(2)) -DWN_STAMP_PATCH=$(word 3,$(2))
BOARD_APP_VERSION_PARTS  := $(call board_version_parts,$(WN_APP_VERSION),WN_APP_VERSION)
BOARD_BOOT_VERSION_PARTS := $(call board_version_parts,$(WN_BOOT_VERSION),WN_BOOT_VERSION)
# A changed version rebuilds what carries it (the stamp file changes only when it does).
BOARD_VERSION_STAMP := $(BOARD_DIR)/versions.txt
$(shell mkdir -p $(BOARD_DIR) && echo "app $(WN_APP_VERSION) boot $(WN_BOOT_VERSION)" | cmp -s - $(BOARD_VERSION_STAMP) \
        || echo "app $(WN_APP_VERSION) boot $(WN_BOOT_VERSION)" > $(BOARD_VERSION_STAMP))

# ---- flash_map.ld: the linker scripts' numbers, from flash_map.h (never typed twice) ----
$(BOARD_DIR)/flash_map.ld: firmware/boot/flash_map.h
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)sed -n 's/^[[:space:]]*\(WN_[A-Z0-9_]*\)[[:space:]]*=[[:space:]]*\(0x[0-9A-Fa-f]*\|[0-9][0-9]*\)[[:space:]]*,\{0,1\}[[:space:]]*\(\/\*.*\)\{0,1\}$$/\1 = \2;/p' $< > $@
	@grep -q '^WN_BOOT_REQUEST_ADDR = ' $@ && grep -q '^WN_IMAGE_HEADER_OFFSET = ' $@ || { echo "$@: flash_map.h not parsed"; rm -f $@; exit 1; }

BOARD_PREFIX ?= arm-none-eabi-
# The project's warnings, the core's float poison (WN_CORE_BUILD) for every file of the
# images (see mk/arm.mk for why string.h is pre-included), Cortex-M3 Thumb, size first.
BOARD_CFLAGS := $(WN_CFLAGS_COMMON) -I$(BOARD_SRC_DIR) -Ifirmware/boot -Ifirmware/node -mthumb -mcpu=cortex-m3 -Os -g \
                -ffunction-sections -fdata-sections -DWN_CORE_BUILD -include string.h
BOARD_LDFLAGS := -mthumb -mcpu=cortex-m3 -nostartfiles --specs=nano.specs -Wl,--gc-sections \
                 -Wl,--no-warn-rwx-segments -L $(BOARD_DIR)
BOARD_DEPS := $(wildcard firmware/include/walknet/*.h $(BOARD_SRC_DIR)/*.h firmware/node/*.h firmware/boot/*.h) \
              $(GEN_HEADERS) $(BUILD)/gen/walknet_dbc.h $(BOARD_VERSION_STAMP)
# The update protocol's portable core (firmware/boot: ISO-TP, UDS server, bootloader, the
# application's server); --gc-sections keeps in each image only what it calls.
BOARD_UDS_SRC := $(sort $(wildcard firmware/boot/*.c))

# ---- the application: $(BOARD_DIR)/walknet-leg.* ----
BOARD_HW_SRC := $(addprefix $(BOARD_SRC_DIR)/,startup.c clock.c can_bxcan.c flash_f1.c leg_io.c main.c image_stamp.c)
BOARD_SRC    := $(BOARD_HW_SRC) $(BOARD_PORTABLE_SRC) $(BOARD_UDS_SRC) $(CORE_SRC) $(sort $(wildcard firmware/node/*.c)) \
                $(BUILD)/gen/walknet_dbc.c
BOARD_OBJ    := $(patsubst %.c,$(BOARD_DIR)/obj/%.o,$(BOARD_SRC))
BOARD_LDS    := $(BOARD_SRC_DIR)/stm32f103cb.ld
BOARD_LINKED := $(BOARD_DIR)/obj/walknet-leg-linked.elf
BOARD_ELF    := $(BOARD_DIR)/walknet-leg.elf
BOARD_APP_FLAGS := $(call board_stamp_flags,WN_IMAGE_MAGIC_APP,$(BOARD_APP_VERSION_PARTS)) \
                   -DWN_FW_VERSION=$(shell printf '0x%02X%02Xu' $(word 1,$(BOARD_APP_VERSION_PARTS)) $(word 2,$(BOARD_APP_VERSION_PARTS)))

$(BOARD_DIR)/obj/%.o: %.c $(BOARD_DEPS) | $(call SETUP_STAMP,arm)
	@mkdir -p $(dir $@)
	$(call msg,ARMCC,$<)
	$(Q)$(BOARD_PREFIX)gcc $(BOARD_CFLAGS) $(BOARD_APP_FLAGS) -c $< -o $@

$(BOARD_LINKED): $(BOARD_OBJ) $(BOARD_LDS) $(BOARD_DIR)/flash_map.ld
	$(call msg,ARMLD,$@)
	$(Q)$(BOARD_PREFIX)gcc $(BOARD_LDFLAGS) -T $(BOARD_LDS) -Wl,-Map=$(BOARD_DIR)/walknet-leg.map -o $@ $(BOARD_OBJ)

# Sealed by tools/app_image.py: length + CRC32 into the header; .bin/.hex from 0x08002000
# (unconfirmed, for walknet-flash) and -probe.hex (VALID, for make flash).
$(BOARD_ELF): $(BOARD_LINKED) tools/app_image.py firmware/boot/image_header.h firmware/boot/flash_map.h $(VENV)/.stamp
	$(call msg,GEN,$@)
	$(Q)$(VPY) tools/app_image.py $< --kind app --out $(BOARD_DIR)/walknet-leg --objcopy $(BOARD_PREFIX)objcopy
$(BOARD_DIR)/walknet-leg.bin $(BOARD_DIR)/walknet-leg.hex $(BOARD_DIR)/walknet-leg-probe.hex: $(BOARD_ELF)
	@test -f $@

# ---- the bootloader: $(BOARD_DIR)/walknet-boot.* ----
BOARD_BL_HW_SRC := $(addprefix $(BOARD_SRC_DIR)/,boot_startup.c boot_main.c boot_libc.c clock.c can_bxcan.c flash_f1.c \
                 image_stamp.c board_config.c board_diag.c crc32.c)
# The bootloader's part of the core: everything but the application's server.
BOARD_BL_SRC    := $(BOARD_BL_HW_SRC) $(filter-out %/uds_app.c,$(BOARD_UDS_SRC))
BOARD_BL_OBJ    := $(patsubst %.c,$(BOARD_DIR)/boot-obj/%.o,$(BOARD_BL_SRC))
BOARD_BL_LDS    := $(BOARD_SRC_DIR)/stm32f103cb_boot.ld
BOARD_BL_LINKED := $(BOARD_DIR)/boot-obj/walknet-boot-linked.elf
BOARD_BL_ELF    := $(BOARD_DIR)/walknet-boot.elf
BOARD_BL_FLAGS  := $(call board_stamp_flags,WN_IMAGE_MAGIC_BOOT,$(BOARD_BOOT_VERSION_PARTS))

$(BOARD_DIR)/boot-obj/%.o: %.c $(BOARD_DEPS) | $(call SETUP_STAMP,arm)
	@mkdir -p $(dir $@)
	$(call msg,ARMCC,$<)
	$(Q)$(BOARD_PREFIX)gcc $(BOARD_CFLAGS) $(BOARD_BL_FLAGS) -c $< -o $@

$(BOARD_BL_LINKED): $(BOARD_BL_OBJ) $(BOARD_BL_LDS) $(BOARD_DIR)/flash_map.ld
	$(call msg,ARMLD,$@)
	$(Q)$(BOARD_PREFIX)gcc $(BOARD_LDFLAGS) -T $(BOARD_BL_LDS) -Wl,-Map=$(BOARD_DIR)/walknet-boot.map -o $@ $(BOARD_BL_OBJ)

$(BOARD_BL_ELF): $(BOARD_BL_LINKED) tools/app_image.py firmware/boot/image_header.h firmware/boot/flash_map.h $(VENV)/.stamp
	$(call msg,GEN,$@)
	$(Q)$(VPY) tools/app_image.py $< --kind boot --out $(BOARD_DIR)/walknet-boot --objcopy $(BOARD_PREFIX)objcopy
$(BOARD_DIR)/walknet-boot.bin $(BOARD_DIR)/walknet-boot.hex: $(BOARD_BL_ELF)
	@test -f $@

BOARD_FILES := $(BOARD_BL_ELF) $(BOARD_DIR)/walknet-boot.bin $(BOARD_DIR)/walknet-boot.hex \
               $(BOARD_ELF) $(BOARD_DIR)/walknet-leg.bin $(BOARD_DIR)/walknet-leg.hex $(BOARD_DIR)/walknet-leg-probe.hex
.PHONY: board
board: $(BOARD_FILES)

# ---- config pages: one per leg, from a calibration file ----
BOARD_LEGS := L1 L2 L3 R1 R2 R3
CAL   ?= $(BOARD_SRC_DIR)/calibration.toml
PROBE ?= interface/stlink.cfg
OPENOCD ?= openocd

.PHONY: leg-config flash board-nofloat wiring-diagram
leg-config: $(VENV)/.stamp
	$(VPY) tools/leg_config.py $(if $(LEG),--leg $(LEG),--all) --cal $(CAL) --out $(BOARD_DIR)

# Bootloader, application (the probe variant, state VALID: nothing confirms it after a probe
# write) and config page of one leg through OpenOCD: program + verify each, reset, exit.
# tools/flash_leg.sh turns "no probe answers" into one clear message (and exit 3).
flash: board $(call SETUP_STAMP,flash)
	@if [ -z "$(LEG)" ]; then echo "make flash: which leg? e.g. make flash LEG=R2 (one of $(BOARD_LEGS))"; exit 2; fi
	$(MAKE) --no-print-directory BUILD=$(BUILD) leg-config LEG=$(LEG) CAL=$(CAL)
	OPENOCD=$(OPENOCD) bash tools/flash_leg.sh $(PROBE) $(BOARD_DIR)/walknet-boot.hex $(BOARD_DIR)/walknet-leg-probe.hex \
	    $(BOARD_DIR)/config-$(LEG).hex

# Both images are held to the core's rule too: no float, no heap in the linked ELF.
board-nofloat: $(BOARD_ELF) $(BOARD_BL_ELF)
	NM=$(BOARD_PREFIX)nm bash tools/check_nofloat.sh $(BOARD_ELF)
	NM=$(BOARD_PREFIX)nm bash tools/check_nofloat.sh $(BOARD_BL_ELF)
TEST_EXTRA_TARGETS += board-nofloat
# tests/board/test_app_image.py checks the sealed image with the host build of the C bootloader.
test-py: boot-host

wiring-diagram: $(VENV)/.stamp
	$(VPY) tools/wiring_diagram.py --out docs/img/wiring.png

# Flash = everything loaded (vector table, image header, code and constants, .data's initial
# values); RAM = static
# .data + .bss of the RAM each image may use (up to WN_BOOT_REQUEST_ADDR; the stack takes the rest).
.PHONY: board-size
BOARD_SIZE_AWK = $$1==".vectors"{v=$$2} $$1==".image_header"{h=$$2} $$1==".text"{t=$$2} \
	  $$1==".ARM.exidx"{x=$$2} $$1==".data"{d=$$2} $$1==".bss"{s=$$2} \
	  END{printf "%-13s %-28s flash %6d bytes of %6d; RAM %5d bytes static (.data %d, .bss %d) of %d, %d left for the stack\n", \
	      name, file, v+h+t+x+d, region, d+s, d, s, ram, ram-d-s}
board_map_value = $$(( $$(sed -n 's/^$(1) = \(.*\);/\1/p' $(BOARD_DIR)/flash_map.ld) ))
board-size: $(BOARD_ELF) $(BOARD_BL_ELF) $(BOARD_DIR)/flash_map.ld
	@ram=$$(( $(call board_map_value,WN_BOOT_REQUEST_ADDR) - $(call board_map_value,WN_RAM_BASE) )); \
	 $(BOARD_PREFIX)size -A $(BOARD_BL_ELF) | awk -v name=bootloader -v file=walknet-boot.elf \
	     -v region=$(call board_map_value,WN_BOOT_SIZE) -v ram=$$ram '$(BOARD_SIZE_AWK)'; \
	 $(BOARD_PREFIX)size -A $(BOARD_ELF) | awk -v name=application -v file=walknet-leg.elf \
	     -v region=$(call board_map_value,WN_APP_SIZE) -v ram=$$ram '$(BOARD_SIZE_AWK)'
firmware: board
