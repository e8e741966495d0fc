# mk/board_emu.mk - the emulated leg board (issue 7, engineer "D2"): processor-in-the-loop.
# See docs/boards.md, "Emulated board".
#
#   make bench-board   (and bench) $(BUILD)/bench/board.json: instructions per control tick
#                      counted in the emulator, flash/RAM of the image, real-time factor of six boards
# tests/board/ (pytest, part of make test) boots the image and config pages that mk/board.mk
# makes, so test-py needs them built.
.PHONY: bench-board
test-py: board leg-config
bench: bench-board
bench-board: setup host board leg-config
	@mkdir -p $(BUILD)/bench
	WALKNET_BUILD=$(abspath $(BUILD)) $(VPY) tools/bench_board.py $(BUILD)/bench/board.json
