"""The reference of issue 22's run-loop rows: a bare 20-line numpy PSO, and the timing of a run against it.

``bare_pso`` is the algorithm of ``optimizer=pso`` (global best, inertia 0.9 -> 0.4 over the
run, c1 = c2 = 2, velocity clamp 0.2 of the box width, clipped at the walls with the velocity
zeroed) with nothing else: no budget books, no history, no checks, no unit-cube map. It is
what a user would write by hand; the framework's cost per evaluation is measured against it.

``bare_hod`` is the same for ``optimizer=hod`` (the seed paper's Eq. 21-23, full topology,
elitism, clipped at the walls), written the quick way: numpy's ``exp``, a BLAS product for
Eq. 22, scipy's ``cdist``. Its time against ``bare_pso`` is what HOD's own arithmetic costs
(``O(n^2 d)`` per generation against PSO's ``O(n d)``), before any framework or the
CPU-independent kernels of ``metaopt.optimizers.hod``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from metaopt import FunctionProblem, minimize
from metaopt.optimizer import Optimizer

DIM, POPSIZE, BUDGET = 10, 50, 50_000
LOWER, UPPER = np.full(DIM, -5.12), np.full(DIM, 5.12)


def sphere(X: np.ndarray) -> np.ndarray:
    """Vectorised sphere ``(n, d) -> (n,)``: as cheap as an objective gets, so the loop's cost shows."""
    return np.einsum("ij,ij->i", X, X)


def bare_pso(n: int = POPSIZE, budget: int = BUDGET, seed: int = 0) -> float:
    """The best value of a plain global-best PSO on the 10-D sphere (``budget // n`` generations)."""
    rng = np.random.default_rng(seed)
    lo, hi, iters = LOWER, UPPER, budget // n
    vmax = 0.2 * (hi - lo)
    x = rng.uniform(lo, hi, (n, DIM))
    v = np.zeros((n, DIM))
    pbest, pbest_f = x.copy(), np.full(n, np.inf)
    for t in range(iters):
        f = sphere(x)
        better = f <= pbest_f
        pbest[better], pbest_f[better] = x[better], f[better]
        g = pbest[np.argmin(pbest_f)]
        w = 0.9 - 0.5 * t / max(iters - 2, 1)
        v = w * v + 2.0 * rng.random((n, DIM)) * (pbest - x) + 2.0 * rng.random((n, DIM)) * (g - x)
        np.clip(v, -vmax, vmax, out=v)
        x = x + v
        out = (x < lo) | (x > hi)
        np.clip(x, lo, hi, out=x)
        v[out] = 0.0
    return float(pbest_f.min())


def bare_hod(n: int = POPSIZE, budget: int = BUDGET, seed: int = 0, strength: float = 0.1) -> float:
    """The best value of a plain HOD (seed paper Eq. 21-23) on the 10-D sphere (``budget // n`` generations)."""
    from scipy.spatial.distance import cdist

    rng = np.random.default_rng(seed)
    lo, hi, best = LOWER, UPPER, np.inf
    O = rng.uniform(lo, hi, (n, DIM))
    for _ in range(budget // n):
        f = sphere(O)
        best = min(best, float(f.min()))
        inv = np.unique(f, return_inverse=True)[1]
        rank = inv.max() + 1.0 - inv  # dense rank, the best value highest
        d = cdist(O, O)
        W = rank[None, :] / np.where(d > 0.0, d, np.inf)  # Eq. 21 (w_ii = 0)
        drift = (W @ O) / W.sum(axis=1, keepdims=True) - O  # Eq. 22
        sigma = strength * (np.exp(-np.abs(f[:, None] - f[None, :])).sum(axis=1) - 1.0)  # Eq. 23, j != i
        moved = np.clip(O + drift + sigma[:, None] * rng.standard_normal((n, DIM)), lo, hi)
        O = np.where((f > f.min())[:, None], moved, O)  # the best stay
    return best


def bare_seconds(seed: int, bare: Callable[..., float] | None = None) -> float:
    """CPU seconds of one bare PSO run (or of ``bare``, e.g. :func:`bare_hod`)."""
    t = time.process_time()
    (bare or bare_pso)(seed=seed)
    return time.process_time() - t


def metaopt_seconds(optimizer: Optimizer, seed: int) -> float:
    """CPU seconds of one :func:`metaopt.minimize` run of ``optimizer`` on the same sphere and budget."""
    problem = FunctionProblem(sphere, LOWER, UPPER)
    t = time.process_time()
    res = minimize(problem, optimizer, budget=BUDGET, seed=seed)
    seconds = time.process_time() - t
    assert res.n_evals == BUDGET, res.n_evals
    return seconds
