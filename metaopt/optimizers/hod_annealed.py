"""Annealed HOD: the paper's HOD with a disintegrating force that decays over the budget.

This is **not** the seed paper's HOD (that is :mod:`metaopt.optimizers.hod`, kept as
published). Everything is the paper's (Eq. 21-22, synchronous update, elitism, clipping)
except the noise of Eq. 23::

    SR_j    = dense rank of f, best = highest number, worst = 1              (paper)
    w_ij    = SR_j / d_ij,   d_ij = ||O_i - O_j||                              (Eq. 21, paper)
    dO_i    = sum_j (O_j - O_i) w_ij / sum_j w_ij + xi_i,   j != i            (Eq. 22, paper)
    q_i     = (SR_i - 1) / (max SR - 1)  in [0, 1]                             (rank position)
    phi_i   = mean_{j != i} exp(-|q_i - q_j| / tau)                            (rank-gap consensus)
    S_t     = S_0 (S_end / S_0)^(t / (T - 1)),  t = 0 ... T - 1 generations    (schedule)
    xi_ik   ~ N(0, sigma_ik^2),   sigma_ik = S_t phi_i (upper_k - lower_k)     (replaces Eq. 23)

``T`` is the number of generations the budget allows
(:func:`metaopt.optimizer.iterations_for_budget`, 1000 without a budget); after it
``S_t`` stays at ``S_end``.

What it changes from the paper and why:

* **A decaying strength.** The paper's ``sigma_i = S sum_j exp(-|f_i - f_j|)`` grows to
  ``S (n - 1)`` as the society agrees: the noise is largest when the population has
  converged, and the precision is set by ``S``. A geometric schedule (as the temperature
  of simulated annealing, or PSO's decreasing inertia of Eq. 19 in the same paper) lets
  the society explore at the start and settle at the end of the budget. A prototype
  (the paper's Eq. 23 with ``S`` decayed from 0.01 to 1e-6) took shifted 10-D Sphere
  from a median 3.27 to 5.7e-7.
* **Rank gaps instead of fitness gaps**, so ``S`` need not be re-tuned to the scale of
  ``f`` (see :mod:`metaopt.optimizers.hod_adaptive`); the noise is a fraction of the box
  width per dimension, so it does not depend on the coordinates' units either.

Unlike :mod:`metaopt.optimizers.hod_adaptive` it keeps the paper's dynamics (no
selection, every non-best opinion moves every generation), so it shows what the noise
alone changes; its precision is bounded by ``S_end`` and the budget.

Defaults: ``popsize = 50``, ``strength = 0.2`` (``S_0``), ``strength_end = 1e-8``,
``tau = 0.25``.
"""

from __future__ import annotations

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer, iterations_for_budget
from metaopt.optimizers.hod import (
    influence_weights,
    moving_mask,
    opinion_distances,
    opinion_drift,
    opinion_update,
    social_rank,
)
from metaopt.optimizers.hod_adaptive import rank_gap_consensus, rank_positions
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray


def geometric_schedule(t: int, generations: int, start: float, end: float) -> float:
    """``start (end / start)^(t / (generations - 1))`` for ``t`` in ``0 ... generations - 1``, then ``end``."""
    if generations <= 1:
        return end
    frac = min(max(t, 0), generations - 1) / (generations - 1)
    return float(start * (end / start) ** frac)


@register_optimizer("hod_annealed")
class HODAnnealed(Optimizer):
    """The paper's HOD with a geometrically decaying, rank-gap-based disintegrating force.

    Parameters
    ----------
    popsize
        Number of individuals ``n`` (at least 2).
    strength
        ``S_0``: the noise at the first generation, as a fraction of the box width.
    strength_end
        ``S_end``: the noise at the last generation the budget allows.
    tau
        Width of the rank-gap kernel ``exp(-|q_i - q_j| / tau)`` (rank positions in ``[0, 1]``).

    Run state after :meth:`setup`: ``O`` ``(n, d)`` opinions, ``generations`` (``T``),
    ``generation`` (``t``), after each tell ``S`` and ``sigma`` ``(n, d)``.
    """

    def __init__(
        self,
        popsize: int = 50,
        strength: float = 0.2,
        strength_end: float = 1e-8,
        tau: float = 0.25,
    ) -> None:
        self.popsize = popsize
        self.strength = strength
        self.strength_end = strength_end
        self.tau = tau

    def _setup(self) -> None:
        n = self.popsize
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise MetaoptError(f"hod_annealed: popsize must be an integer of at least 2, got {n!r}")
        if not (self.strength > 0 and self.strength_end > 0):
            raise MetaoptError(
                "hod_annealed: strength and strength_end must be positive, "
                f"got {self.strength!r}, {self.strength_end!r}"
            )
        if not self.tau > 0:
            raise MetaoptError(f"hod_annealed: tau must be positive, got {self.tau!r}")
        self._start_society(int(n))

    def _start_society(self, n: int) -> None:
        """The initial society of ``n`` individuals and the schedule's length."""
        self._neighbours = ~np.eye(n, dtype=bool)
        self._width = self.upper - self.lower
        self.generations = iterations_for_budget(self.budget, n)
        self.generation = 0
        self.O = self.rng.uniform(self.lower, self.upper, size=(n, self.dim))  # opinions O_i(0)
        if self.x0 is not None:
            self.O[0] = self.x0
        self.S = float(self.strength)
        self.sigma = np.zeros((n, self.dim))

    def _ask(self) -> FloatArray:
        return self.O.copy()  # a caller that edits the array cannot corrupt the society

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        rank = social_rank(f)  # SR_j
        W = influence_weights(rank, opinion_distances(X), self._neighbours)  # Eq. 21
        self.S = geometric_schedule(self.generation, self.generations, float(self.strength), float(self.strength_end))
        self.generation += 1
        phi = rank_gap_consensus(rank_positions(rank), float(self.tau))
        self.sigma = self.S * phi[:, None] * self._width[None, :]
        z = self.rng.standard_normal(X.shape)
        # opinion_update scales z by a per-individual sigma: pass sigma * z with unit sigma
        self.O = opinion_update(
            X, opinion_drift(X, W), np.ones(len(X)), self.sigma * z, moving_mask(f), self.lower, self.upper
        )
