"""Fixed-budget and fixed-target metrics of best-so-far error histories (pure functions).

Definitions follow COCO (Hansen et al., "COCO: Performance assessment", arXiv:1605.03560,
2016, Sec. 3-4) and the HOD paper's tables (error at 1 %, 10 % and 100 % of the budget):

* the *error* of a run after ``t`` evaluations is ``e(t) = best_f(t) - f_opt``;
* the *runtime* to a target ``dF`` is the first evaluation ``t`` (1-based) with ``e(t) <= dF``,
  ``inf`` when the run never reached it;
* the expected running time is ``ERT = (sum of evaluations of all runs, up to the target for
  the successful ones and all of them for the unsuccessful ones) / (number of successful runs)``
  (COCO eq. 3, equivalent to the aRT of the COCO documentation), ``inf`` without successes.

A history is a ``(n,)`` float array of best-so-far errors after each evaluation, ``inf`` where
no finite value had been seen yet. Runs that stopped early (target reached, stagnation) keep
their last value for the rest of the budget: the best-so-far cannot get worse.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

DEFAULT_FRACTIONS = (0.01, 0.1, 1.0)
"""Budget fractions of the fixed-budget tables (the HOD paper's 1 %, 10 %, 100 %)."""

DEFAULT_TARGETS = (1e2, 1e1, 1e0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
"""Target errors ``dF`` of the fixed-target view: ``f_opt + dF`` for dF = 1e2 ... 1e-8 (COCO)."""


def checkpoints(budget: int, fractions: Sequence[float] = DEFAULT_FRACTIONS) -> np.ndarray:
    """Evaluation counts ``(k,)`` at the given fractions of ``budget``: ``max(1, ceil(p * budget))``."""
    p = np.asarray(fractions, dtype=float)
    if np.any(p <= 0) or np.any(p > 1):
        raise ValueError(f"budget fractions must lie in (0, 1], got {list(fractions)}")
    # round first so that 0.1 * 1000 = 100.00000000000001 does not become 101
    return np.maximum(1, np.ceil(np.round(p * budget, 9))).astype(int)


def error_at(history: ArrayLike, evaluations: ArrayLike) -> np.ndarray:
    """Best-so-far error ``(k,)`` after each of the given 1-based evaluation counts.

    Past the end of the history (early stop) the last value holds; an empty history gives ``nan``.
    """
    h = np.asarray(history, dtype=float)
    t = np.asarray(evaluations, dtype=int)
    if h.size == 0:
        return np.full(t.shape, np.nan)
    return h[np.clip(t, 1, h.size) - 1]


def runtimes(history: ArrayLike, targets: ArrayLike) -> np.ndarray:
    """First evaluation (1-based) at which the error is ``<= target``, per target ``(k,)``; ``inf`` if never.

    Vectorised over targets with ``searchsorted`` on the non-increasing history.
    """
    h = np.asarray(history, dtype=float)
    tg = np.asarray(targets, dtype=float)
    if h.size == 0:
        return np.full(tg.shape, np.inf)
    # -h is non-decreasing; the first index where -h >= -target is the first hit
    idx = np.searchsorted(-h, -tg, side="left")
    return np.where(idx < h.size, idx + 1, np.inf).astype(float)


def success_rate(rt: ArrayLike) -> float:
    """Fraction of runs with a finite runtime; ``nan`` for no runs."""
    rt = np.asarray(rt, dtype=float)
    return float(np.isfinite(rt).mean()) if rt.size else float("nan")


def ert(rt: ArrayLike, n_evals: ArrayLike) -> float:
    """Expected running time (COCO): evaluations of all runs / successful runs.

    Parameters
    ----------
    rt : (n_runs,) array
        Runtime of each run to the target (evaluations, ``inf`` when not reached).
    n_evals : (n_runs,) array
        Evaluations each run spent in total (counted in full for unsuccessful runs).
    """
    rt = np.asarray(rt, dtype=float)
    n = np.asarray(n_evals, dtype=float)
    ok = np.isfinite(rt)
    if not ok.any():
        return float("inf")
    return float((np.where(ok, rt, n)).sum() / ok.sum())


def summary(values: ArrayLike) -> dict[str, float]:
    """Best, worst, mean, median and std (ddof=1, as the HOD paper's tables) of ``(n,)`` values.

    ``nan`` entries (missing runs) are ignored; ``inf`` entries (no finite value) count.
    """
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return dict.fromkeys(("best", "worst", "mean", "median", "std"), float("nan"))
    with np.errstate(invalid="ignore"):
        std = float(np.std(v, ddof=1)) if v.size > 1 else 0.0
    return {
        "best": float(v.min()),
        "worst": float(v.max()),
        "mean": float(v.mean()),
        "median": float(np.median(v)),
        "std": std,
    }


def ecdf_of_runtimes(rt: ArrayLike, grid: ArrayLike) -> np.ndarray:
    """Fraction of the ``(run, target)`` pairs in ``rt`` (any shape) solved within each budget of ``grid`` ``(g,)``."""
    r = np.sort(np.asarray(rt, dtype=float).ravel())
    if r.size == 0:
        return np.full(np.shape(grid), np.nan)
    return np.searchsorted(r, np.asarray(grid, dtype=float), side="right") / r.size


__all__ = [
    "DEFAULT_FRACTIONS",
    "DEFAULT_TARGETS",
    "checkpoints",
    "ecdf_of_runtimes",
    "error_at",
    "ert",
    "runtimes",
    "success_rate",
    "summary",
]
