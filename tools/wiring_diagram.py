#!/usr/bin/env python3
"""Draw the wiring of one leg board (docs/img/wiring.png) from the pin map of the code.

    wiring_diagram.py [--out docs/img/wiring.png]      (make wiring-diagram)

The pins come from firmware/port/stm32f103/pins.h, the one table that the port's code uses
(the X(NAME, port, pin, "function", "wired to") lines of WN_BOARD_PINS), so the picture cannot
drift from the firmware: change a pin there and run this again. The drawing shows the Blue
Pill, the 3.3 V CAN transceiver (SN65HVD230 or TJA1051/3) on the bus with its 120 ohm
terminations at both ends, the three servos on their own power supply (apart from the logic
supply; the grounds joined at one marked point, the servo supply's minus terminal), the
three joint potentiometers, the foot switch and the LED; arrows on the CAN wires show which
way each signal goes (the transceiver's RXD drives PA11, PA12 drives its TXD).
"""
import argparse
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyBboxPatch, Rectangle  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PINS_H = ROOT / "firmware" / "port" / "stm32f103" / "pins.h"
PIN_LINE = re.compile(r'X\(\s*(\w+)\s*,\s*([A-Z])\s*,\s*(\d+)\s*,\s*"([^"]*)"\s*,\s*"([^"]*)"\s*\)')
NEEDED = ["CAN_RX", "CAN_TX", "SERVO_ALPHA", "SERVO_BETA", "SERVO_GAMMA", "POT_ALPHA", "POT_BETA",
          "POT_GAMMA", "FOOT_SWITCH", "LED"]


def read_pins(path=PINS_H):
    """{NAME: (pin label 'PB6', MCU function, wired to)} from the WN_BOARD_PINS table."""
    text = Path(path).read_text()
    start = text.index("#define WN_BOARD_PINS(X)")
    block = text[start:text.index("\n\n", start)]
    pins = {m[0]: (f"P{m[1]}{m[2]}", m[3], m[4]) for m in PIN_LINE.findall(block)}
    missing = [n for n in NEEDED if n not in pins]
    if missing:
        raise SystemExit(f"wiring_diagram: {path} has no pin for {', '.join(missing)}")
    return pins


def box(ax, x, y, w, h, title, sub="", color="#e8eef7"):
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.02,rounding_size=0.08",
                                fc=color, ec="black", lw=1.2))
    ax.text(x + w / 2, y + h - 0.22, title, ha="center", va="top", fontsize=10, weight="bold")
    if sub:
        ax.text(x + w / 2, y + h - 0.55, sub, ha="center", va="top", fontsize=7.5, color="#333")


def wire(ax, pts, color="black", lw=1.4, ls="-"):
    xs, ys = zip(*pts)
    ax.plot(xs, ys, color=color, lw=lw, ls=ls, solid_capstyle="round")


def dot(ax, x, y, color="black"):
    ax.plot([x], [y], "o", ms=4, color=color)


def arrow(ax, start, end, color="black"):
    """An arrowhead on a wire, pointing the way the signal goes."""
    ax.annotate("", xy=end, xytext=start, arrowprops=dict(arrowstyle="-|>", color=color, lw=1.4,
                                                          mutation_scale=12, shrinkA=0, shrinkB=0))


def resistor(ax, x, y, w, label, vertical=False):
    if vertical:
        ax.add_patch(Rectangle((x - 0.09, y - w / 2), 0.18, w, fc="white", ec="black", lw=1.2))
        ax.text(x + 0.18, y, label, ha="left", va="center", fontsize=8)
    else:
        ax.add_patch(Rectangle((x - w / 2, y - 0.09), w, 0.18, fc="white", ec="black", lw=1.2))
        ax.text(x, y + 0.2, label, ha="center", va="bottom", fontsize=8)


