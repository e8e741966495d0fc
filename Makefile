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

help:
	@echo "make sim       set up and run the default simulation into out/default/"
	@echo "make test      set up and run every test (cmocka, QEMU bit-exactness, pytest)"
	@echo "make firmware  build the Cortex-M images under $(BUILD)/"
	@echo "make size      flash and RAM of the agent in the Cortex-M images and of the board image"
	@echo "make board     the STM32F103CB leg board image (docs/boards.md)"
	@echo "make leg-config [LEG=R2] [CAL=file.toml]   config page(s) of the leg board(s)"
	@echo "make flash LEG=R2 [PROBE=interface/stlink.cfg]   write a leg board with OpenOCD"
	@echo "make bench     benchmarks into $(BUILD)/bench/*.json"
	@echo "make demo      six agents on an ideal kinematic plant, printed step by step"
	@echo "make clean     remove $(BUILD)/ and out/"

setup: $(VENV)/.stamp

# One stamp per checkout, not per build directory: apt and the .venv are shared by every BUILD.
DEBIAN_STAMP := .setup-debian.stamp
$(DEBIAN_STAMP): tools/setup-debian.sh
	bash tools/setup-debian.sh
	@touch $@

$(VENV)/.stamp: requirements.txt host_sim/pyproject.toml $(DEBIAN_STAMP)
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(VPY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e host_sim
	@touch $@

venv: $(VENV)/.stamp

-include mk/*.mk

$(BUILD)/host/%.o: firmware/%.c $(wildcard firmware/include/walknet/*.h) $(GEN_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -c $< -o $@

$(BUILD)/host/extra/%.o: %.c $(wildcard firmware/include/walknet/*.h) $(GEN_HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -c $< -o $@

$(BUILD)/host/libwalknet.a: $(HOST_OBJ) $(HOST_EXTRA_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

$(BUILD)/host/libwalknet.so: $(HOST_OBJ) $(HOST_EXTRA_OBJ)
	$(CC) -shared -o $@ $^

host: $(BUILD)/host/libwalknet.a $(BUILD)/host/libwalknet.so

$(BUILD)/tests/%: tests/%.c $(BUILD)/host/libwalknet.a $(wildcard tests/common/*.h) $(GEN_HEADERS) $(DEBIAN_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TEST_CFLAGS) $< $(BUILD)/host/libwalknet.a -lcmocka -lm -o $@

# cmocka prints its closing lines on stderr: keep both streams.
test-c: $(TEST_BIN)
	@fail=0; for t in $(TEST_BIN); do echo "== $$t"; $$t 2>&1 || fail=1; done; exit $$fail

test-py: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) -m pytest -q tests

test: setup
	$(MAKE) test-c
	$(if $(strip $(TEST_EXTRA_TARGETS)),$(MAKE) $(TEST_EXTRA_TARGETS))
	$(MAKE) test-py

clean:
	rm -rf $(BUILD) out
