# mathkin: fixed-point arithmetic and leg kinematics (docs/firmware.md sections 2 and 5).
# Test vectors for tests/firmware/test_kinematics.c from the float model.
KIN_VECTORS := $(BUILD)/gen/vectors/kinematics_vectors.h

$(KIN_VECTORS): tools/vectors/kinematics.py host_sim/walknet_sim/reference/kinematics.py $(VENV)/.stamp
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)$(VPY) tools/vectors/kinematics.py $@

GEN_HEADERS += $(KIN_VECTORS)
