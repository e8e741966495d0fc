# mk/lint.mk - static analysis of the firmware (issue 9): clang-tidy and cppcheck over the
# hand-written firmware (firmware/core, firmware/node, every firmware/port/*/ directory),
# zero warnings; the generated codec ($(BUILD)/gen/walknet_dbc.c) with its own looser set.
#
#   make lint        (part of make test) every file once per change: $(BUILD)/lint/
#   make lint-canary the check of the checkers: both tools must reject tests/lint/canary.c
#
# Configuration: firmware/.clang-tidy (and firmware/port/qemu/.clang-tidy), the codec's
# firmware/lint/codec.clang-tidy, the cppcheck suppressions firmware/lint/cppcheck.supp;
# each disabled check and each suppression says why there.
#
# Ports are found by wildcard: a new firmware/port/<board>/ is linted with the generic
# flags below plus LINT_FLAGS_<board> if it needs more (a cross target, a define).
# LINT_EXCLUDE_PORTS keeps a port out while it is young (lint it by hand with
# `make lint LINT_EXCLUDE_PORTS=` until it is clean); at present none: the STM32F103 board
# port of issue 7 is clean and linted like the others.

CLANG_TIDY ?= clang-tidy
CPPCHECK   ?= cppcheck
LINT_EXCLUDE_PORTS ?=
LINT_DIR   := $(BUILD)/lint
LINT_PORTS := $(filter-out $(LINT_EXCLUDE_PORTS),$(notdir $(patsubst %/,%,$(sort $(wildcard firmware/port/*/)))))
LINT_SRC   := $(CORE_SRC) $(sort $(wildcard firmware/node/*.c)) \
              $(foreach p,$(LINT_PORTS),$(sort $(wildcard firmware/port/$(p)/*.c)))
LINT_HDRS  := $(wildcard firmware/include/walknet/*.h firmware/node/*.h) \
              $(foreach p,$(LINT_PORTS),$(wildcard firmware/port/$(p)/*.h))
LINT_CONF  := firmware/.clang-tidy $(wildcard firmware/port/*/.clang-tidy) firmware/lint/cppcheck.supp mk/lint.mk

# Include paths and defines as the real builds give them (mk/can.mk, mk/arm.mk).
LINT_INC   := -Ifirmware/include -I$(BUILD)/gen -Ifirmware/node -Ifirmware/port/common -DWN_RUNNER_TICKS=400
LINT_FLAGS_core      := -DWN_CORE_BUILD
LINT_FLAGS_socketcan := -D_DEFAULT_SOURCE
# The QEMU port is Cortex-M code (inline asm, newlib): analysed for its real target.
LINT_FLAGS_qemu      := --target=arm-none-eabi -mcpu=cortex-m3 -mthumb -isystem /usr/lib/arm-none-eabi/include
# The board port, for when it leaves LINT_EXCLUDE_PORTS: Cortex-M3 too. It will also need
# its own .clang-tidy like firmware/port/qemu/'s (memory-mapped registers are integer ->
# pointer casts) and a comparePointers line for its crt0 in firmware/lint/cppcheck.supp.
LINT_FLAGS_stm32f103 := $(LINT_FLAGS_qemu)
# ... and the update protocol's headers (firmware/boot) and an image version, as mk/board.mk gives them.
LINT_FLAGS_stm32f103 += -Ifirmware/boot -DWN_STAMP_MAGIC=WN_IMAGE_MAGIC_APP -DWN_STAMP_MAJOR=1 -DWN_STAMP_MINOR=0 -DWN_STAMP_PATCH=0
# firmware/core/x.c -> core, firmware/node/x.c -> node, firmware/port/<p>/x.c -> <p>
lint_unit = $(if $(filter firmware/port/%,$(1)),$(word 3,$(subst /, ,$(1))),$(word 2,$(subst /, ,$(1))))
lint_flags = $(LINT_INC) -I$(dir $(1)) $(LINT_FLAGS_$(call lint_unit,$(1)))

# clang-tidy also reports the compiler's own warnings (clang-diagnostic-*) with the
# project's warning flags: clang sees a few that gcc does not.
LINT_TIDY_CFLAGS := -std=c99 $(filter -W%,$(WN_CFLAGS_COMMON))
LINT_CPPCHECK := $(CPPCHECK) --std=c99 --enable=warning,style,performance,portability --inline-suppr \
                 --error-exitcode=1 --quiet --suppressions-list=firmware/lint/cppcheck.supp \
                 --template='{file}:{line}: {severity}: {message} [{id}]'

LINT_STAMPS := $(patsubst %.c,$(LINT_DIR)/%.tidy,$(LINT_SRC)) $(patsubst %.c,$(LINT_DIR)/%.cppcheck,$(LINT_SRC)) \
               $(LINT_DIR)/codec.tidy $(LINT_DIR)/codec.cppcheck

# A tool's output is kept next to the stamp; on a finding it is printed and the rule fails.
define LINT_RUN
@mkdir -p $(dir $@)
@if $(1) > $@.log 2>&1; then touch $@; else grep -E 'warning|error|style|portability|performance' $@.log \
	| grep -v 'warnings generated' ; echo "lint: $< ($(2)), full output in $@.log"; exit 1; fi
endef

$(LINT_DIR)/%.tidy: %.c $(LINT_HDRS) $(LINT_CONF) $(GEN_HEADERS) | $(call SETUP_STAMP,lint)
	$(call LINT_RUN,$(CLANG_TIDY) --quiet $< -- $(LINT_TIDY_CFLAGS) $(call lint_flags,$<),clang-tidy)

$(LINT_DIR)/%.cppcheck: %.c $(LINT_HDRS) $(LINT_CONF) $(GEN_HEADERS) | $(call SETUP_STAMP,lint)
	$(call LINT_RUN,$(LINT_CPPCHECK) $(filter-out --target% -mcpu% -mthumb -isystem /usr/lib/arm-none-eabi/include,$(call lint_flags,$<)) $<,cppcheck)

# The generated codec: its own clang-tidy set, cppcheck's warning class only.
$(LINT_DIR)/codec.tidy: $(CAN_CODEC_C) $(CAN_CODEC_H) firmware/lint/codec.clang-tidy | $(call SETUP_STAMP,lint)
	$(call LINT_RUN,$(CLANG_TIDY) --quiet --config-file=firmware/lint/codec.clang-tidy $< -- -std=c99 -I$(BUILD)/gen,clang-tidy codec)
LINT_CPPCHECK_CODEC := $(CPPCHECK) --std=c99 --enable=warning,portability --error-exitcode=1 --quiet
$(LINT_DIR)/codec.cppcheck: $(CAN_CODEC_C) $(CAN_CODEC_H) | $(call SETUP_STAMP,lint)
	$(call LINT_RUN,$(LINT_CPPCHECK_CODEC) -I$(BUILD)/gen $<,cppcheck codec)

.PHONY: lint lint-canary
TEST_EXTRA_TARGETS += lint
lint: $(LINT_STAMPS) lint-canary
	@echo "lint: clean ($(words $(LINT_SRC)) files of firmware/{core,node} and ports $(LINT_PORTS); codec;" \
	      "excluded ports: $(or $(LINT_EXCLUDE_PORTS),none))"

# Both tools must find the defects of the canary with the firmware's configuration: a
# configuration that checks nothing (a typo in Checks, a lost file) fails here.
lint-canary: tests/lint/canary.c $(LINT_CONF) | $(call SETUP_STAMP,lint)
	@if $(CLANG_TIDY) --quiet --config-file=firmware/.clang-tidy $< -- $(LINT_TIDY_CFLAGS) >/dev/null 2>&1; then \
	  echo "lint-canary: clang-tidy did NOT reject $<"; exit 1; fi
	@if $(LINT_CPPCHECK) $< >/dev/null 2>&1; then echo "lint-canary: cppcheck did NOT reject $<"; exit 1; fi
	@echo "lint-canary: clang-tidy and cppcheck reject $<, as they must"
