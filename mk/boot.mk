# mk/boot.mk - the leg's UDS bootloader core (issue 8, engineer "A"), built for the host:
#
#   make test-boot     cmocka tests tests/boot/test_*.c against $(BUILD)/boot/libwnboot.a
#   make boot-host     $(BUILD)/boot/libwnboot.{so,a}: one host leg (boot_host.h) for
#                      host_sim/walknet_sim/flash/bootlib.py (cffi)
#   make boot-size     the portable core for Cortex-M3 -Os (it shares the 8 KB bootloader
#                      region with the bxCAN and flash drivers and the startup)
#
# The core (firmware/boot/*.c) is portable C99 with the project's warnings and the float
# poison (WN_CORE_BUILD); the host part (firmware/boot/host) adds the file-backed flash and
# the application stand-in, which sends the HEARTBEAT through the codec generated from the DBC.

BOOT_DIR       := $(BUILD)/boot
BOOT_CORE_SRC  := $(sort $(wildcard firmware/boot/*.c))
BOOT_PORT_SRC  := firmware/port/stm32f103/crc32.c firmware/port/stm32f103/board_config.c
BOOT_HOST_SRC  := $(sort $(wildcard firmware/boot/host/*.c))
BOOT_SRC       := $(BOOT_CORE_SRC) $(BOOT_PORT_SRC) $(BOOT_HOST_SRC) $(BUILD)/gen/walknet_dbc.c
BOOT_OBJ       := $(patsubst %.c,$(BOOT_DIR)/obj/%.o,$(BOOT_SRC))
BOOT_HEADERS   := $(wildcard firmware/boot/*.h firmware/boot/host/*.h firmware/include/walknet/*.h) \
                  firmware/port/stm32f103/crc32.h firmware/port/stm32f103/board_config.h
BOOT_CFLAGS    := $(WN_CFLAGS_COMMON) -Ifirmware/boot -Ifirmware/port/stm32f103 -O2 -g -fPIC -DWN_CORE_BUILD
BOOT_TEST_SRC  := $(sort $(wildcard tests/boot/test_*.c))
BOOT_TEST_BIN  := $(patsubst tests/%.c,$(BUILD)/tests/%,$(BOOT_TEST_SRC))

$(BOOT_DIR)/obj/%.o: %.c $(BOOT_HEADERS) $(BUILD)/gen/walknet_dbc.h
	@mkdir -p $(dir $@)
	$(call msg,CC,$<)
	$(Q)$(CC) $(BOOT_CFLAGS) -c $< -o $@

$(BOOT_DIR)/libwnboot.a: $(BOOT_OBJ)
	$(call msg,AR,$@)
	$(Q)rm -f $@ && ar rcs $@ $^

$(BOOT_DIR)/libwnboot.so: $(BOOT_OBJ)
	$(call msg,LD,$@)
	$(Q)$(CC) -shared -o $@ $^

$(BUILD)/tests/boot/%: tests/boot/%.c $(BOOT_DIR)/libwnboot.a $(wildcard tests/boot/*.h tests/common/*.h) $(BOOT_HEADERS) | $(call SETUP_STAMP,test)
	@mkdir -p $(dir $@)
	$(call msg,LD,$@)
	$(Q)$(CC) $(WN_CFLAGS_COMMON) -O1 -g -D_DEFAULT_SOURCE -Ifirmware/boot -Ifirmware/port/stm32f103 -Itests/boot -Itests/common \
		$< $(BOOT_DIR)/libwnboot.a -lcmocka -o $@

.PHONY: boot-host test-boot boot-size
boot-host: $(BOOT_DIR)/libwnboot.so $(BOOT_DIR)/libwnboot.a

# cmocka prints its closing lines on stderr: keep both streams.
test-boot: $(BOOT_TEST_BIN) $(BOOT_DIR)/libwnboot.so
	@fail=0; for t in $(BOOT_TEST_BIN); do echo "== $$t"; $$t 2>&1 || fail=1; done; exit $$fail
TEST_EXTRA_TARGETS += test-boot

BOOT_ARM_OBJ := $(patsubst %.c,$(BOOT_DIR)/arm/%.o,$(BOOT_CORE_SRC) $(BOOT_PORT_SRC))
$(BOOT_DIR)/arm/%.o: %.c $(BOOT_HEADERS) | $(call SETUP_STAMP,arm)
	@mkdir -p $(dir $@)
	arm-none-eabi-gcc $(WN_CFLAGS_COMMON) -Ifirmware/boot -Ifirmware/port/stm32f103 -DWN_CORE_BUILD -include string.h \
		-mthumb -mcpu=cortex-m3 -Os -ffunction-sections -fdata-sections -c $< -o $@
boot-size: $(BOOT_ARM_OBJ)
	arm-none-eabi-size -t $(BOOT_ARM_OBJ)

# libFuzzer harness of the bootloader's receive path (tests/boot/fuzz_boot_rx.c), with
# AddressSanitizer + UBSan, as mk/fuzz.mk builds the node's. Seeds: whole updates
# (tests/boot/make_fuzz_seed.py). `make fuzz-boot [BOOT_FUZZ_SECONDS=60]` explores;
# test-boot runs BOOT_FUZZ_RUNS fixed-seed executions (a few seconds).
BOOT_FUZZ_CC      ?= clang
BOOT_FUZZ_RUNS    ?= 5000
BOOT_FUZZ_SECONDS ?= 60
BOOT_FUZZ_DIR     := $(BOOT_DIR)/fuzz
BOOT_FUZZ_BIN     := $(BOOT_FUZZ_DIR)/fuzz_boot_rx
BOOT_FUZZ_SRC     := $(BOOT_CORE_SRC) $(BOOT_PORT_SRC)
BOOT_FUZZ_CFLAGS  := $(WN_CFLAGS_COMMON) -Ifirmware/boot -Ifirmware/port/stm32f103 -Itests/common -g -O1 \
                     -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

$(BOOT_FUZZ_BIN): tests/boot/fuzz_boot_rx.c tests/common/board_page.h $(BOOT_FUZZ_SRC) $(BOOT_HEADERS) | $(call SETUP_STAMP,fuzz)
	@mkdir -p $(dir $@)
	$(call msg,FUZZLD,$@)
	$(Q)$(BOOT_FUZZ_CC) $(BOOT_FUZZ_CFLAGS) -fsanitize=fuzzer tests/boot/fuzz_boot_rx.c $(BOOT_FUZZ_SRC) -o $@

$(BOOT_FUZZ_DIR)/seeds/.stamp: tests/boot/make_fuzz_seed.py $(BOOT_HEADERS) $(VENV)/.stamp
	$(call msg,GEN,$@)
	$(Q)$(VPY) tests/boot/make_fuzz_seed.py $(dir $@)
	@touch $@

.PHONY: fuzz-boot test-fuzz-boot
TEST_EXTRA_TARGETS += test-fuzz-boot
# -seed=1 and a copy of the seeds: the same inputs every run; libFuzzer writes into the copy.
test-fuzz-boot: $(BOOT_FUZZ_BIN) $(BOOT_FUZZ_DIR)/seeds/.stamp
	@rm -rf $(BOOT_FUZZ_DIR)/short && mkdir -p $(BOOT_FUZZ_DIR)/short/corpus $(BOOT_FUZZ_DIR)/short/artifacts
	cp $(BOOT_FUZZ_DIR)/seeds/full_update $(BOOT_FUZZ_DIR)/seeds/corrupt_update $(BOOT_FUZZ_DIR)/short/corpus/
	$(BOOT_FUZZ_BIN) -seed=1 -runs=$(BOOT_FUZZ_RUNS) -max_len=8192 -print_final_stats=1 \
		-artifact_prefix=$(BOOT_FUZZ_DIR)/short/artifacts/ $(BOOT_FUZZ_DIR)/short/corpus
fuzz-boot: $(BOOT_FUZZ_BIN) $(BOOT_FUZZ_DIR)/seeds/.stamp
	@mkdir -p $(BOOT_FUZZ_DIR)/long/corpus $(BOOT_FUZZ_DIR)/long/artifacts
	cp -n $(BOOT_FUZZ_DIR)/seeds/full_update $(BOOT_FUZZ_DIR)/seeds/corrupt_update $(BOOT_FUZZ_DIR)/long/corpus/
	$(BOOT_FUZZ_BIN) -max_total_time=$(BOOT_FUZZ_SECONDS) -max_len=8192 -print_final_stats=1 \
		-artifact_prefix=$(BOOT_FUZZ_DIR)/long/artifacts/ $(BOOT_FUZZ_DIR)/long/corpus

# The core under the project's static analysis (mk/lint.mk's rules and configuration:
# clang-tidy + cppcheck, zero findings), as firmware/core and the ports. The host part
# (firmware/boot/host: stdio, the test stand-in) is not firmware and is left out.
LINT_FLAGS_boot  := -DWN_CORE_BUILD -Ifirmware/port/stm32f103
BOOT_LINT_STAMPS := $(patsubst %.c,$(BUILD)/lint/%.tidy,$(BOOT_CORE_SRC)) \
                    $(patsubst %.c,$(BUILD)/lint/%.cppcheck,$(BOOT_CORE_SRC))
$(BOOT_LINT_STAMPS): $(BOOT_HEADERS)
.PHONY: lint-boot
lint-boot: $(BOOT_LINT_STAMPS)
	@echo "lint-boot: clean ($(words $(BOOT_CORE_SRC)) files of firmware/boot)"
TEST_EXTRA_TARGETS += lint-boot
