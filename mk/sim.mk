# mk/sim.mk - the host simulator: the main job.
#   make sim        set up, build the host library, run the default scenario into out/default/
#   make bench-sim  (and bench) $(BUILD)/bench/sim.json: real-time factor, harness over physics
SIM_ARGS ?=
.PHONY: sim bench-sim
sim: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VENV)/bin/walknet-sim run --out out/default $(SIM_ARGS)

bench: bench-sim
bench-sim: setup host
	@mkdir -p $(BUILD)/bench
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/bench_sim.py $(BUILD)/bench/sim.json
