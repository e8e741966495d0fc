# mk/arm.mk - Cortex-M0/M3 cross builds, QEMU bit-exactness, no-float check, firmware bench.
# Owner: arm. See docs/firmware.md section 9.
#
#   make firmware    every Arm image under $(BUILD)/arm/
#   make size        flash and RAM of the agent in the Cortex-M images
#   make test-arm    no-float/no-heap check of the linked images + QEMU output == host output
#   make bench-firmware (and bench)  $(BUILD)/bench/firmware.json
#   ARM_STUB=1       use tests/qemu/stub_agent.c instead of firmware/core (tests the machinery)

ARM_PREFIX  ?= arm-none-eabi-
ARM_CC      := $(ARM_PREFIX)gcc
ARM_AR      := $(ARM_PREFIX)ar
ARM_NM      := $(ARM_PREFIX)nm
ARM_SIZE    := $(ARM_PREFIX)size
QEMU_ARM    ?= qemu-system-arm
ARM_STUB    ?= 0
RUNNER_TICKS ?= 400

ARM_DIR     := $(BUILD)/arm
ARM_CPUS    := cm0 cm3
ARM_MCPU_cm0 := cortex-m0
ARM_MCPU_cm3 := cortex-m3
ARM_BOARD_cm0 := microbit
ARM_BOARD_cm3 := mps2-an385
ARM_LDS_cm0 := firmware/port/qemu/microbit.ld
ARM_LDS_cm3 := firmware/port/qemu/mps2_an385.ld

