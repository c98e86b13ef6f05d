"""A tiny GitHub-flavoured Markdown table writer (no ``tabulate`` dependency) and number format."""

from __future__ import annotations

import math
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


def markdown_table(df: pd.DataFrame, index: bool = False, digits: int = 3) -> str:
    """``df`` as a Markdown table; numeric columns right-aligned."""
    frame = df.reset_index() if index else df
    header = [str(c) for c in frame.columns]
    numeric = [pd.api.types.is_numeric_dtype(frame[c]) for c in frame.columns]
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---:" if n else ":---" for n in numeric) + "|",
    ]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(fmt(_py(v), digits) for v in row) + " |")
    return "\n".join(lines) + "\n"


def _py(v: Any) -> Any:
    """numpy scalars to Python scalars so :func:`fmt` sees ``float``/``int``."""
    return v.item() if hasattr(v, "item") and not isinstance(v, str) else v


__all__ = ["fmt", "markdown_table"]
