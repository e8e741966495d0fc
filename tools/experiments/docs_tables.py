#!/usr/bin/env python3
"""Put the tables and figures of an experiments run into docs/experiments.md, so that the
numbers in the document are the ones the last `make experiments` measured.

    docs_tables.py [--out out/experiments] [--doc docs/experiments.md] [--only NAME,...]

Between the markers `<!-- table:NAME -->` and `<!-- /table:NAME -->` the document gets
OUT/NAME/table.md; every OUT/NAME/NAME.png is copied to docs/img/experiments/NAME.png (the
document links them). A marker whose table is missing is left as it is, and said so.
"""
from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "experiments")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "experiments.md")
    ap.add_argument("--only", help="comma-separated section names (default: every marker)")
    args = ap.parse_args()
    text = args.doc.read_text()
    img = args.doc.parent / "img" / "experiments"
    img.mkdir(parents=True, exist_ok=True)
    names = re.findall(r"<!-- table:([a-z_]+) -->", text)
    if args.only:
        names = [n for n in names if n in args.only.split(",")]
    for name in names:
        table = args.out / name / "table.md"
        if not table.exists():
            print(f"docs_tables: no {table}: section {name} left as it is", file=sys.stderr)
            continue
        body = table.read_text().strip()
        text = re.sub(rf"(<!-- table:{name} -->\n).*?(<!-- /table:{name} -->)",
                      lambda m: m.group(1) + body + "\n" + m.group(2), text, flags=re.S)
        fig = args.out / name / f"{name}.png"
        if fig.exists():
            shutil.copyfile(fig, img / f"{name}.png")
    args.doc.write_text(text)
    print(f"docs_tables: {', '.join(names)} -> {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
