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

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict; non-finite floats become ``None``."""
        d = asdict(self)
        d["x"] = [float(v) for v in self.x]
        d["history"] = [_finite_or_none(v) for v in self.history]
        d["f"] = _finite_or_none(self.f)
        d["error"] = None if self.error is None else _finite_or_none(self.error)
        d["params"] = {k: float(v) for k, v in self.params.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Result:
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        kw["x"] = np.asarray(kw["x"], dtype=float)
        kw["history"] = np.array([np.inf if v is None else v for v in kw["history"]], dtype=float)
        kw["f"] = math.inf if kw["f"] is None else float(kw["f"])
        kw["notes"] = tuple(str(n) for n in kw.get("notes") or ())
        return cls(**kw)

    def save_json(self, path: str | os.PathLike[str], **extra: Any) -> None:
        """Write ``{**self.to_dict(), **extra}`` to ``path`` atomically."""
        write_atomic(Path(path), json.dumps({**self.to_dict(), **extra}, indent=2, allow_nan=False))

    def save_history_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``evaluation,best_f`` rows (1-based evaluation count) atomically."""
        rows = "\n".join(f"{i},{v!r}" for i, v in enumerate(self.history.tolist(), start=1))
        write_atomic(Path(path), "evaluation,best_f\n" + rows + ("\n" if rows else ""))


def _finite_or_none(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and a rename: never half-written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; results are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
