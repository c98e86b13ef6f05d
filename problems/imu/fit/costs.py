"""The norm costs of the IMU problems as small strategies: ``paper``, ``squared``, ``moments``.

Each compares the squared norm of the calibrated samples with the reference's square
(``||a_i||^2 - G^2``, G the local gravity or the Earth rate) and says how to average it:

* ``paper``: the seed paper's per-sample fitness ``sqrt(|e_i|)`` (Eq. 9 and 14), mean over
  samples; not a sum of squares, so no residuals (its least-squares form is ``squared``).
* ``squared``: ``mean_i e_i^2``, Tedaldi et al.'s least-squares form.
* ``moments``: the squared cost from precomputed data moments (:mod:`problems.imu.fit.moments`).

A problem looks its cost up once from the option's string (:func:`norm_cost`) and then asks
the object; the option's values and its one-line error are the user-facing config.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from metaopt.errors import check_choice
from metaopt.space import FloatArray


@dataclass(frozen=True)
class NormCost:
    """How squared-norm excesses ``e = ||a||^2 - G^2`` become a cost.

    Attributes
    ----------
    name : str
        The option value (``problem.cost=...``).
    least_squares : bool
        A mean of squares: residuals exist for least-squares solvers.
    from_moments : bool
        Computed from the data moments, O(1) per evaluation in the number of samples.
    """

    name: str
    least_squares: bool
    from_moments: bool = False

    def per_sample(self, excess: FloatArray, out: FloatArray | None = None) -> FloatArray:
        """The per-sample terms of the mean: ``e^2``, or the paper's ``sqrt(|e|)`` (Eq. 9); into ``out`` if given."""
        if self.least_squares:
            return np.multiply(excess, excess, out=out)
        magnitude = np.abs(excess, out=out)
        return np.sqrt(magnitude, out=magnitude)

    def mean(self, n2: FloatArray, G: float) -> FloatArray:
        """Per-candidate cost (n,) from squared norms ``n2`` (n, N) against the reference ``G``."""
        e = n2 - G * G  # a new (n, N) array: the in-place steps below touch nothing of the caller's
        if self.least_squares:
            return np.einsum("ij,ij->i", e, e) / e.shape[1]
        np.abs(e, out=e)
        return np.sqrt(e, out=e).mean(axis=1)  # Eq. 9, mean over samples


PAPER_COST = NormCost("paper", least_squares=False)
SQUARED_COST = NormCost("squared", least_squares=True)
MOMENTS_COST = NormCost("moments", least_squares=True, from_moments=True)
NORM_COSTS = {c.name: c for c in (PAPER_COST, SQUARED_COST, MOMENTS_COST)}


def norm_cost(name: str) -> NormCost:
    """The cost called ``name``; another value is one line naming the choices."""
    return NORM_COSTS[check_choice("cost", name, tuple(NORM_COSTS))]


__all__ = ["MOMENTS_COST", "NORM_COSTS", "PAPER_COST", "SQUARED_COST", "NormCost", "norm_cost"]
