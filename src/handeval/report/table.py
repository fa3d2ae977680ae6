"""The results table of a study: rows of named values, written and read as CSV (units in the headers)."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

# Columns written as integers.
INTEGER_COLUMNS = (
    "count", "goal_count", "stable_seats", "positions", "infeasible", "failed", "patched", "outside", "excluded_elements",
)
TEXT_COLUMNS = ("series", "shape", "flags", "goal", "seat")


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write ``rows`` (dicts with the same keys, in order) to ``path``; floats with 12 significant digits."""
    path = Path(path)
    if not rows:
        path.write_text("")
        return path
    columns = list(rows[0])
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_text(row[c]) for c in columns])
    return path


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.12g}"
    return str(value)


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a table written by :func:`write_csv` (numbers as float or int, text as str)."""
    with Path(path).open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    out = []
    for row in rows:
        parsed: dict[str, Any] = {}
        for key, value in row.items():
            if key in TEXT_COLUMNS:
                parsed[key] = value
            elif key in INTEGER_COLUMNS:
                parsed[key] = int(value)
            else:
                parsed[key] = float(value)
        out.append(parsed)
    return out


def column(rows: Sequence[dict[str, Any]], name: str) -> np.ndarray:
    """One column as an array."""
    return np.array([row[name] for row in rows])


def select(rows: Sequence[dict[str, Any]], **conditions: Any) -> list[dict[str, Any]]:
    """Rows whose values equal every condition (floats compared to 1e-9 relative)."""
    out = []
    for row in rows:
        ok = True
        for key, wanted in conditions.items():
            value = row[key]
            if isinstance(wanted, float) or isinstance(value, float):
                ok = math.isclose(float(value), float(wanted), rel_tol=1e-9, abs_tol=1e-9)
            else:
                ok = value == wanted
            if not ok:
                break
        if ok:
            out.append(row)
    return out
