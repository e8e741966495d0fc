#!/usr/bin/env python3
"""Generate the C codec of walknet.dbc with the pinned cantools, without floating point.

cantools generate_c_source --no-floating-point-numbers still writes the helpers
*_is_in_phys_range(double). The firmware core poisons float and double, so this script
removes those helpers (declaration with its comment, and definition) and then refuses to
finish if the words float or double remain anywhere in the generated code. The integer
*_is_in_range(raw) checks, made from the DBC's [min|max], stay: the node uses them.

Usage: gen_codec.py DBC OUTDIR   -> OUTDIR/walknet_dbc.h, OUTDIR/walknet_dbc.c
"""
import re
import subprocess
import sys
from pathlib import Path

NAME = "walknet_dbc"


def strip_phys_range(text):
    # header: doc comment followed by the declaration
    text = re.sub(r"/\*\*(?:(?!\*/).)*?\*/\s*bool \w+_is_in_phys_range\(double value\);\n\n?",
                  "", text, flags=re.S)
    # source: the definitions
    text = re.sub(r"bool \w+_is_in_phys_range\(double value\)\n\{\n.*?\n\}\n\n?", "", text, flags=re.S)
    return text


def main(argv):
    dbc, outdir = Path(argv[1]), Path(argv[2])
    outdir.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "cantools", "generate_c_source",
                    "--no-floating-point-numbers", "--database-name", NAME,
                    "-o", str(outdir), str(dbc)], check=True, stdout=subprocess.DEVNULL)
    for ext in ("h", "c"):
        path = outdir / f"{NAME}.{ext}"
        text = strip_phys_range(path.read_text())
        if re.search(r"\b(double|float)\b", text):
            sys.exit(f"gen_codec: floating point left in {path}")
        path.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
