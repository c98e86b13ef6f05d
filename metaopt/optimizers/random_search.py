"""Uniform random search: the floor every optimiser must beat."""

from __future__ import annotations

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

    def _ask(self) -> FloatArray:
        return self.rng.uniform(self.lower, self.upper, size=(self.popsize, self.dim))

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        pass
