"""Human Opinion Dynamics (HOD) optimiser, as in the seed paper.

Sinha and Maurya, "Calibration of inertial sensor by using Particle Swarm Optimization
and Human Opinion Dynamics algorithm", Eq. 21-23; after Kaur, Kumar, Bhondekar and
Kapur, "Human opinion dynamics: an inspiration to solve complex optimization problems",
Sci. Rep. 3:3008 (2013). Each individual ``i`` holds an opinion ``O_i`` (a point of the
box) and is pulled toward the others, weighted by their social rank and nearness::

    SR_j    = dense rank of f, best = highest number, worst = 1
    w_ij    = SR_j / d_ij,    d_ij = ||O_i - O_j||                            (Eq. 21)
    dO_i    = sum_j (O_j - O_i) w_ij / sum_j w_ij + xi_i,   j != i           (Eq. 22)
    xi_i    ~ N(0, sigma_i^2) per dimension,
    sigma_i = S sum_{j != i} exp(-|f_i - f_j|)                                (Eq. 23)

``S`` is ``strength``, the strength of the disintegrating force (the paper: one of
1e-4 ... 100 "as suitable").

Details the paper leaves open, taken from the first author's MATLAB code ``CODO.m``
(github.com/rishemjit/CODO), which agrees with the paper where the paper speaks:

* the rank direction above (``CODO.m``: ``length(unique) - k + 1`` for the k-th smallest f);
* the update is synchronous: every opinion moves from the same snapshot;
* elitism: the individual(s) with the best value do not move, unless all values are
  equal (then everyone moves);
* coordinates are clipped to the bounds after the move;
* the sigma sum excludes ``j = i`` (``CODO.m`` removes the individual from its
  neighbourhood before summing, so no constant ``exp(0) = 1`` is added);
* fitness enters sigma raw, so sigma depends on the scale of ``f`` and the coordinates are
  those the optimiser sees (the unit cube under :func:`metaopt.minimize`'s default).
  ``fitness_scale="normalized"`` is this project's variant, not the paper's: ``f`` is
  min-max scaled to ``[0, 1]`` over the finite values of the population before Eq. 23.

Rules of this implementation where neither source gives one:

* ``d_ij = 0`` (identical opinions, e.g. two clipped into the same corner): ``j`` is
  skipped in Eq. 21-22 for ``i`` (it says nothing about a direction and its weight is
  undefined); so is any ``d_ij < 1e-300``, where ``SR_j / d_ij`` would overflow. If every
  ``j`` is skipped the drift is zero and only the noise moves ``i``. Sigma (Eq. 23) still
  counts skipped ``j``.
* values told as ``+inf`` (NaN or inf objective) rank worst; two ``+inf`` values count as
  equal in Eq. 23 (``|inf - inf| := 0``), an inf against a finite value as infinitely far.
* the whole population, elites included, is evaluated every generation (as ``CODO.m``).
* initial opinions are uniform in the box (as ``CODO.m``); individual 0 starts at ``x0``
  when a start point is given.

Defaults: ``popsize = 50`` (``CODO.m`` uses 7 x 7 = 49, which the lattice needs);
``strength = 0.1``, the best of 1e-3, 0.03, 0.1, 0.3, 1 on 100 randomly shifted 10-D
Rastrigin instances (optimum uniform in the central 80 % of the box) at 6000 evaluations
in the unit cube: median best 39.2, 34.9, 32.6, 39.3, 46.7 (``topology="lattice"``,
``popsize=49``: 27.3; ``fitness_scale="normalized"``: 129.4). On a smooth bowl (shifted
10-D sphere) a smaller S converges further, since near convergence
``sigma_i -> S (n - 1)``: median best 0.033 at S = 1e-3, 4.3 at S = 0.1. Reproduce with
``python benchmarks/bench_pso_hod_settings.py`` (about 2 minutes; table 1 of
``benchmarks/results/pso_hod_settings.md``).

Topologies: ``"full"`` (the seed paper) lets every individual interact with all others.
``"lattice"`` is the authors' code: individuals sit on a ``sqrt(n) x sqrt(n)`` grid
(7 x 7 for ``n = 49``), row-major, each interacts with its Moore neighbourhood of radius
``radius`` (clipped at the edges, no wrap-around), ``d_ij`` is the Euclidean distance
between grid cells rather than between opinions, and the sigma sum runs over the
neighbourhood. Ranks and elitism stay global, as in ``CODO.m``.

The same account is docs/ALGORITHMS.md section 3; the settings study is its section 4.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer, check_popsize
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

BoolArray = NDArray[np.bool_]
Topology = Literal["full", "lattice"]
FitnessScale = Literal["raw", "normalized"]

COINCIDENT = 1e-300
"""Distances below this count as ``d_ij = 0``: ``j`` is skipped for ``i`` in Eq. 21-22."""


# -- pure kernels -------------------------------------------------------------------------
def social_rank(f: FloatArray) -> FloatArray:
    """Social rank ``SR`` ``(n,)``: dense rank of ``f``, the best value gets the highest number, the worst 1.

    Equal values share a rank; ``f`` may contain ``+inf`` (ranked worst), not NaN.
    """
    unique, inverse = np.unique(f, return_inverse=True)
    return (unique.size - inverse.reshape(-1)).astype(float)


def opinion_distances(O: FloatArray) -> FloatArray:
    """Euclidean distances ``d_ij`` ``(n, n)`` between the opinions ``O`` ``(n, d)``.

    ``scipy.spatial.distance.cdist`` sums squared differences (not the Gram identity
    ``|a|^2 + |b|^2 - 2ab``), so identical opinions give exactly 0, and it is about 9x
    faster than the ``(n, n, d)`` broadcast for ``n = 50, d = 10``
    (``python benchmarks/bench_micro_claims.py``, section 4).
    """
    from scipy.spatial.distance import cdist  # on use: scipy.spatial costs 70 ms at start-up

    return cdist(O, O)


def influence_weights(rank: FloatArray, d: FloatArray, neighbours: BoolArray) -> FloatArray:
    """Eq. 21: ``w_ij = SR_j / d_ij`` ``(n, n)`` for ``j`` in the neighbourhood of ``i``, else 0.

    ``neighbours`` ``(n, n)`` must exclude ``i`` itself; pairs with ``d_ij < COINCIDENT``
    get weight 0 (the ``d_ij = 0`` rule).
    """
    return rank[None, :] / np.where(neighbours & (d >= COINCIDENT), d, np.inf)


def opinion_drift(O: FloatArray, W: FloatArray) -> FloatArray:
    """Eq. 22 without the noise: ``sum_j (O_j - O_i) w_ij / sum_j w_ij`` ``(n, d)``; 0 where all ``w_ij = 0``.

    Written as (weights normalised per row) @ O - O, a matrix product instead of an
    ``(n, n, d)`` array.
    """
    total = W.sum(axis=1, keepdims=True)
    P = W / np.where(total > 0.0, total, 1.0)
    return P @ O - np.where(total > 0.0, O, 0.0)


def noise_sigma(f: FloatArray, strength: float, neighbours: BoolArray) -> FloatArray:
    """Eq. 23: ``sigma_i = S * sum_{j in N(i)} exp(-|f_i - f_j|)`` ``(n,)``.

    ``neighbours`` ``(n, n)`` excludes ``i`` itself. ``|inf - inf|`` counts as 0.
    """
    with np.errstate(invalid="ignore"):
        gap = np.abs(f[:, None] - f[None, :])
    if not np.isfinite(f).all():
        gap = np.where(np.isnan(gap), 0.0, gap)
    return strength * np.where(neighbours, np.exp(-gap), 0.0).sum(axis=1)


def normalize_fitness(f: FloatArray) -> FloatArray:
    """Min-max scale the finite values of ``f`` to ``[0, 1]`` (all 0 if they are equal); ``+inf`` stays."""
    finite = np.isfinite(f)
    if not finite.any():
        return f.copy()
    lo, hi = f[finite].min(), f[finite].max()
    span = hi - lo if hi > lo else 1.0
    return np.where(finite, (f - lo) / span, np.inf)


def moving_mask(f: FloatArray) -> BoolArray:
    """Elitism: ``False`` for the individual(s) with the best value, unless all values are equal."""
    best = f == f.min()
    if best.all():
        return np.ones(f.shape, dtype=bool)
    return ~best


def opinion_update(
    O: FloatArray,
    drift: FloatArray,
    sigma: FloatArray,
    z: FloatArray,
    moving: BoolArray,
    lower: FloatArray,
    upper: FloatArray,
) -> FloatArray:
    """Eq. 22, synchronous: ``O_i + drift_i + sigma_i z_i`` for moving ``i``, clipped to the box.

    ``O, drift, z`` ``(n, d)`` with ``z ~ N(0, 1)`` (so ``xi_i = sigma_i z_i``); ``sigma``
    ``(n,)``; ``moving`` ``(n,)`` from :func:`moving_mask`. Returns a new ``(n, d)`` array.
    """
    moved = np.clip(O + drift + sigma[:, None] * z, lower, upper)
    return np.where(moving[:, None], moved, O)


def lattice_neighbourhood(side: int, radius: int) -> tuple[BoolArray, FloatArray]:
    """The authors' lattice: ``side x side`` grid, row-major (individual ``k`` at cell ``divmod(k, side)``).

    Returns ``(neighbours, d)``, both ``(n, n)`` with ``n = side**2``: ``neighbours[i, j]``
    is True when ``j != i`` lies in the Moore neighbourhood of radius ``radius`` of ``i``
    (clipped at the edges), and ``d[i, j]`` is the Euclidean distance between the cells.
    """
    row, col = np.divmod(np.arange(side * side), side)
    dr = np.abs(row[:, None] - row[None, :])
    dc = np.abs(col[:, None] - col[None, :])
    neighbours = (dr <= radius) & (dc <= radius) & ~np.eye(side * side, dtype=bool)
    return neighbours, np.sqrt((dr * dr + dc * dc).astype(float))


# -- the optimiser ------------------------------------------------------------------------
@register_optimizer("hod")
class HOD(Optimizer):
    """Human Opinion Dynamics (seed paper Eq. 21-23; Kaur et al. 2013).

    Parameters
    ----------
    popsize
        Number of individuals ``n``; a perfect square for ``topology="lattice"`` (49 = 7 x 7).
    strength
        ``S`` of Eq. 23, the strength of the disintegrating force (the paper's range: 1e-4 ... 100).
    topology
        ``"full"`` (the seed paper: everyone interacts with everyone) or ``"lattice"``
        (the authors' ``CODO.m``: Moore neighbourhood on a square grid).
    radius
        Moore neighbourhood radius of the lattice (``CODO.m``'s ``NeighbourhoodSize``, 2);
        unused for ``"full"``.
    fitness_scale
        ``"raw"`` (the paper) or ``"normalized"`` (this project's variant: ``f`` min-max
        scaled to ``[0, 1]`` within the population before Eq. 23).
    """

    def __init__(
        self,
        popsize: int = 50,
        strength: float = 0.1,
        topology: Topology = "full",
        radius: int = 2,
        fitness_scale: FitnessScale = "raw",
    ) -> None:
        self.popsize = popsize
        self.strength = strength
        self.topology = topology
        self.radius = radius
        self.fitness_scale = fitness_scale

    def _setup(self) -> None:
        n = check_popsize(self, minimum=2)
        if not self.strength >= 0:
            raise MetaoptError(f"hod: strength S must be a non-negative number, got {self.strength!r}")
        if self.fitness_scale not in ("raw", "normalized"):
            raise MetaoptError(f"hod: fitness_scale must be 'raw' or 'normalized', got {self.fitness_scale!r}")
        if self.topology == "full":
            self._neighbours = ~np.eye(n, dtype=bool)
            self._grid_d: FloatArray | None = None
        elif self.topology == "lattice":
            side = math.isqrt(n)
            if side * side != n:
                raise MetaoptError(
                    f"hod: topology='lattice' needs popsize to be a perfect square (e.g. 49 for 7 x 7), got {n}"
                )
            if isinstance(self.radius, bool) or not isinstance(self.radius, int | np.integer) or self.radius < 1:
                raise MetaoptError(f"hod: radius must be a positive integer, got {self.radius!r}")
            self._neighbours, self._grid_d = lattice_neighbourhood(side, int(self.radius))
        else:
            raise MetaoptError(f"hod: topology must be 'full' or 'lattice', got {self.topology!r}")
        self.O = self.rng.uniform(self.lower, self.upper, size=(n, self.dim))  # opinions O_i(0)
        if self.x0 is not None:
            self.O[0] = self.x0

    def _ask(self) -> FloatArray:
        return self.O.copy()  # a caller that edits the array cannot corrupt the society

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        rank = social_rank(f)  # SR_j
        d = opinion_distances(X) if self._grid_d is None else self._grid_d  # d_ij
        W = influence_weights(rank, d, self._neighbours)  # w_ij, Eq. 21
        f_sigma = f if self.fitness_scale == "raw" else normalize_fitness(f)
        sigma = noise_sigma(f_sigma, float(self.strength), self._neighbours)  # sigma_i, Eq. 23
        z = self.rng.standard_normal(X.shape)  # xi_i = sigma_i z_i
        self.O = opinion_update(X, opinion_drift(X, W), sigma, z, moving_mask(f), self.lower, self.upper)
