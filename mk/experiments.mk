# mk/experiments.mk - the paper's results as experiments (docs/experiments.md).
#
#   make experiments          all six, full size, into out/experiments/ (see docs for the time)
#   make experiments-quick    the reduced sweeps (--quick), well under 15 minutes
#   EXPERIMENTS=starts,ground only those; EXP_WORKERS=N worker processes (default all cores)

EXPERIMENTS ?=
EXP_WORKERS ?=
EXP_ARGS = $(if $(EXPERIMENTS),--only $(EXPERIMENTS)) $(if $(EXP_WORKERS),--workers $(EXP_WORKERS))

#   TIMING=stress|lockstep    the nodes' clocks (default realistic; docs/timing.md), into
#                             out/experiments/<setting>/
#   make experiments-timing   experiments 2-6 at the other two settings too, then experiment 7
#                             (tools/experiments/timing.py): the goals side by side

#   CONTROLLER=paper          the paper's rules alone ([controller] preset = "paper",
#                             docs/firmware.md section 3), into out/experiments/paper/
#   make experiments-controllers   experiments 2-5 with the paper's rules too (at TIMING, beside
#                             make experiments at the same TIMING), then experiment 8
#                             (tools/experiments/controllers.py): the goals side by side and
#                             each addition alone on the reduced sweeps (realistic clocks)

TIMING ?= realistic
CONTROLLER ?= defaults
EXP_OUT = out/experiments$(if $(filter-out defaults,$(CONTROLLER)),/$(CONTROLLER))$(if $(filter-out realistic,$(TIMING)),/$(TIMING))

.PHONY: experiments experiments-quick experiments-timing experiments-timing-quick experiments-controllers
experiments: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/run_all.py --timing $(TIMING) \
		--controller $(CONTROLLER) --out $(EXP_OUT) $(EXP_ARGS)

experiments-quick: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/run_all.py --quick --timing $(TIMING) \
		--controller $(CONTROLLER) --out $(EXP_OUT) $(EXP_ARGS)

experiments-controllers: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/run_all.py --controller paper --timing $(TIMING) \
		--out out/experiments/paper$(if $(filter-out realistic,$(TIMING)),/$(TIMING)) --only $(TIMING_EXPS) \
		$(if $(EXP_WORKERS),--workers $(EXP_WORKERS))
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/controllers.py --out out/experiments/controllers \
		--compare-timing $(TIMING) $(if $(EXP_WORKERS),--workers $(EXP_WORKERS))

TIMING_EXPS = gait_speed,perturbation,starts,ground
experiments-timing: setup host
	for t in lockstep stress; do WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/run_all.py \
		--timing $$t --out out/experiments/$$t --only $(TIMING_EXPS) $(if $(EXP_WORKERS),--workers $(EXP_WORKERS)) || exit 1; done
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/timing.py --out out/experiments/timing \
		$(if $(EXP_WORKERS),--workers $(EXP_WORKERS))

experiments-timing-quick: setup host
	for t in realistic lockstep stress; do WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/run_all.py --quick \
		--timing $$t --out out/experiments-quick/$$t --only $(TIMING_EXPS) || exit 1; done
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/timing.py --quick --out out/experiments-quick/timing \
		--experiments out/experiments-quick

# The sweep engine's cost (docs/sweeps.md): 1 vs 2 workers, and Dask.
.PHONY: bench-sweep
bench: bench-sweep
bench-sweep: setup host
	@mkdir -p $(BUILD)/bench
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/bench_sweep.py $(BUILD)/bench/sweep.json
