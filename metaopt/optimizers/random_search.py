"""Uniform random search: the floor every optimiser must beat."""

from __future__ import annotations

import numpy as np

from metaopt.optimizer import Optimizer, check_popsize
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray


@register_optimizer("random_search")
class RandomSearch(Optimizer):
    """Independent uniform samples in the box, ``popsize`` per ask."""

    def __init__(self, popsize: int = 50) -> None:
        self.popsize = popsize

    def _setup(self) -> None:
        check_popsize(self)
        # the same bounds in every dimension (the unit cube) as two numbers: the same draws, without
        # broadcasting the bound arrays on every ask
        same = bool(np.all(self.lower == self.lower[0]) and np.all(self.upper == self.upper[0]))
        self._low: float | FloatArray = float(self.lower[0]) if same else self.lower
        self._high: float | FloatArray = float(self.upper[0]) if same else self.upper

    def _ask(self) -> FloatArray:
        return self.rng.uniform(self._low, self._high, size=(self.popsize, self.dim))

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        pass
