"""The files a run writes: trace.csv (one row per leg per control tick) and summary.json.

Both are written with fixed column order and fixed number formatting so that the same run
gives byte-identical files (the reproducibility check of issue 4 compares bytes).

trace.csv columns (TRACE_COLUMNS, in this order; units in the names):
    t_s, leg (L1..R3), swing (0/1), ground_contact (0/1), foot_x_m, foot_z_m (tarsus relative
    to the hip, body frame), pep_m, aep_m, body_x_m, body_z_m, body_pitch_rad (world),
    q0_rad, q1_rad, q2_rad (measured joint angles), q0_target_rad, q1_target_rad, q2_target_rad.
Floats are written with 6 decimals (1 um, 1 urad, 1 us), integers as integers, NaN as "nan";
"-0.000000" is written as "0.000000" so that the sign of a rounded zero cannot differ between runs.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")

TRACE_COLUMNS = (
    "t_s", "leg", "swing", "ground_contact",
    "foot_x_m", "foot_z_m", "pep_m", "aep_m",
    "body_x_m", "body_z_m", "body_pitch_rad",
    "q0_rad", "q1_rad", "q2_rad",
    "q0_target_rad", "q1_target_rad", "q2_target_rad",
)
# Columns that hold 0/1 flags or names rather than measurements.
INT_COLUMNS = frozenset({"swing", "ground_contact"})
STR_COLUMNS = frozenset({"leg"})
FLOAT_DECIMALS = 6


def format_float(x: float, decimals: int = FLOAT_DECIMALS) -> str:
    """Fixed-point text of x; NaN -> 'nan', infinities -> 'inf'/'-inf', never '-0.000...'."""
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    s = f"{x:.{decimals}f}"
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return s


def _format_cell(column: str, value: Any) -> str:
    if column in STR_COLUMNS:
        return str(value)
    if column in INT_COLUMNS:
        return str(int(value))
    return format_float(value)


class TraceWriter:
    """Streaming writer of trace.csv: rows go to disk as they come (long runs stay small in RAM).

    Use as a context manager or call close(). Rows are mappings column -> value; every column
    of `columns` must be present (a missing column is a bug in the caller, so it raises).
    Extra columns can be appended by passing `columns` (the first ones stay TRACE_COLUMNS).
    """

    def __init__(self, path: str | Path, columns: Sequence[str] = TRACE_COLUMNS):
        self.path = Path(path)
        self.columns = tuple(columns)
        self.rows = 0
        # newline="" + explicit "\n": the same bytes on every platform.
        self._f = open(self.path, "w", newline="", encoding="ascii")
        self._w = csv.writer(self._f, lineterminator="\n")
        self._w.writerow(self.columns)

    def write_row(self, row: Mapping[str, Any] | None = None, **fields: Any) -> None:
        data = dict(row or {}, **fields)
        missing = [c for c in self.columns if c not in data]
        if missing:
            raise KeyError(f"trace row lacks columns {missing}")
        self._w.writerow([_format_cell(c, data[c]) for c in self.columns])
        self.rows += 1

    def write_tick(self, t_s: float, rows_by_leg: Mapping[str, Mapping[str, Any]]) -> None:
        """All legs of one control tick, always in the order L1 L2 L3 R1 R2 R3."""
        for leg in LEGS:
            if leg in rows_by_leg:
                self.write_row(rows_by_leg[leg], t_s=t_s, leg=leg)

    def write_block(self, block, legs: Sequence[str] = LEGS) -> None:
        """Many rows at once from a numeric array (rows x columns, in self.columns order,
        the leg column holding an index into `legs`): the same text as write_row, made
        with one format string per row so that a long run is not slowed down by it."""
        fmt_cells = []
        for c in self.columns:
            fmt_cells.append("%s" if c in STR_COLUMNS else "%d" if c in INT_COLUMNS else
                             "%." + str(FLOAT_DECIMALS) + "f")
        fmt = ",".join(fmt_cells)
        leg_col = [i for i, c in enumerate(self.columns) if c in STR_COLUMNS]
        neg0 = "-0." + "0" * FLOAT_DECIMALS  # a rounded negative zero: written as 0.000000
        pos0 = neg0[1:]
        lines = []
        for row in block.tolist():
            for i in leg_col:
                row[i] = legs[int(row[i])]
            line = fmt % tuple(row)
            if neg0 in line:
                line = ",".join(pos0 if c == neg0 else c for c in line.split(","))
            lines.append(line + "\n")
        self._f.write("".join(lines))
        self.rows += len(lines)

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> "TraceWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _jsonable(value: Any, digits: int) -> Any:
    """Plain JSON types with floats rounded to `digits` significant digits; NaN/inf -> None."""
    # numpy scalars and arrays without importing numpy here
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            return None
        r = float(f"{value:.{digits}g}")
        return 0.0 if r == 0.0 else r
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v, digits) for v in value]
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"summary value of type {type(value).__name__} is not JSON-able")


def summary_text(summary: Mapping[str, Any], digits: int = 9) -> str:
    """The exact text write_summary writes: sorted keys, 2-space indent, rounded floats."""
    return json.dumps(_jsonable(summary, digits), sort_keys=True, indent=2, allow_nan=False) + "\n"


def write_summary(path: str | Path, summary: Mapping[str, Any], digits: int = 9) -> Path:
    """Write summary.json (sorted keys, floats to `digits` significant digits, NaN -> null)."""
    path = Path(path)
    path.write_text(summary_text(summary, digits), encoding="ascii")
    return path


def trace_text(rows: Iterable[Mapping[str, Any]], columns: Sequence[str] = TRACE_COLUMNS) -> str:
    """trace.csv content as a string (for tests and small traces)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_format_cell(c, r[c]) for c in columns])
    return buf.getvalue()
