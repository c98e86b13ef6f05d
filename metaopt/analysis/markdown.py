"""A tiny GitHub-flavoured Markdown table writer (no ``tabulate`` dependency) and number formats.

Every numeric column of a table is written in ONE format, chosen from all its values by
:func:`column_format`: integers when every value is a whole number below 1e6 (evaluation
counts), fixed-point when all values lie in [0.01, 1e4) within a factor of 100 of each other
(ranks, rates), with 3 significant digits for the smallest, else scientific with 3 significant
digits (``1.02e+03``; errors that span decades). ``inf`` and missing values (``-``) are
written as such.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

import pandas as pd


def fmt(v: Any, digits: int = 3) -> str:
    """Compact cell text: floats to ``digits`` significant digits, ``inf``, ``-`` for missing."""
    if v is None or (isinstance(v, float) and math.isnan(v)) or v is pd.NA:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if v.is_integer() and abs(v) < 1e6:  # evaluation counts, budgets
            return str(int(v))
        return f"{v:.{digits}g}"
    return str(v).replace("|", "\\|")


def _special(v: Any) -> str | None:
    if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return None


def column_format(values: Iterable[Any], digits: int = 3) -> Callable[[Any], str]:
    """One formatter for all the numbers of a column (see the module docstring)."""
    vals = [float(v) for v in map(_py, values) if isinstance(v, int | float) and not isinstance(v, bool)]
    finite = [v for v in vals if math.isfinite(v)]
    if all(v.is_integer() and abs(v) < 1e6 for v in finite):

        def as_int(v: Any) -> str:
            v = _py(v)
            return _special(v) or (str(int(v)) if isinstance(v, int | float) and not isinstance(v, bool) else fmt(v))

        return as_int
    mags = [abs(v) for v in finite if v != 0]
    if mags and min(mags) >= 0.01 and max(mags) < 1e4 and max(mags) < 100 * min(mags):
        decimals = max(0, digits - 1 - math.floor(math.log10(min(mags))))
        spec = f".{decimals}f"
    else:
        spec = f".{digits - 1}e"

    def as_float(v: Any) -> str:
        v = _py(v)
        if isinstance(v, int | float) and not isinstance(v, bool):
            return _special(float(v)) or format(float(v), spec)
        return fmt(v)

    return as_float


def format_columns(df: pd.DataFrame, digits: int = 3) -> pd.DataFrame:
    """``df`` with every numeric column turned into text by its :func:`column_format`."""
    out = df.copy()
    for c in out.columns:
        if pd.api.types.is_numeric_dtype(out[c]) and not pd.api.types.is_bool_dtype(out[c]):
            f = column_format(out[c], digits)
            out[c] = [f(v) for v in out[c]]
    return out


def markdown_table(df: pd.DataFrame, index: bool = False, digits: int = 3) -> str:
    """``df`` as a Markdown table; numeric columns right-aligned, each in one number format."""
    frame = df.reset_index() if index else df
    header = [str(c) for c in frame.columns]
    numeric = [pd.api.types.is_numeric_dtype(frame[c]) for c in frame.columns]
    formats = [column_format(frame[c], digits) if n else None for c, n in zip(frame.columns, numeric, strict=True)]
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---:" if n else ":---" for n in numeric) + "|",
    ]
    for row in frame.itertuples(index=False):
        cells = [f(v) if f is not None else fmt(_py(v), digits) for f, v in zip(formats, row, strict=True)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _py(v: Any) -> Any:
    """numpy scalars to Python scalars so :func:`fmt` sees ``float``/``int``."""
    return v.item() if hasattr(v, "item") and not isinstance(v, str) else v


__all__ = ["column_format", "fmt", "format_columns", "markdown_table"]
