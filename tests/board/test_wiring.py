"""tools/wiring_diagram.py draws from pins.h, the pin map the port's C code uses."""
import subprocess
import sys

from walknet_sim import paths

sys.path.insert(0, str(paths.ROOT / "tools"))
import wiring_diagram  # noqa: E402


def test_pin_map_is_read_from_the_code():
    pins = wiring_diagram.read_pins()
    got = {name: p for name, (p, _fn, _to) in pins.items()}
    assert got == {"CAN_RX": "PA11", "CAN_TX": "PA12", "SERVO_ALPHA": "PB6", "SERVO_BETA": "PB7",
                   "SERVO_GAMMA": "PB8", "POT_ALPHA": "PA0", "POT_BETA": "PA1", "POT_GAMMA": "PA2",
                   "FOOT_SWITCH": "PB12", "LED": "PC13"}
    assert pins["SERVO_BETA"][1] == "TIM4_CH2" and pins["POT_GAMMA"][1] == "ADC1_IN2"


def test_a_moved_pin_moves_in_the_picture(tmp_path):
    text = wiring_diagram.PINS_H.read_text().replace("X(FOOT_SWITCH, B, 12,", "X(FOOT_SWITCH, B, 13,")
    (tmp_path / "pins.h").write_text(text)
    assert wiring_diagram.read_pins(tmp_path / "pins.h")["FOOT_SWITCH"][0] == "PB13"
    (tmp_path / "bad.h").write_text(text.replace("X(LED, C, 13,", "X(LAMP, C, 13,"))
    r = subprocess.run([sys.executable, str(paths.ROOT / "tools" / "wiring_diagram.py"), "--pins",
                        str(tmp_path / "bad.h"), "--out", str(tmp_path / "w.png")], capture_output=True, text=True)
    assert r.returncode != 0 and "no pin for LED" in r.stderr
    r = subprocess.run([sys.executable, str(paths.ROOT / "tools" / "wiring_diagram.py"), "--pins",
                        str(tmp_path / "pins.h"), "--out", str(tmp_path / "w.png")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "w.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_docs_pin_table_is_the_code():
    """docs/boards.md shows the pin map; it must say what pins.h says."""
    text = (paths.ROOT / "docs" / "boards.md").read_text()
    section = text[text.index("## Pin map"):text.index("## Wiring")]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].isupper() and cells[1].startswith("P"):
            rows[cells[0]] = tuple(cells[1:])
    assert rows == wiring_diagram.read_pins()


def _texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def test_can_signals_point_the_way_they_flow():
    """The transceiver's RXD drives PA11 (CAN_RX), PA12 (CAN_TX) drives its TXD: the labels
    say so, and an arrowhead on each wire points from the driver to the receiver."""
    import matplotlib.pyplot as plt

    pins = wiring_diagram.read_pins()
    fig = wiring_diagram.figure(pins)
    try:
        texts = _texts(fig)
        assert f"RXD -> {pins['CAN_RX'][0]}" in texts and f"TXD <- {pins['CAN_TX'][0]}" in texts
        assert not any("RXD <-" in t for t in texts)
        ax = fig.axes[0]
        arrows = [a for a in ax.texts if getattr(a, "arrow_patch", None) is not None]
        heads = [(a.xy, a.xyann) for a in arrows]      # (tip, tail) in data coordinates
        # CAN_RX: the tip at the Blue Pill's side (left of the tail), CAN_TX: at the transceiver's
        assert any(tip[0] < tail[0] for tip, tail in heads)
        assert any(tip[0] > tail[0] for tip, tail in heads)
    finally:
        plt.close(fig)


def test_the_single_ground_point_is_marked():
    import matplotlib.pyplot as plt

    fig = wiring_diagram.figure(wiring_diagram.read_pins())
    try:
        assert any("single ground point" in t for t in _texts(fig))
    finally:
        plt.close(fig)
