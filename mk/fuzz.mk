# mk/fuzz.mk - libFuzzer harnesses (clang, AddressSanitizer + UndefinedBehaviorSanitizer)
# over the node's receive path, the codec generated from the DBC and the leg agent
# (tests/fuzz/, issue 9). Seed corpus in tests/fuzz/corpus/<harness>/ (only read).
#
#   make fuzz        each harness for FUZZ_SECONDS (default 60) s: executions/s and coverage
#                    (libFuzzer cov/ft) on stdout and in $(BUILD)/bench/fuzz.json
#   make test-fuzz   (part of make test) each harness for FUZZ_RUNS executions, -seed=1:
#                    the same inputs every time, a few seconds each
#   make fuzz-seeds  rewrite the hand-made seeds (tests/fuzz/make_seeds.py)
# A finding is kept as $(BUILD)/fuzz/<mode>/artifacts/<harness>-crash-<sha1>; replay it with
# `$(BUILD)/fuzz/fuzz_<harness> FILE`.

FUZZ_CC      ?= clang
FUZZ_SECONDS ?= 60
FUZZ_RUNS    ?= 20000
FUZZ_DIR     := $(BUILD)/fuzz
FUZZ_NAMES   := node_rx codec agent
FUZZ_BINS    := $(patsubst %,$(FUZZ_DIR)/fuzz_%,$(FUZZ_NAMES))
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
# The project's warnings (clang sees a few more than gcc), no WN_CORE_BUILD: the harnesses
# use libc (abort, fprintf); the float poison of the core is checked by the real builds.
FUZZ_CFLAGS  := $(WN_CFLAGS_COMMON) -g -O1 $(FUZZ_SAN) -I$(FUZZ_DIR)/gen -Itests/fuzz
FUZZ_FW_SRC  := $(CORE_SRC) $(sort $(wildcard firmware/node/*.c)) $(CAN_CODEC_C)
FUZZ_FW_OBJ  := $(patsubst %.c,$(FUZZ_DIR)/obj/%.o,$(FUZZ_FW_SRC))
FUZZ_MSGS_H  := $(FUZZ_DIR)/gen/fuzz_codec_msgs.h

# The firmware, instrumented for coverage but without libFuzzer's main.
$(FUZZ_DIR)/obj/%.o: %.c $(wildcard firmware/include/walknet/*.h firmware/node/*.h) $(GEN_HEADERS) | $(call SETUP_STAMP,fuzz)
	@mkdir -p $(dir $@)
	$(call msg,FUZZCC,$<)
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link -c $< -o $@

# Every message of the generated codec, as an X-macro list (one line per *_unpack).
$(FUZZ_MSGS_H): $(CAN_CODEC_H) mk/fuzz.mk
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)sed -n 's/^int walknet_dbc_\([a-z0-9_]*\)_unpack($$/WN_FUZZ_MSG(\1, \U\1)/p' $< > $@.tmp
	@test -s $@.tmp || { echo "no *_unpack in $<"; exit 1; }
	$(Q)mv $@.tmp $@

$(FUZZ_BINS): $(FUZZ_DIR)/fuzz_%: tests/fuzz/fuzz_%.c tests/fuzz/fuzz_input.h $(FUZZ_FW_OBJ) $(FUZZ_MSGS_H)
	$(call msg,FUZZLD,$@)
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer $< $(FUZZ_FW_OBJ) -o $@

.PHONY: fuzz fuzz-build test-fuzz fuzz-seeds
fuzz-build: $(FUZZ_BINS)

fuzz: $(FUZZ_BINS)
	$(PYTHON) tests/fuzz/run_fuzz.py --work $(FUZZ_DIR)/long --seconds $(FUZZ_SECONDS) \
		--out $(BUILD)/bench/fuzz.json $(FUZZ_BINS)

TEST_EXTRA_TARGETS += test-fuzz
test-fuzz: $(FUZZ_BINS)
	$(PYTHON) tests/fuzz/run_fuzz.py --work $(FUZZ_DIR)/short --runs $(FUZZ_RUNS) \
		--out $(FUZZ_DIR)/short.json $(FUZZ_BINS)

fuzz-seeds: $(VENV)/.stamp
	$(VPY) tests/fuzz/make_seeds.py tests/fuzz/corpus
