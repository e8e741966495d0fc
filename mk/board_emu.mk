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

# The register images of the emulated boards' bxCAN and GPIO pages in C
# (host_sim/walknet_sim/board/mmio_image.c): without it the emulator reads them through Python.
BOARD_MMIO_SO := $(BUILD)/host/libwnmmio.so
host: $(BOARD_MMIO_SO)
$(BOARD_MMIO_SO): host_sim/walknet_sim/board/mmio_image.c
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -O2 -Wall -Wextra -Werror -Wconversion -fPIC -shared -o $@ $<
