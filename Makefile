# Walknet: top-level build. `make test` and `make sim` set themselves up on a fresh
# Debian 12 machine (tools/setup-debian.sh, then a .venv from requirements.txt).
# Fragments in mk/*.mk add the protocol codec, the Arm images, QEMU checks and benches.

SHELL := /bin/bash
.DEFAULT_GOAL := help

BUILD   ?= build
PYTHON  ?= /usr/bin/python3
VENV    := .venv
VPY     := $(VENV)/bin/python
CC      ?= cc

# Quiet by default: one line per file (`CC firmware/core/x.c`); V=1 prints every command.
V ?= 0
ifeq ($(V),1)
Q :=
QOUT :=
msg = @:
else
Q := @
QOUT := >/dev/null
msg = @printf '  %-7s %s\n' '$(1)' '$(2)'
endif
MAKEFLAGS += --no-print-directory

WN_CFLAGS_COMMON := -std=c99 -Wall -Wextra -Werror -Wshadow -Wconversion -Wno-sign-conversion \
                    -Wdouble-promotion -Ifirmware/include -I$(BUILD)/gen
CORE_SRC   := $(sort $(wildcard firmware/core/*.c))
HOST_CFLAGS := $(WN_CFLAGS_COMMON) -O2 -g -fPIC -DWN_CORE_BUILD
HOST_OBJ   := $(patsubst firmware/%.c,$(BUILD)/host/%.o,$(CORE_SRC))

# Extra firmware sources that fragments add (generated codec, node layer, host port).
HOST_EXTRA_SRC :=
HOST_EXTRA_OBJ  = $(patsubst %.c,$(BUILD)/host/extra/%.o,$(HOST_EXTRA_SRC))
GEN_HEADERS :=

TEST_SRC  := $(sort $(wildcard tests/firmware/test_*.c tests/protocol/test_*.c))
TEST_BIN  := $(patsubst tests/%.c,$(BUILD)/tests/%,$(TEST_SRC))
TEST_CFLAGS := -std=c99 -Wall -Wextra -Werror -O1 -g -Ifirmware/include -I$(BUILD)/gen -Itests/common

.PHONY: help setup venv host test test-c test-py sim firmware size bench clean

# Every target, one line each (tests/sim/test_make.py checks that each .PHONY target is here).
help:
	@echo "Walknet. V=1 shows the full commands; BUILD=dir builds elsewhere (default build/)."
	@echo ""
	@echo "Start here"
	@echo "  make sim [SIM_ARGS=...]    set up (apt: sim group, .venv) and run the default simulation into out/default/"
	@echo "  make test                  set up everything and run every test below"
	@echo "  make help                  this list (the default goal)"
	@echo ""
	@echo "Set-up and host build"
	@echo "  make setup | venv          apt packages of the sim group + .venv from requirements.txt"
	@echo "  make host                  the host library $(BUILD)/host/libwalknet.{a,so}"
	@echo "  make boot-host             the host bootloader $(BUILD)/boot/libwnboot.{a,so}"
	@echo "  make can-protocol          the codec generated from the DBC, the SocketCAN leg node, the cffi cdefs"
	@echo "  make wheel                 the walknet-sim wheel (with the C library) into $(BUILD)/dist/"
	@echo "  make wheel-vars            the host libraries' sources and flags, as host_sim/setup.py compiles them"
	@echo "  make demo                  six agents on an ideal kinematic plant, printed step by step"
	@echo "  make clean                 remove $(BUILD)/ and out/"
	@echo ""
	@echo "Tests (all part of make test)"
	@echo "  make test-c                cmocka tests of the firmware and the protocol"
	@echo "  make test-boot             cmocka tests of the bootloader (firmware/boot)"
	@echo "  make test-ubsan            test-c and test-boot again under UBSan ($(BUILD)/ubsan)"
	@echo "  make test-arm              arm-nofloat + arm-qemu"
	@echo "  make arm-nofloat           no float, no heap in the linked Cortex-M images (and the canary is rejected)"
	@echo "  make arm-qemu              QEMU Cortex-M0/M3 output == host output, bit for bit"
	@echo "  make board-nofloat         the same check on the leg board's images"
	@echo "  make lint                  clang-tidy and cppcheck over the firmware, zero warnings"
	@echo "  make lint-boot             the same over firmware/boot"
	@echo "  make lint-canary           both linters must reject tests/lint/canary.c"
	@echo "  make test-fuzz             the libFuzzer harnesses, FUZZ_RUNS fixed-seed runs each"
	@echo "  make test-fuzz-boot        the bootloader's harness, BOOT_FUZZ_RUNS fixed-seed runs"
	@echo "  make test-socketcan        leg nodes and simulator on a real vcan bus in a QEMU VM (docs/socketcan.md)"
	@echo "  make test-py               pytest (tests/)"
	@echo ""
	@echo "Firmware and boards"
	@echo "  make firmware              the Cortex-M0/M3 images under $(BUILD)/arm/ and the leg board images"
	@echo "  make size                  flash and RAM of the agent in the Cortex-M images and of the board image"
	@echo "  make board                 the STM32F103CB bootloader and application under $(BUILD)/stm32f103/ (docs/boards.md)"
	@echo "  make board-size            flash and RAM of the board's bootloader and application"
	@echo "  make boot-size             the bootloader's portable core for Cortex-M3 -Os"
	@echo "  make leg-config [LEG=R2] [CAL=file.toml]   config page(s) of the leg board(s)"
	@echo "  make flash LEG=R2 [PROBE=interface/stlink.cfg]   first flash of a blank board with OpenOCD"
	@echo "  make wiring-diagram        docs/img/wiring.png from the pin map"
	@echo ""
	@echo "Fuzzing, benchmarks, experiments"
	@echo "  make fuzz [FUZZ_SECONDS=60]   each harness for a while: executions/s, coverage -> $(BUILD)/bench/fuzz.json"
	@echo "  make fuzz-build            build the harnesses only"
	@echo "  make fuzz-boot [BOOT_FUZZ_SECONDS=60]   the bootloader's harness for a while"
	@echo "  make fuzz-seeds            rewrite the hand-made seeds of tests/fuzz/corpus"
	@echo "  make bench                 every benchmark below into $(BUILD)/bench/*.json"
	@echo "  make bench-firmware | bench-sim | bench-plant | bench-board | bench-flash | bench-sweep"
	@echo "  make experiments [EXPERIMENTS=starts,ground]   the paper's results into out/experiments/ (docs/experiments.md)"
	@echo "  make experiments-quick     the reduced set"
	@echo "  make experiments TIMING=stress|lockstep   at another clock setting (docs/timing.md)"
	@echo "  make experiments-timing    experiment 7: the goals at lockstep, realistic and stress clocks"
	@echo "  make experiments-timing-quick   the same on the reduced sweeps"
	@echo "  make experiments CONTROLLER=paper   the paper's rules alone (docs/firmware.md section 3)"
	@echo "  make experiments-controllers   experiment 8: defaults against the paper's rules, each addition alone"

setup: $(VENV)/.stamp

# Debian packages by group (tools/setup-debian.sh): a rule that needs a group's tools has
# $(call SETUP_STAMP,group) as a prerequisite. One stamp per checkout, not per build
# directory: apt and the .venv are shared by every BUILD.
SETUP_STAMP = .setup-debian-$(1).stamp
.PRECIOUS: .setup-debian-%.stamp
.setup-debian-%.stamp: tools/setup-debian.sh
	$(Q)bash tools/setup-debian.sh $*
	@touch $@

$(VENV)/.stamp: requirements.txt host_sim/pyproject.toml $(call SETUP_STAMP,sim)
	$(call msg,VENV,$(VENV))
	$(Q)$(PYTHON) -m venv $(VENV)
	$(Q)$(VPY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(Q)$(VPY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e host_sim
	@touch $@

venv: $(VENV)/.stamp

-include mk/*.mk

$(BUILD)/host/%.o: firmware/%.c $(wildcard firmware/include/walknet/*.h) $(GEN_HEADERS)
	@mkdir -p $(dir $@)
	$(call msg,CC,$<)
	$(Q)$(CC) $(HOST_CFLAGS) -c $< -o $@

$(BUILD)/host/extra/%.o: %.c $(wildcard firmware/include/walknet/*.h) $(GEN_HEADERS)
	@mkdir -p $(dir $@)
	$(call msg,CC,$<)
	$(Q)$(CC) $(HOST_CFLAGS) -c $< -o $@

$(BUILD)/host/libwalknet.a: $(HOST_OBJ) $(HOST_EXTRA_OBJ)
	@mkdir -p $(dir $@)
	$(call msg,AR,$@)
	$(Q)rm -f $@ && ar rcs $@ $^

$(BUILD)/host/libwalknet.so: $(HOST_OBJ) $(HOST_EXTRA_OBJ)
	$(call msg,LD,$@)
	$(Q)$(CC) -shared -o $@ $^

host: $(BUILD)/host/libwalknet.a $(BUILD)/host/libwalknet.so

$(BUILD)/tests/%: tests/%.c $(BUILD)/host/libwalknet.a $(wildcard tests/common/*.h) $(GEN_HEADERS) | $(call SETUP_STAMP,test)
	@mkdir -p $(dir $@)
	$(call msg,LD,$@)
	$(Q)$(CC) $(TEST_CFLAGS) $< $(BUILD)/host/libwalknet.a -lcmocka -lm -o $@

# cmocka prints its closing lines on stderr: keep both streams.
test-c: $(TEST_BIN)
	@fail=0; for t in $(TEST_BIN); do echo "== $$t"; $$t 2>&1 || fail=1; done; exit $$fail

test-py: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) -m pytest -q tests

test: setup $(call SETUP_STAMP,all)
	$(MAKE) test-c
	$(if $(strip $(TEST_EXTRA_TARGETS)),$(MAKE) $(TEST_EXTRA_TARGETS))
	$(MAKE) test-py

clean:
	rm -rf $(BUILD) out

# The wheel of host_sim: its setup.py compiles the firmware's host libraries into the package
# (with the DBC and the headers), from the sources and flags that wheel-vars prints, so that
# the lists live here only. `pip install ./host_sim` does the same in any venv.
.PHONY: wheel wheel-vars
wheel: setup
	$(call msg,WHEEL,$(BUILD)/dist/)
	$(Q)$(VPY) -m pip wheel --quiet --no-deps --no-build-isolation -w $(BUILD)/dist ./host_sim
	@ls $(BUILD)/dist/walknet_sim-*.whl
wheel-vars:
	@echo 'HOST_SRC=$(CORE_SRC) $(HOST_EXTRA_SRC)'
	@echo 'HOST_CFLAGS=$(HOST_CFLAGS)'
	@echo 'BOOT_SRC=$(BOOT_SRC)'
	@echo 'BOOT_CFLAGS=$(BOOT_CFLAGS)'

