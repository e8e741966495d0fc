# mk/vectors.mk - golden vectors of coordination (rules 1-4) and leg movement from the
# float reference model (issue 2: every C module checked against the float model).
#
# tools/vectors/coordination.py runs host_sim/walknet_sim/reference/coordination.py,
# tools/vectors/movement.py runs reference/movement.py, both with reference/agent.py's
# default_config; tests/firmware/test_coordination_vectors.c and
# tests/firmware/test_leg_movement_vectors.c replay them to the C modules.

VEC_REF_PY := $(wildcard host_sim/walknet_sim/reference/*.py)
COORD_VEC  := $(BUILD)/gen/vectors/coordination_vectors.h
MOVE_VEC   := $(BUILD)/gen/vectors/movement_vectors.h

$(COORD_VEC): tools/vectors/coordination.py $(VEC_REF_PY) $(VENV)/.stamp
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)$(VPY) tools/vectors/coordination.py $@

$(MOVE_VEC): tools/vectors/movement.py $(VEC_REF_PY) $(VENV)/.stamp
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)$(VPY) tools/vectors/movement.py $@

GEN_HEADERS += $(COORD_VEC) $(MOVE_VEC)

$(BUILD)/tests/firmware/test_coordination_vectors: $(COORD_VEC)
$(BUILD)/tests/firmware/test_leg_movement_vectors: $(MOVE_VEC)
