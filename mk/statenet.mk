# mk/statenet.mk - golden vectors of the state net and the filters (owner: statenet).
# See docs/firmware.md sections 4 and 6.
#
# The vectors are C headers made from the float models in host_sim/walknet_sim/reference/
# by tools/vectors/*.py (plain python3, no venv needed). Only the two cmocka tests that
# include them depend on them, so a change of the vectors rebuilds nothing else.

STATENET_VEC_DIR := $(BUILD)/gen/vectors

$(STATENET_VEC_DIR)/state_net_vectors.h: tools/vectors/state_net.py host_sim/walknet_sim/reference/state_net.py
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)$(PYTHON) tools/vectors/state_net.py $@

$(STATENET_VEC_DIR)/filters_vectors.h: tools/vectors/filters.py host_sim/walknet_sim/reference/filters.py
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)$(PYTHON) tools/vectors/filters.py $@

# Extra prerequisites of the pattern rule $(BUILD)/tests/%: in the Makefile.
$(BUILD)/tests/firmware/test_state_net: $(STATENET_VEC_DIR)/state_net_vectors.h
$(BUILD)/tests/firmware/test_filters: $(STATENET_VEC_DIR)/filters_vectors.h
