# mk/can.mk - the CAN protocol (engineer "can"): codec generated from the DBC, golden
# vectors header for the C tests, the node layer, the host port, the SocketCAN program.

CAN_DBC      := can_protocol/walknet.dbc
CAN_GOLDEN   := can_protocol/golden_vectors.json
CAN_TOOLS    := can_protocol/tools
CAN_GEN_DIR  := $(BUILD)/gen
CAN_CODEC_C  := $(CAN_GEN_DIR)/walknet_dbc.c
CAN_CODEC_H  := $(CAN_GEN_DIR)/walknet_dbc.h
CAN_GOLDEN_H := $(CAN_GEN_DIR)/walknet_golden.h
CAN_CDEF     := $(BUILD)/host/walknet_cdef.h
CAN_SOCKETCAN_BIN := $(BUILD)/socketcan/walknet-leg-node

HOST_EXTRA_SRC += $(CAN_CODEC_C) $(sort $(wildcard firmware/node/*.c)) \
                  $(filter-out firmware/port/host/demo.c,$(sort $(wildcard firmware/port/host/*.c)))
GEN_HEADERS += $(CAN_CODEC_H) $(CAN_GOLDEN_H)
TEST_EXTRA_TARGETS += $(CAN_SOCKETCAN_BIN) $(CAN_CDEF)

# The codec: pinned cantools from the venv; gen_codec.py strips the double helpers and
# fails if any floating point is left.
$(CAN_CODEC_H): $(CAN_DBC) $(CAN_TOOLS)/gen_codec.py $(VENV)/.stamp
	@mkdir -p $(CAN_GEN_DIR)
	$(call msg,GEN,$@)
	$(Q)$(VPY) $(CAN_TOOLS)/gen_codec.py $(CAN_DBC) $(CAN_GEN_DIR)
$(CAN_CODEC_C): $(CAN_CODEC_H)

$(CAN_GOLDEN_H): $(CAN_GOLDEN) $(CAN_TOOLS)/gen_golden_c.py $(CAN_CODEC_H)
	@mkdir -p $(CAN_GEN_DIR)
	$(call msg,GEN,$@)
	$(Q)$(VPY) $(CAN_TOOLS)/gen_golden_c.py $(CAN_GOLDEN) $@

# cffi cdefs of the host binding, made from the real headers by the preprocessor (no hand
# copy that can drift). The Python side makes them itself if this file is missing.
$(CAN_CDEF): host_sim/walknet_sim/firmware.py $(wildcard firmware/include/walknet/*.h) $(VENV)/.stamp
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)$(VPY) -c 'import sys; from walknet_sim import firmware; open(sys.argv[1], "w").write(firmware.make_cdef())' $@

# One leg node on a Linux CAN interface (vcan0, can0 ...).
CAN_SOCKETCAN_CFLAGS := -std=c99 -D_DEFAULT_SOURCE -Wall -Wextra -Werror -Wshadow -Wconversion \
                        -Wno-sign-conversion -O2 -g -Ifirmware/include -I$(BUILD)/gen
$(CAN_SOCKETCAN_BIN): $(sort $(wildcard firmware/port/socketcan/*.c)) $(BUILD)/host/libwalknet.a $(GEN_HEADERS)
	@mkdir -p $(dir $@)
	$(call msg,LD,$@)
	$(Q)$(CC) $(CAN_SOCKETCAN_CFLAGS) $(sort $(wildcard firmware/port/socketcan/*.c)) $(BUILD)/host/libwalknet.a -o $@

.PHONY: can-protocol
can-protocol: $(CAN_CODEC_H) $(CAN_GOLDEN_H) $(CAN_SOCKETCAN_BIN) $(CAN_CDEF)