# The agent: all of firmware/core (plus ARM_EXTRA_SRC that other fragments may append),
# or the stand-in when ARM_STUB=1.
ARM_EXTRA_SRC ?=
ARM_AGENT_SRC := $(if $(filter 1,$(ARM_STUB)),tests/qemu/stub_agent.c,$(CORE_SRC) $(ARM_EXTRA_SRC))
# The CAN face of a leg (node layer + codec generated from the DBC by mk/can.mk), when it
# exists: linked whole with the core into a node-library image for the no-float check.
ARM_NODE_SRC  := $(if $(filter 1,$(ARM_STUB)),,$(sort $(wildcard firmware/node/*.c)))
ARM_CODEC_C   := $(BUILD)/gen/walknet_dbc.c
ARM_CODEC_H   := $(BUILD)/gen/walknet_dbc.h
ARM_PORT_SRC  := firmware/port/qemu/startup.c firmware/port/qemu/semihost.c
ARM_RUNNER_SRC := firmware/port/qemu/main_runner.c firmware/port/common/runner.c \
                  firmware/port/common/hexline.c

# Project warnings, plus the Arm-specific flags of issue 2; the core keeps its float poison.
ARM_CFLAGS_BASE := $(WN_CFLAGS_COMMON) -Ifirmware/port/common -Ifirmware/port/qemu -mthumb -Os -g \
                   -ffunction-sections -fdata-sections -DWN_RUNNER_TICKS=$(RUNNER_TICKS)
# newlib's <string.h> spells `long double` in macros; fixed.h poisons `double` for the
# core, so a core file that includes <string.h> after a walknet header fails on Arm only.
# Pre-including it (macros defined before the poison are allowed) keeps the poison strict
# for everything else: <stdlib.h>, <math.h> & co. still fail, as they should.
ARM_CORE_CFLAGS := -DWN_CORE_BUILD -include string.h
ARM_EXTRA_CFLAGS ?=
ARM_LDFLAGS := -nostartfiles --specs=nano.specs -Lfirmware/port/qemu -Wl,--no-warn-rwx-segments
ARM_HDRS := $(wildcard firmware/include/walknet/*.h firmware/port/common/*.h firmware/port/qemu/*.h) \
            $(GEN_HEADERS)

# Record ARM_STUB/RUNNER_TICKS/ARM_EXTRA_CFLAGS so that changing any of them rebuilds.
ARM_CONF := $(ARM_DIR)/conf-$(shell printf '%s' '$(ARM_STUB) $(RUNNER_TICKS) $(ARM_EXTRA_CFLAGS)' | md5sum | cut -c1-12).stamp
$(ARM_CONF):
	@mkdir -p $(dir $@) && rm -f $(ARM_DIR)/conf-*.stamp && touch $@

define ARM_CPU_RULES
$(ARM_DIR)/$(1)/obj/%.o: %.c $(ARM_HDRS) $(ARM_CONF) | $(call SETUP_STAMP,arm)
	@mkdir -p $$(dir $$@)
	$(call msg,ARMCC,$$<)
	$(Q)$(ARM_CC) $(ARM_CFLAGS_BASE) -mcpu=$(ARM_MCPU_$(1)) $(ARM_CORE_CFLAGS) $(ARM_EXTRA_CFLAGS) -c $$< -o $$@

# Negative control for the no-float check: deliberately uses float (no WN_CORE_BUILD).
$(ARM_DIR)/$(1)/obj/canary/%.o: tests/qemu/%.c $(ARM_HDRS) | $(call SETUP_STAMP,arm)
	@mkdir -p $$(dir $$@)
	$(call msg,ARMCC,$$<)
	$(Q)$(ARM_CC) $(ARM_CFLAGS_BASE) -mcpu=$(ARM_MCPU_$(1)) -c $$< -o $$@

$(ARM_DIR)/$(1)/libwalknet.a: $(patsubst %.c,$(ARM_DIR)/$(1)/obj/%.o,$(ARM_AGENT_SRC))
	$(call msg,AR,$$@)
	$(Q)rm -f $$@ && $(ARM_AR) rcs $$@ $$^

# The runner image: only what the runner reaches (gc-sections), as on a real leg MCU.
$(ARM_DIR)/$(1)/walknet-runner.elf: $(patsubst %.c,$(ARM_DIR)/$(1)/obj/%.o,$(ARM_PORT_SRC) $(ARM_RUNNER_SRC)) \
		$(ARM_DIR)/$(1)/libwalknet.a $(ARM_LDS_$(1)) firmware/port/qemu/common.ld.inc
	$(call msg,ARMLD,$$@)
	$(Q)$(ARM_CC) -mthumb -mcpu=$(ARM_MCPU_$(1)) $(ARM_LDFLAGS) -T $(ARM_LDS_$(1)) -Wl,--gc-sections \
		-Wl,-Map=$$(@:.elf=.map) -o $$@ $$(filter %.o,$$^) $(ARM_DIR)/$(1)/libwalknet.a
	$(Q)$(ARM_SIZE) $$@ $(QOUT)

# The agent library image: every object of the core kept whole (no gc) for the check.
$(ARM_DIR)/$(1)/walknet-lib.elf: $(patsubst %.c,$(ARM_DIR)/$(1)/obj/%.o,$(ARM_PORT_SRC) firmware/port/qemu/main_lib.c) \
		$(ARM_DIR)/$(1)/libwalknet.a $(ARM_LDS_$(1)) firmware/port/qemu/common.ld.inc
	$(call msg,ARMLD,$$@)
	$(Q)$(ARM_CC) -mthumb -mcpu=$(ARM_MCPU_$(1)) $(ARM_LDFLAGS) -T $(ARM_LDS_$(1)) \
		-Wl,-Map=$$(@:.elf=.map) -o $$@ $$(filter %.o,$$^) \
		-Wl,--whole-archive $(ARM_DIR)/$(1)/libwalknet.a -Wl,--no-whole-archive
	$(Q)$(ARM_SIZE) $$@ $(QOUT)

ifneq ($(ARM_NODE_SRC),)
$(patsubst %.c,$(ARM_DIR)/$(1)/obj/%.o,$(ARM_NODE_SRC) $(ARM_CODEC_C)): $(ARM_CODEC_H)
$(ARM_DIR)/$(1)/libwalknet-node.a: $(patsubst %.c,$(ARM_DIR)/$(1)/obj/%.o,$(ARM_AGENT_SRC) $(ARM_NODE_SRC) $(ARM_CODEC_C))
	$(call msg,AR,$$@)
	$(Q)rm -f $$@ && $(ARM_AR) rcs $$@ $$^
$(ARM_DIR)/$(1)/walknet-node-lib.elf: $(patsubst %.c,$(ARM_DIR)/$(1)/obj/%.o,$(ARM_PORT_SRC) firmware/port/qemu/main_lib.c) \
		$(ARM_DIR)/$(1)/libwalknet-node.a $(ARM_LDS_$(1)) firmware/port/qemu/common.ld.inc
	$(call msg,ARMLD,$$@)
	$(Q)$(ARM_CC) -mthumb -mcpu=$(ARM_MCPU_$(1)) $(ARM_LDFLAGS) -T $(ARM_LDS_$(1)) \
		-Wl,-Map=$$(@:.elf=.map) -o $$@ $$(filter %.o,$$^) \
		-Wl,--whole-archive $(ARM_DIR)/$(1)/libwalknet-node.a -Wl,--no-whole-archive
	$(Q)$(ARM_SIZE) $$@ $(QOUT)
endif
# The canary deliberately links float and heap code (the check must reject it); it is named
# .canary, not .elf, so that nothing that scans build/ for firmware images mistakes it for one.

$(ARM_DIR)/$(1)/nofloat-canary.canary: $(patsubst %.c,$(ARM_DIR)/$(1)/obj/%.o,$(ARM_PORT_SRC)) \
		$(ARM_DIR)/$(1)/obj/canary/float_canary.o $(ARM_LDS_$(1))
	$(call msg,ARMLD,$$@)
	$(Q)$(ARM_CC) -mthumb -mcpu=$(ARM_MCPU_$(1)) $(ARM_LDFLAGS) -T $(ARM_LDS_$(1)) -Wl,--gc-sections \
		--specs=nosys.specs -o $$@ $$(filter %.o,$$^)

# Output of the fixed input sequence under QEMU: the semihosting console goes to a file
# (a chardev), QEMU's own messages stay on stderr; a fault or timeout fails the rule.
$(ARM_DIR)/$(1)/runner.txt: $(ARM_DIR)/$(1)/walknet-runner.elf | $(call SETUP_STAMP,qemu)
	$(call msg,QEMU,$$@)
	$(Q)rm -f $$@.tmp
	$(Q)timeout 600 $(QEMU_ARM) -M $(ARM_BOARD_$(1)) -display none -monitor none -serial none \
		-chardev file,id=semi,path=$$@.tmp -semihosting-config enable=on,target=native,chardev=semi \
		-kernel $$< || { rc=$$$$?; echo "QEMU $(1) run failed (exit $$$$rc)"; tail -3 $$@.tmp; exit 1; }
	$(Q)mv $$@.tmp $$@
endef
$(foreach c,$(ARM_CPUS),$(eval $(call ARM_CPU_RULES,$(c))))

# The host build of the same runner: core compiled with the host flags (libwalknet.a).
ARM_HOST_LIB := $(if $(filter 1,$(ARM_STUB)),$(ARM_DIR)/host/stub_agent.o,$(BUILD)/host/libwalknet.a)
$(ARM_DIR)/host/stub_agent.o: tests/qemu/stub_agent.c $(ARM_HDRS)
	@mkdir -p $(dir $@)
	$(call msg,CC,$<)
	$(Q)$(CC) $(HOST_CFLAGS) -c $< -o $@
$(ARM_DIR)/host/%.o: firmware/port/common/%.c $(ARM_HDRS) $(ARM_CONF)
	@mkdir -p $(dir $@)
	$(call msg,CC,$<)
	$(Q)$(CC) $(HOST_CFLAGS) -Ifirmware/port/common -DWN_RUNNER_TICKS=$(RUNNER_TICKS) -c $< -o $@
# run_host.c is host code (stdio, clock): compiled without the float poison.
$(ARM_DIR)/host/run_host.o: firmware/port/common/run_host.c $(ARM_HDRS) $(ARM_CONF)
	@mkdir -p $(dir $@)
	$(call msg,CC,$<)
	$(Q)$(CC) $(filter-out -DWN_CORE_BUILD,$(HOST_CFLAGS)) -Ifirmware/port/common \
		-DWN_RUNNER_TICKS=$(RUNNER_TICKS) -c $< -o $@
$(ARM_DIR)/host/walknet-runner: $(ARM_DIR)/host/run_host.o $(ARM_DIR)/host/runner.o \
		$(ARM_DIR)/host/hexline.o $(ARM_HOST_LIB)
	$(call msg,LD,$@)
	$(Q)$(CC) -o $@ $^
$(ARM_DIR)/host/runner.txt: $(ARM_DIR)/host/walknet-runner
	$(call msg,RUN,$@)
	$(Q)$< > $@.tmp && mv $@.tmp $@

ARM_RUNNER_ELFS := $(foreach c,$(ARM_CPUS),$(ARM_DIR)/$(c)/walknet-runner.elf)
ARM_LIB_ELFS    := $(foreach c,$(ARM_CPUS),$(ARM_DIR)/$(c)/walknet-lib.elf) \
                   $(if $(ARM_NODE_SRC),$(foreach c,$(ARM_CPUS),$(ARM_DIR)/$(c)/walknet-node-lib.elf))
ARM_CANARY_ELFS := $(foreach c,$(ARM_CPUS),$(ARM_DIR)/$(c)/nofloat-canary.canary)

.PHONY: test-arm arm-nofloat arm-qemu bench-firmware
TEST_EXTRA_TARGETS += test-arm

firmware: $(ARM_RUNNER_ELFS) $(ARM_LIB_ELFS)

size: $(ARM_RUNNER_ELFS) $(ARM_LIB_ELFS) $(ARM_DIR)/cm3/obj/firmware/port/qemu/sizeof_probe.o
	$(ARM_SIZE) $(ARM_RUNNER_ELFS) $(ARM_LIB_ELFS)
	$(PYTHON) tools/bench_firmware.py size --build $(BUILD) --nm $(ARM_NM)
	$(if $(BOARD_ELF),$(MAKE) --no-print-directory BUILD=$(BUILD) board-size)

# The check must pass on every image holding the agent and must fail on the canary.
arm-nofloat: $(ARM_RUNNER_ELFS) $(ARM_LIB_ELFS) $(ARM_CANARY_ELFS)
	NM=$(ARM_NM) bash tools/check_nofloat.sh $(ARM_RUNNER_ELFS) $(ARM_LIB_ELFS)
	@for e in $(ARM_CANARY_ELFS); do \
	  if NM=$(ARM_NM) bash tools/check_nofloat.sh $$e >/dev/null 2>&1; then \
	    echo "check_nofloat.sh FAILED to reject the float canary $$e"; exit 1; \
	  else echo "check_nofloat.sh rejects the float canary $$e, as it must"; fi; done

arm-qemu: $(ARM_DIR)/host/runner.txt $(foreach c,$(ARM_CPUS),$(ARM_DIR)/$(c)/runner.txt)
	$(PYTHON) tests/qemu/compare_runs.py $^

test-arm: arm-nofloat arm-qemu

bench: bench-firmware
bench-firmware: $(ARM_DIR)/cm3/walknet-runner.elf $(ARM_DIR)/host/walknet-runner $(ARM_LIB_ELFS) \
		$(ARM_DIR)/host/runner.txt $(ARM_DIR)/cm3/obj/firmware/port/qemu/sizeof_probe.o
	@mkdir -p $(BUILD)/bench
	$(PYTHON) tools/bench_firmware.py bench --build $(BUILD) --nm $(ARM_NM) --qemu $(QEMU_ARM) \
		--out $(BUILD)/bench/firmware.json
