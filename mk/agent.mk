# mk/agent.mk - the leg agent's golden vectors and the host demo (owner: agent).
# See docs/firmware.md sections 1, 3, 4 and 7.
#
#   make demo     six agents on the ideal kinematic plant, printed tick by tick summary
#
# The vectors come from the float reference model (host_sim/walknet_sim/reference/agent.py,
# which imports the float models of kinematics, state net and filters) through
# tools/vectors/agent.py. Only test_agent depends on them, so a broken generator cannot
# break anybody else's build.

AGENT_VEC := $(BUILD)/gen/vectors/agent_vectors.h
AGENT_PY  := tools/vectors/agent.py $(wildcard host_sim/walknet_sim/reference/*.py)

$(AGENT_VEC): $(VENV)/.stamp $(AGENT_PY)
	@mkdir -p $(dir $@)
	$(call msg,GEN,$@)
	$(Q)$(VPY) tools/vectors/agent.py $@

$(BUILD)/tests/firmware/test_agent: $(AGENT_VEC)

$(BUILD)/demo: firmware/port/host/demo.c $(BUILD)/host/libwalknet.a
	@mkdir -p $(dir $@)
	$(call msg,LD,$@)
	$(Q)$(CC) $(WN_CFLAGS_COMMON) -O2 -g $< $(BUILD)/host/libwalknet.a -o $@

.PHONY: demo
demo: $(BUILD)/demo
	$(BUILD)/demo
