"""Finding the ``result.json`` files of runs and sweeps (no pandas or plotting: the command line
checks its arguments with it before the plotting and statistics stack is imported)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from metaopt.errors import MetaoptError
from metaopt.record import RESULT_FILE


def find_result_files(dirs: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """Every ``result.json`` under the given directories (recursively), sorted.

    Raises :class:`MetaoptError` when a directory does not exist or holds no result file.
    """
    files: list[Path] = []
    for d in dirs:
        p = Path(d)
        if not p.is_dir():
            raise MetaoptError(f"{str(p)!r} is not a directory; give the sweep or run directory that holds result.json")
        found = sorted(p.rglob(RESULT_FILE))
        if not found:
            raise MetaoptError(f"no {RESULT_FILE} found under {str(p)!r}; is this a metaopt run or sweep directory?")
        files.extend(found)
    return sorted({f.resolve() for f in files})


__all__ = ["RESULT_FILE", "find_result_files"]
