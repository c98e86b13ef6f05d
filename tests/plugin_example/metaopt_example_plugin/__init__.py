"""Example third-party plugin: one optimiser (registered by its entry point's name) and
one problem (registered by decorator when the entry point imports this module)."""

import numpy as np

from metaopt import Optimizer, Problem, register_problem


class CoordinateSearch(Optimizer):
    """Tries +-step along every axis around the best point; halves the step on failure."""

    def __init__(self, step: float = 0.25) -> None:
        self.step = step

    def _setup(self) -> None:
        self._best_x = self.rng.uniform(self.lower, self.upper)
        self._best_f = np.inf
        self._h = self.step * (self.upper - self.lower)
        self._first = True

    def _ask(self):
        if self._first:
            return self._best_x[None, :]
        moves = np.concatenate([np.diag(self._h), -np.diag(self._h)])
        return np.clip(self._best_x + moves, self.lower, self.upper)

    def _tell(self, X, f):
        i = int(np.argmin(f))
        if f[i] < self._best_f:
            self._best_x, self._best_f = X[i].copy(), float(f[i])
        elif not self._first:
            self._h = self._h / 2
        self._first = False


@register_problem("example_quadratic")
class Quadratic(Problem):
    """Sum of (x_i - i)^2 on [-10, 10]^dim."""

    def __init__(self, dim: int = 4) -> None:
        super().__init__(np.full(dim, -10.0), np.full(dim, 10.0), x_opt=np.arange(dim, dtype=float), f_opt=0.0)

    def _evaluate(self, X):
        return np.sum((X - np.arange(self.dim)) ** 2, axis=1)
