# mk/plant.mk - speed of the Box2D plant alone (tools/bench_plant.py).
#   make bench-plant (and bench)  $(BUILD)/bench/plant.json
.PHONY: bench-plant
bench: bench-plant
bench-plant: setup
	@mkdir -p $(BUILD)/bench
	$(VPY) tools/bench_plant.py $(BUILD)/bench/plant.json
