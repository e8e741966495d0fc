# mk/experiments.mk - the paper's results as experiments (docs/experiments.md).
#
#   make experiments          all six, full size, into out/experiments/ (see docs for the time)
#   make experiments-quick    the reduced sweeps (--quick), well under 15 minutes
#   EXPERIMENTS=starts,ground only those; EXP_WORKERS=N worker processes (default all cores)

EXPERIMENTS ?=
EXP_WORKERS ?=
EXP_ARGS = $(if $(EXPERIMENTS),--only $(EXPERIMENTS)) $(if $(EXP_WORKERS),--workers $(EXP_WORKERS))

.PHONY: experiments experiments-quick
experiments: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/run_all.py --out out/experiments $(EXP_ARGS)

experiments-quick: setup host
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/experiments/run_all.py --quick --out out/experiments $(EXP_ARGS)

# The sweep engine's cost (docs/sweeps.md): 1 vs 2 workers, and Dask.
.PHONY: bench-sweep
bench: bench-sweep
bench-sweep: setup host
	@mkdir -p $(BUILD)/bench
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/bench_sweep.py $(BUILD)/bench/sweep.json
