"""Scaled HOD: the annealed HOD with a population sized so that the schedule has enough generations.

This is **not** the seed paper's HOD (that is :mod:`metaopt.optimizers.hod`, kept as
published). The dynamics are :mod:`metaopt.optimizers.hod_annealed`'s (the paper's Eq.
21-22, synchronous update, elitism, clipping; the noise ``S_t phi_i (upper_k - lower_k)``
with ``S_t`` decaying geometrically from ``strength`` to ``strength_end`` over the
budget's generations). Only the population size changes: by default it is tied to the
budget, hence to the dimension under COCO's convention of a budget per dimension::

    n = clip(budget // min_generations, min_popsize, 50)     (50 without a budget)
    T = ceil(budget / n)  generations,  T >= min_generations while n > min_popsize

Why: the annealed noise falls by the factor ``S_end / S_0`` (2e7 by default) over the
``T`` generations the budget allows, and the society follows the schedule only if it falls
slowly enough per generation. With 50 individuals and a budget of 1,000 x dim that is
``T = 20 dim``: 600 generations at 30-D (shifted Sphere to 1.6e-14) but 200 at 10-D, where
the noise falls 3x faster than the society converges (Sphere stalls at 1.0: the early
collapse of ``hod_annealed`` at 10-D). Measured on shifted Sphere, 1,000 x dim
evaluations, 3 seeds: 10-D with 20 individuals (500 generations) 1.5e-15 ... 2.9e-15,
20-D with 40 (500) 5e-15 ... 1e-14, 40-D with 50 (800) 2.3e-14 ... 3e-14, but 40-D with 80
(500) 5e-6 ... 0.05 and 30-D Ackley with 60 (500) failing where 50 (600) converges: about
600 generations are needed, whatever the dimension. ``hod_adaptive`` (selection, spread-
following noise) does not get there by a smaller population: with 10-20 individuals it
stalls at 1e-5 on 30-D Sphere (instead of 0.72 with 50), so the annealed rule is kept.

Between ``min_popsize`` and 50 individuals, the population is ``budget / 600``: 17 at
10-D, 33 at 20-D, 50 from 30-D on for 1,000 x dim evaluations. Below ``min_popsize`` it
is not reduced further (a society of a few individuals has little social influence
left), so very small budgets get fewer generations. An explicit ``popsize`` overrides the
rule.

Defaults as ``hod_annealed``: ``strength = 0.2``, ``strength_end = 1e-8``, ``tau = 0.25``;
``min_generations = 600``, ``min_popsize = 10``.
"""

from __future__ import annotations

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.optimizers.hod_annealed import HODAnnealed
from metaopt.registry import register_optimizer

MAX_POPSIZE = 50
"""The population the rule never exceeds (``hod``'s and ``hod_annealed``'s default)."""


def scaled_popsize(budget: int | None, min_generations: int, min_popsize: int) -> int:
    """``clip(budget // min_generations, min_popsize, 50)``; 50 without a budget."""
    if budget is None:
        return MAX_POPSIZE
    return int(min(max(int(budget) // int(min_generations), int(min_popsize)), MAX_POPSIZE))


def _is_int(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | np.integer)


@register_optimizer("hod_scaled")
class HODScaled(HODAnnealed):
    """:class:`~metaopt.optimizers.hod_annealed.HODAnnealed` with a population tied to the budget.

    Parameters
    ----------
    popsize
        Number of individuals ``n`` (at least 2); ``None`` (default) sizes it from the
        budget by :func:`scaled_popsize`.
    strength
        ``S_0``: the noise at the first generation, as a fraction of the box width.
    strength_end
        ``S_end``: the noise at the last generation the budget allows.
    tau
        Width of the rank-gap kernel ``exp(-|q_i - q_j| / tau)`` (rank positions in ``[0, 1]``).
    min_generations
        The number of generations the automatic population size leaves the schedule.
    min_popsize
        The smallest population the automatic rule chooses.

    Run state after :meth:`setup`: as ``hod_annealed``, plus ``n`` (the population used).
    """

    def __init__(
        self,
        popsize: int | None = None,
        strength: float = 0.2,
        strength_end: float = 1e-8,
        tau: float = 0.25,
        min_generations: int = 600,
        min_popsize: int = 10,
    ) -> None:
        super().__init__(popsize=popsize, strength=strength, strength_end=strength_end, tau=tau)  # type: ignore[arg-type]
        self.min_generations = min_generations
        self.min_popsize = min_popsize

    def _setup(self) -> None:
        if not (_is_int(self.min_generations) and self.min_generations >= 1):
            raise MetaoptError(f"hod_scaled: min_generations must be a positive integer, got {self.min_generations!r}")
        if not (_is_int(self.min_popsize) and 2 <= self.min_popsize <= MAX_POPSIZE):
            raise MetaoptError(
                f"hod_scaled: min_popsize must be an integer from 2 to {MAX_POPSIZE}, got {self.min_popsize!r}"
            )
        self.n: int
        if self.popsize is None:
            self.n = scaled_popsize(self.budget, int(self.min_generations), int(self.min_popsize))
        elif _is_int(self.popsize) and self.popsize >= 2:
            self.n = int(self.popsize)
        else:
            raise MetaoptError(
                f"hod_scaled: popsize must be None (sized from the budget) or an integer >= 2, got {self.popsize!r}"
            )
        if not (self.strength > 0 and self.strength_end > 0):
            raise MetaoptError(
                f"hod_scaled: strength and strength_end must be positive, got {self.strength!r}, {self.strength_end!r}"
            )
        if not self.tau > 0:
            raise MetaoptError(f"hod_scaled: tau must be positive, got {self.tau!r}")
        self._start_society(self.n)