def figure(pins):
    """The wiring diagram as a matplotlib figure (draw() saves it)."""
    fig, ax = plt.subplots(figsize=(15, 10.5))
    ax.set_xlim(0, 15)
    ax.set_ylim(-0.6, 10.6)
    ax.axis("off")
    col = {"logic": "#c0392b", "servo": "#d35400", "gnd": "#222222", "sig": "#1f4e9c",
           "can": "#16a085", "adc": "#7d3c98"}

    # --- the Blue Pill ---
    bx, by, bw, bh = 5.2, 1.6, 3.6, 6.2
    box(ax, bx, by, bw, bh, "Blue Pill", "STM32F103CB, 72 MHz, 128 KB / 20 KB", "#dfe9f5")
    left = {"POT_ALPHA": 6.9, "POT_BETA": 5.8, "POT_GAMMA": 4.7, "FOOT_SWITCH": 3.5}
    right = {"CAN_RX": 7.0, "CAN_TX": 6.5, "SERVO_ALPHA": 5.4, "SERVO_BETA": 4.7, "SERVO_GAMMA": 4.0}
    for name, y in left.items():
        p, fn, _to = pins[name]
        ax.text(bx + 0.1, y, f"{p}  {fn}", ha="left", va="center", fontsize=8, family="monospace")
        dot(ax, bx, y)
    for name, y in right.items():
        p, fn, _to = pins[name]
        ax.text(bx + bw - 0.1, y, f"{fn}  {p}", ha="right", va="center", fontsize=8, family="monospace")
        dot(ax, bx + bw, y)
    led_p, led_fn, led_to = pins["LED"]
    ax.text(bx + bw / 2, by + 1.45, f"{led_p}: status LED (on board, active low)",
            ha="center", fontsize=8, family="monospace")
    ax.add_patch(Rectangle((bx + bw / 2 - 0.12, by + 0.95), 0.24, 0.24, fc="#2ecc71", ec="black"))
    for label, y, c in (("5V", by + 0.55, col["logic"]), ("3V3", by + 0.95, col["logic"]), ("GND", by + 0.2, col["gnd"])):
        ax.text(bx + 0.1, y, label, ha="left", va="center", fontsize=8, family="monospace", color=c)
        dot(ax, bx, y, c)
    ax.text(bx + bw - 0.1, by + 0.55, "SWD: SWDIO SWCLK GND 3V3\n(ST-Link, make flash)", ha="right",
            va="center", fontsize=7, color="#555")

    # --- the potentiometers (left) ---
    rail3v3_x, gnd_x = 1.0, 0.6
    for i, name in enumerate(["POT_ALPHA", "POT_BETA", "POT_GAMMA"]):
        y = left[name]
        px = 2.6
        ax.add_patch(Rectangle((px - 0.5, y - 0.12), 1.0, 0.24, fc="white", ec="black", lw=1.2))
        ax.annotate("", xy=(px, y + 0.12), xytext=(px, y + 0.42), arrowprops=dict(arrowstyle="->", lw=1.2))
        ax.text(1.15, y - 0.16, f"potentiometer {i} ({name.split('_')[1].lower()}), 10 kOhm", ha="left",
                va="top", fontsize=7.5)
        wire(ax, [(px, y + 0.42), (3.6, y + 0.42), (3.6, y), (bx, y)], col["adc"])
        wire(ax, [(px - 0.5, y), (rail3v3_x, y)], col["logic"])
        wire(ax, [(px + 0.5, y), (px + 0.7, y), (px + 0.7, y - 0.5), (gnd_x, y - 0.5)], col["gnd"])
        dot(ax, rail3v3_x, y, col["logic"])
        dot(ax, gnd_x, y - 0.5, col["gnd"])
    # the foot switch: to GND, pull-up inside the MCU
    sy = left["FOOT_SWITCH"]
    wire(ax, [(bx, sy), (3.2, sy)], col["sig"])
    wire(ax, [(3.2, sy), (2.75, sy + 0.3)], col["sig"], lw=2)
    dot(ax, 3.2, sy)
    dot(ax, 2.7, sy)
    wire(ax, [(2.7, sy), (gnd_x, sy)], col["gnd"])
    dot(ax, gnd_x, sy, col["gnd"])
    ax.text(2.95, sy - 0.2, "foot contact switch (tarsus)\nto GND; pull-up in the MCU,\nlow = contact, debounced 5 ms",
            ha="center", va="top", fontsize=7.5)
    # the 3V3 and GND rails of the sensors
    top = left["POT_ALPHA"] + 0.6
    wire(ax, [(rail3v3_x, left["POT_GAMMA"]), (rail3v3_x, top), (4.4, top), (4.4, by + 0.95), (bx, by + 0.95)],
         col["logic"])
    ax.text(rail3v3_x + 0.1, top + 0.08, "3V3 (logic, from the Blue Pill)", fontsize=7.5, color=col["logic"])
    wire(ax, [(gnd_x, 0.9), (gnd_x, left["POT_ALPHA"] - 0.5)], col["gnd"])

    # --- the CAN transceiver and the bus (top) ---
    tx, ty, tw, th = 9.6, 7.3, 2.5, 1.3
    box(ax, tx, ty, tw, th, "CAN transceiver", "SN65HVD230 or TJA1051/3 (3.3 V)", "#e3f4ef")
    p_rx, _f, _t = pins["CAN_RX"]
    p_tx, _f, _t = pins["CAN_TX"]
    wire(ax, [(bx + bw, right["CAN_RX"]), (9.2, right["CAN_RX"]), (9.2, ty + 0.35), (tx, ty + 0.35)], col["can"])
    wire(ax, [(bx + bw, right["CAN_TX"]), (9.35, right["CAN_TX"]), (9.35, ty + 0.15), (tx, ty + 0.15)], col["can"])
    # the direction of each signal: the transceiver's RXD drives PA11, PA12 drives its TXD
    arrow(ax, (9.2, right["CAN_RX"]), (bx + bw + 0.15, right["CAN_RX"]), col["can"])
    arrow(ax, (9.35 - 0.05, ty + 0.15), (tx - 0.02, ty + 0.15), col["can"])
    ax.text(tx + 0.08, ty + 0.35, f"RXD -> {p_rx}", fontsize=7, va="center")
    ax.text(tx + 0.08, ty + 0.15, f"TXD <- {p_tx}", fontsize=7, va="center")
    ax.text(bx + bw + 0.2, right["CAN_RX"] + 0.08, "received bits", fontsize=6.5, va="bottom",
            color=col["can"])
    ax.text(bx + bw + 0.2, right["CAN_TX"] - 0.08, "sent bits", fontsize=6.5, va="top",
            color=col["can"])
    ax.text(tx + tw - 0.08, ty + 0.25, "3V3, GND\nRs/S to GND", fontsize=7, ha="right", va="center")
    bus_h, bus_l = 9.9, 9.5
    wire(ax, [(0.8, bus_h), (14.2, bus_h)], col["can"], lw=2.2)
    wire(ax, [(0.8, bus_l), (14.2, bus_l)], col["can"], lw=2.2, ls="--")
    ax.text(7.5, bus_h + 0.15, "CAN bus, 500 kbit/s: CANH (solid), CANL (dashed), twisted pair; "
            "the other five legs and the body node on the same two wires", ha="center", fontsize=8.5)
    wire(ax, [(tx + 0.8, ty + th), (tx + 0.8, bus_h)], col["can"])
    wire(ax, [(tx + 1.6, ty + th), (tx + 1.6, bus_l)], col["can"], ls="--")
    dot(ax, tx + 0.8, bus_h, col["can"])
    dot(ax, tx + 1.6, bus_l, col["can"])
    ax.text(tx + 0.85, ty + th + 0.12, "CANH", fontsize=7)
    ax.text(tx + 1.65, ty + th + 0.12, "CANL", fontsize=7)
    for x, where in ((0.8, "first node"), (14.2, "last node")):
        wire(ax, [(x, bus_h), (x, bus_l)], col["can"])
        resistor(ax, x, (bus_h + bus_l) / 2, 0.3, "", vertical=True)
        ax.text(x + (0.22 if x < 7 else -0.22), (bus_h + bus_l) / 2, f"120 ohm\n({where} only)",
                ha="left" if x < 7 else "right", va="center", fontsize=7.5)

    # --- the servos (right) and their own supply ---
    sx, sw, sh = 11.8, 2.6, 0.55
    servo_v_x, servo_g_x = 14.55, 14.8
    for i, name in enumerate(["SERVO_ALPHA", "SERVO_BETA", "SERVO_GAMMA"]):
        y = right[name]
        p, fn, _to = pins[name]
        box(ax, sx, y - sh / 2, sw, sh, f"servo {i} ({name.split('_')[1].lower()})", "", "#fdebd0")
        wire(ax, [(bx + bw, y), (sx, y)], col["sig"])
        ax.text((bx + bw + sx) / 2 + 0.2, y + 0.06, f"signal, 50 Hz, 0.5-2.5 ms ({fn})", fontsize=7,
                ha="center", va="bottom", color=col["sig"])
        wire(ax, [(sx + sw, y + 0.1), (servo_v_x, y + 0.1)], col["servo"])
        wire(ax, [(sx + sw, y - 0.1), (servo_g_x, y - 0.1)], col["gnd"])
        dot(ax, servo_v_x, y + 0.1, col["servo"])
        dot(ax, servo_g_x, y - 0.1, col["gnd"])
    wire(ax, [(servo_v_x, right["SERVO_ALPHA"] + 0.1), (servo_v_x, 1.75)], col["servo"], lw=2)
    wire(ax, [(servo_g_x, right["SERVO_ALPHA"] - 0.1), (servo_g_x, 0.75), (11.6, 0.75)], col["gnd"], lw=2)
    box(ax, 11.2, 1.0, 2.9, 1.15, "servo supply", "5-6 V, 2-3 A per leg, own\nregulator/battery, 1000 uF near servos",
        "#fdebd0")
    wire(ax, [(14.1, 1.75), (servo_v_x, 1.75)], col["servo"], lw=2)
    ax.text(14.2, 1.8, "+", fontsize=9, ha="center", va="bottom", weight="bold")
    ax.text(servo_v_x - 0.05, 2.3, "V+ servo", rotation=90, fontsize=7.5, color=col["servo"], ha="right")
    ax.text(servo_g_x + 0.07, 2.3, "servo GND (return current)", rotation=90, fontsize=7.5,
            color=col["gnd"], ha="left")

    # --- logic supply and the one ground point (bottom) ---
    box(ax, 7.6, -0.55, 3.2, 1.0, "logic supply", "5 V to the Blue Pill 5V pin\n(on-board 3.3 V regulator)",
        "#fadbd8")
    wire(ax, [(9.2, 0.45), (9.2, 1.15), (4.8, 1.15), (4.8, by + 0.55), (bx, by + 0.55)], col["logic"])
    # the logic ground (sensors, Blue Pill, transceiver, logic supply) runs to the one ground
    # point; the servo ground reaches it only through the servo supply's minus terminal
    star_x, star_y = 11.6, 0.75
    wire(ax, [(gnd_x, 0.9), (gnd_x, star_y), (star_x, star_y)], col["gnd"], lw=2)
    wire(ax, [(4.6, star_y), (4.6, by + 0.2), (bx, by + 0.2)], col["gnd"])
    dot(ax, 4.6, star_y, col["gnd"])
    wire(ax, [(8.4, 0.45), (8.4, star_y)], col["gnd"])
    dot(ax, 8.4, star_y, col["gnd"])
    wire(ax, [(star_x, 1.0), (star_x, star_y)], col["gnd"], lw=2)
    ax.text(star_x + 0.08, 0.92, "-", fontsize=12, ha="left", va="center", weight="bold")
    ax.text(13.0, 0.8, "servo GND", fontsize=7.5, ha="center", va="bottom", color=col["gnd"])
    ax.text(10.0, 0.8, "logic GND", fontsize=7.5, ha="center", va="bottom", color=col["gnd"])
    ax.plot([star_x], [star_y], "o", ms=11, mfc="white", mec="black", mew=2.2, zorder=5)
    ax.plot([star_x], [star_y], "o", ms=4, color="black", zorder=6)
    for i, half in enumerate((0.22, 0.14, 0.06)):  # the ground symbol under the point
        y = star_y - 0.2 - 0.08 * i
        ax.plot([star_x - half, star_x + half], [y, y], color="black", lw=1.6)
    ax.plot([star_x, star_x], [star_y, star_y - 0.2], color="black", lw=1.6)
    ax.text(star_x + 0.3, star_y - 0.12, "THE single ground point (at the servo supply's minus):\n"
            "the only place where the servo ground meets the logic and bus grounds", ha="left",
            va="top", fontsize=7.5, weight="bold")
    ax.text(4.4, 0.6, "logic GND (sensors, Blue Pill, transceiver = bus ground, logic supply);\n"
            "servo current never flows through it or the Blue Pill", ha="right", va="top", fontsize=7.5)
    ax.text(0.6, -0.45, f"Pin map from {PINS_H.relative_to(ROOT)} (tools/wiring_diagram.py)", fontsize=7,
            color="#666")
    return fig


def draw(pins, out):
    fig = figure(pins)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "wiring.png"))
    ap.add_argument("--pins", default=str(PINS_H))
    a = ap.parse_args(argv)
    draw(read_pins(a.pins), Path(a.out))
    print(f"wiring_diagram: {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
