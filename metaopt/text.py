"""How a value reads inside a message: one helper shared by the command line's checks and the problems."""

from __future__ import annotations

from typing import Any


def shown(value: Any) -> str:
    """A value as a message shows it: numpy scalars as plain numbers (``np.int64(2)`` is 2)."""
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", None) == 0:
        value = value.item()
    return repr(value)


__all__ = ["shown"]
