"""The host library with the board's I/O: the same sensor and servo quantisation as an
emulated board, so that a host run and a board run of one scenario compare byte for byte
on can.log (tests/board/test_board_walk.py).

What a board does around its node (firmware/port/stm32f103/main.c), done here with the
same code where it is code: the joint angle becomes ADC counts (config_page.py, the plant
side, shared with the emulator), the counts become the node's Q16 angles through the
port's calib.c compiled into the host library (wn_calib_sensors), an invalid reading skips
the step; the joint targets become pulse widths (wn_calib_pulses) and the servo turns to
the angle of that pulse; the servos stay off (the joint is held where it is) until the
node has stepped and heard a BODY_COMMAND. The frames of a tick go on the bus as the
emulated wire carries them: the body's command first (the harness logs it as it sends),
then every leg's frames by arbitration (identifier order).
Not modelled here, because only a board has them: BOARD_DIAGNOSTICS frames (0x60..0x66),
and a fourth frame of one tick that waits for a free mailbox on the board.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

from ..bus import LegNetwork, message
from ..firmware import LEGS, Firmware
from .config_page import ConfigPage
from .network import image_files


class HostBoardIO(LegNetwork):
    def __init__(self, fw: Optional[Firmware] = None, build_dir: Optional[Path] = None, **kwargs):
        kwargs.pop("configs", None)  # the board's node config is wn_config_default of its leg
        super().__init__(fw, **kwargs)
        self.pages = {leg: ConfigPage.from_file(image_files(leg, build_dir)[1]) for leg in self.nodes}
        self.servos_on = {leg: False for leg in self.nodes}
        self._t = self.fw.out_fields["joint_target"]

    def tick_q16(self, now_ms: int, q16: Sequence[Sequence[int]], contact: Sequence[bool],
                 walk: bool = True, speed: float = 0.0) -> None:
        t = self._t
        for leg, nb, q, c in zip(LEGS, self._in_order, q16, contact):
            page = self.pages[leg]
            counts = [page.counts_of(j, q[j] / 65536.0) for j in range(3)]
            bad, qfw = page.firmware_sensors(counts, 1 if c else 0)
            if bad:
                nb.pending = []
                continue  # the board holds its last pulses and does not step
            nb.step_q16(now_ms, qfw[0], qfw[1], qfw[2], 1 if c else 0)
            if not self.servos_on[leg] and nb.node.node.body_valid:
                self.servos_on[leg] = True
            if self.servos_on[leg]:
                pulses = page.firmware_pulses(nb.out[t])
                nb.out[t] = [int(round(page.angle_of_pulse(j, pulses[j]) * 65536.0)) for j in range(3)]
            else:
                nb.out[t] = list(q)
        self._exchange(now_ms, walk, speed)

    def _exchange(self, now_ms: int, walk: bool, speed: float) -> None:
        self.body.maybe_send_command(now_ms, walk, speed)
        frames = []
        for leg, nb in self.nodes.items():
            if leg not in self.silenced:
                frames.extend((can_id, data, nb) for can_id, data in nb.pending)
            nb.pending = []
        for can_id, data, nb in sorted(frames, key=lambda f: f[0]):  # arbitration: lowest id first
            nb.bus.send(message(can_id, data, now_ms))
            nb.sent += 1
        self.sniffer.poll(now_ms)
