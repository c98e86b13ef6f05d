"""The :class:`Result` of one run: a frozen, JSON-serialisable record."""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

STOP_REASONS = ("budget", "target", "max_iterations", "stagnation", "time_limit", "callback", "optimizer")


@dataclass(frozen=True, eq=False)
class Result:
    """Outcome of :func:`metaopt.minimize`.

    Attributes
    ----------
    x : (d,) array
        Best point found, in the problem's own coordinates.
    f : float
        Its objective value (``inf`` if no finite value was ever seen).
    params : dict
        ``x`` by parameter name (``x0, x1, ...`` when the problem names none).
    n_evals : int
        Evaluations spent; never more than the budget.
    n_iterations : int
        Completed ask/tell rounds.
    wall_time : float
        Seconds for the whole run.
    eval_time : float
        Seconds spent inside the objective; ``wall_time - eval_time`` is overhead.
    stop_reason : str
        One of ``budget, target, max_iterations, stagnation, time_limit, callback, optimizer``.
    history : (n_evals,) array
        Best-so-far value after each evaluation.
    problem, optimizer : str
        Registry names (or class names).
    seed : int
        The run's seed.
    budget : int
        The evaluation budget the run was given.
    f_opt : float or None
        The problem's known optimum, if any.
    notes : tuple of str
        What a user should know about how the result was reached (e.g. what a polish minimised).
    """

    x: np.ndarray
    f: float
    params: dict[str, float]
    n_evals: int
    n_iterations: int
    wall_time: float
    eval_time: float
    stop_reason: str
    history: np.ndarray = field(repr=False)
    problem: str = ""
    optimizer: str = ""
    seed: int | None = None
    budget: int | None = None
    f_opt: float | None = None
    notes: tuple[str, ...] = ()

    @property
    def error(self) -> float | None:
        """``f - f_opt`` when the optimum is known."""
        return None if self.f_opt is None else self.f - self.f_opt

    def to_dict(self, *, history: bool = True) -> dict[str, Any]:
        """Plain-JSON dict; non-finite floats become ``None``.

        ``history`` is stored as its improvements (:func:`history_improvements`); without
        ``history`` it is left out (a run directory keeps it in ``history.csv``).
        """
        d = asdict(self)
        d["x"] = [float(v) for v in self.x]
        if history:
            evals, values = history_improvements(self.history)
            d["history"] = {
                "evaluation": evals.tolist(),
                "best_f": [_finite_or_none(v) for v in values],
                "n_evals": int(self.history.size),
            }
        else:
            del d["history"]
        d["f"] = _finite_or_none(self.f)
        d["error"] = None if self.error is None else _finite_or_none(self.error)
        d["params"] = {k: float(v) for k, v in self.params.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Result:
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        kw["x"] = np.asarray(kw["x"], dtype=float)
        kw["history"] = history_from_plain(kw["history"])
        kw["f"] = math.inf if kw["f"] is None else float(kw["f"])
        kw["notes"] = tuple(str(n) for n in kw.get("notes") or ())
        return cls(**kw)

    def save_json(self, path: str | os.PathLike[str], **extra: Any) -> None:
        """Write ``{**self.to_dict(), **extra}`` to ``path`` atomically."""
        write_atomic(Path(path), json.dumps({**self.to_dict(), **extra}, indent=2, allow_nan=False))

    def save_history_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``evaluation,best_f`` rows (1-based evaluation count) at each improvement and at the last one.

        :func:`read_history_csv` gives back the best-so-far value after every evaluation.
        """
        evals, values = history_improvements(self.history)
        rows = "\n".join(f"{i},{v!r}" for i, v in zip(evals.tolist(), values.tolist(), strict=True))
        write_atomic(Path(path), "evaluation,best_f\n" + rows + ("\n" if rows else ""))


def history_improvements(history: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The evaluations (1-based) where the best-so-far value changed, and the last one, with their values.

    A best-so-far history is a step function; these points define it, so a run of
    300,000 evaluations that improved 2,000 times stores 2,001 rows, not 300,000.
    """
    h = np.asarray(history, dtype=float)
    if h.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    changed = np.ones(h.size, dtype=bool)
    changed[1:] = h[1:] != h[:-1]
    changed[-1] = True
    idx = np.flatnonzero(changed)
    return idx + 1, h[idx]


def expand_history(evaluations: np.ndarray, values: np.ndarray, n_evals: int) -> np.ndarray:
    """The best-so-far value after every evaluation (n_evals,) from its improvement points."""
    e = np.asarray(evaluations, dtype=np.int64)
    v = np.asarray(values, dtype=float)
    if e.size == 0:
        return np.full(int(n_evals), np.inf)
    if np.any(np.diff(e) <= 0) or e[0] < 1 or e[-1] > n_evals:
        raise ValueError("history evaluations must increase from 1 to at most n_evals")
    counts = np.diff(np.append(e, int(n_evals) + 1))  # each value holds until the next improvement
    head = np.full(int(e[0]) - 1, np.inf)  # before the first row nothing finite was seen
    return np.concatenate([head, np.repeat(v, counts)])


def history_from_plain(h: Any) -> np.ndarray:
    """A full history from its JSON form: improvements ``{evaluation, best_f, n_evals}`` or a full list."""
    if isinstance(h, dict):
        values = [np.inf if v is None else float(v) for v in h["best_f"]]
        return expand_history(np.asarray(h["evaluation"]), np.asarray(values), int(h["n_evals"]))
    return np.array([np.inf if v is None else v for v in h], dtype=float)


def read_history_csv(path: str | os.PathLike[str], n_evals: int | None = None) -> np.ndarray:
    """The best-so-far history from a ``history.csv`` (improvement rows, or one row per evaluation)."""
    rows = [line.split(",") for line in Path(path).read_text().splitlines()[1:] if line.strip()]
    evals = np.array([int(r[0]) for r in rows], dtype=np.int64)
    values = np.array([float(r[1]) for r in rows])
    n = int(evals[-1]) if n_evals is None and evals.size else int(n_evals or 0)
    return expand_history(evals, values, n)


def _finite_or_none(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` via a temporary file and a rename: never half-written.

    The file is flushed to disk before the rename and the directory after it, so a crash leaves
    the old file or the new one. A kill in between leaves a ``.<name>.*.tmp``, which the next job
    in that directory removes (:func:`metaopt.job.clean_stale_temporaries`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; results are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def _fsync_dir(directory: Path) -> None:
    """Make a rename in ``directory`` durable (not possible on every platform and file system)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
