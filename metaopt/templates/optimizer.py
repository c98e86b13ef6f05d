"""my_opt: a metaopt optimizer plugin, written by ``python -m metaopt new-optimizer my_opt``.

From this directory:
  python -m metaopt check my_opt:MyOpt                           the conformance checks, what passed
  pip install -e .                                              registers it (pyproject.toml's entry point)
  python -m metaopt problem=sphere optimizer=my_opt optimizer.step=0.1    runs it, no YAML file needed

Replace the search below with yours; keep the three methods' contracts (metaopt/optimizer.py says them).
"""

from __future__ import annotations

import numpy as np

from metaopt import Optimizer
from metaopt.errors import MetaoptError


class MyOpt(Optimizer):
    """A (1, popsize) search: Gaussian steps around the best point so far, a fraction of the box wide."""

    def __init__(self, popsize: int = 10, step: float = 0.2) -> None:
        # hyperparameters: typed keywords with defaults, stored unchanged under their own names and nothing
        # else (no super().__init__() needed: the base class has no constructor; run state goes in _setup)
        self.popsize = popsize
        self.step = step

    def _setup(self) -> None:
        # set before this: self.lower, self.upper, self.dim, self.rng (the only randomness), self.budget, self.x0
        if self.popsize < 1 or not 0 < self.step <= 1:
            raise MetaoptError(f"my_opt needs popsize >= 1 and 0 < step <= 1, got {self.popsize} and {self.step}")
        self.center = self.x0 if self.x0 is not None else self.rng.uniform(self.lower, self.upper)
        self.center_f = np.inf

    def _ask(self) -> np.ndarray:
        # the next points, shape (k, d), inside [self.lower, self.upper]
        width = self.step * (self.upper - self.lower)
        X = self.center + width * self.rng.standard_normal((self.popsize, self.dim))
        return np.clip(X, self.lower, self.upper)

    def _tell(self, X: np.ndarray, f: np.ndarray) -> None:
        # f[i] is the value of X[i] (NaN and inf arrive as +inf); the best-so-far is the run loop's to keep
        i = int(np.argmin(f))
        if f[i] < self.center_f:
            self.center, self.center_f = X[i].copy(), float(f[i])
