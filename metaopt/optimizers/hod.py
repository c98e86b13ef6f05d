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
Every step of :meth:`HOD._tell` gives the same bits on every CPU (no BLAS product, no
SIMD or libm ``exp``): section 3, "Reproducible across CPUs"; tests/test_cpu_independence.py.
"""

from __future__ import annotations

import decimal
import functools
import math
from collections.abc import Callable
from typing import Literal, NamedTuple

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

    Equal values share a rank; ``f`` may contain ``+inf`` (ranked worst), not NaN. One sort,
    the distinct values and a binary search of each value among them: the same numbers as
    ``np.unique``'s inverse, with no scatter through the sorting permutation (half the cost
    of an argsort-based rank for ``n = 50``).
    """
    fs = np.sort(f)
    distinct = np.empty(f.size, dtype=bool)
    distinct[:1] = True
    np.not_equal(fs[1:], fs[:-1], out=distinct[1:])
    values = fs.compress(distinct)  # the distinct values, ascending
    return np.subtract(values.size, values.searchsorted(f), dtype=float)  # smallest f -> len(values)


def opinion_distances(O: FloatArray) -> FloatArray:
    """Euclidean distances ``d_ij`` ``(n, n)`` between the opinions ``O`` ``(n, d)``.

    ``scipy.spatial.distance.cdist`` sums squared differences in a fixed order (not the Gram
    identity ``|a|^2 + |b|^2 - 2ab``, not BLAS), so identical opinions give exactly 0 and
    the result does not depend on the CPU; it is about 9x faster than the ``(n, n, d)``
    broadcast for ``n = 50, d = 10`` (``python benchmarks/bench_micro_claims.py``, section 4).
    The optimisers call :func:`load_distance_kernel` in their set-up, so the import is
    never inside a timed run.
    """
    return load_distance_kernel()(O, O)


@functools.cache
def load_distance_kernel() -> Callable[[FloatArray, FloatArray], FloatArray]:
    """``scipy.spatial.distance.cdist``, imported on first use: scipy.spatial costs 70 ms (1.6-1.9 s cold) to import."""
    from scipy.spatial.distance import cdist

    return cdist


def influence_weights(rank: FloatArray, d: FloatArray, neighbours: BoolArray | None) -> FloatArray:
    """Eq. 21: ``w_ij = SR_j / d_ij`` ``(n, n)`` for ``j`` in the neighbourhood of ``i``, else 0.

    ``neighbours`` ``(n, n)`` must exclude ``i`` itself; pairs with ``d_ij < COINCIDENT``
    get weight 0 (the ``d_ij = 0`` rule). ``None``: everyone else, for distances whose
    diagonal is 0 (:func:`opinion_distances`), which the ``d_ij = 0`` rule then excludes.
    """
    near = d >= COINCIDENT
    if neighbours is not None:
        near &= neighbours
    return rank[None, :] / np.where(near, d, np.inf)


def opinion_drift(O: FloatArray, W: FloatArray) -> FloatArray:
    """Eq. 22 without the noise: ``sum_j (O_j - O_i) w_ij / sum_j w_ij`` ``(n, d)``; 0 where all ``w_ij = 0``.

    Written as (weights normalised per row) @ O - O, one BLAS matrix product: fast, but its
    last bits depend on the BLAS kernel the CPU selects (blocking, FMA). The paper's ``hod``
    uses :func:`opinion_drift_fixed_order`; the variants keep this one.
    """
    total = W.sum(axis=1, keepdims=True)
    P = W / np.where(total > 0.0, total, 1.0)
    return P @ O - np.where(total > 0.0, O, 0.0)


def opinion_drift_fixed_order(O: FloatArray, W: FloatArray, work: FloatArray | None = None) -> FloatArray:
    """:func:`opinion_drift` with the sum over ``j`` taken in index order by numpy, not by BLAS.

    Every product ``P_ij O_jk`` is one rounded multiplication and the sums run ``j = 0, 1,
    ...`` (a reduction over the first axis), so the result is the same on every CPU; a BLAS
    product's order and fused multiply-adds depend on the kernel OpenBLAS picks for the CPU.
    ``work``: an optional C-contiguous ``(n, d, n)`` array for the products, reused by a run
    (200 kB for ``n = 50, d = 10``: allocating it each generation costs page faults).
    """
    total = np.add.reduce(W, axis=1)  # W.sum(axis=1)
    live = total > 0.0
    if np.logical_and.reduce(live):  # every i has a weight: no row to guard (the usual case)
        denom, start = total, O
    else:
        denom, start = np.where(live, total, 1.0), np.where(live[:, None], O, 0.0)
    # P transposed, C-contiguous: P_ij = W_ij / total_i at (j, i), so the products below read it in order
    PT = np.divide(W.T, denom, order="C")
    n, d = O.shape
    if work is None:
        work = np.empty((n, d, n))
    # (j, k, i) = O_jk P_ij, summed over the first axis: n - 1 whole-array additions in order
    PO = np.add.reduce(np.multiply(O[:, :, None], PT[:, None, :], out=work), axis=0)
    return np.subtract(PO.T, start)  # 0 for an i without weights (PO_i = 0)


class NeighbourPairs(NamedTuple):
    """The pairs ``i < j`` of a symmetric neighbourhood and where each lands in the ``(n, n)`` matrix."""

    i: NDArray[np.intp]
    j: NDArray[np.intp]
    slot: NDArray[np.intp]  # (n, n): 1 + the pair's index at (i, j) and (j, i), 0 elsewhere


def neighbour_pairs(neighbours: BoolArray) -> NeighbourPairs:
    """:class:`NeighbourPairs` of a symmetric neighbourhood ``(n, n)`` (pairs in row-major order)."""
    i, j = np.nonzero(np.triu(neighbours, 1))
    slot = np.zeros(neighbours.shape, dtype=np.intp)
    slot[i, j] = slot[j, i] = np.arange(1, i.size + 1)
    return NeighbourPairs(i, j, slot)


def noise_sigma(
    f: FloatArray, strength: float, neighbours: BoolArray, pairs: NeighbourPairs | None = None
) -> FloatArray:
    """Eq. 23: ``sigma_i = S * sum_{j in N(i)} exp(-|f_i - f_j|)`` ``(n,)``.

    ``neighbours`` ``(n, n)`` is symmetric and excludes ``i`` itself; ``pairs`` is its
    :func:`neighbour_pairs` (computed when not given). ``|inf - inf|`` counts as 0. Each
    pair's exponential is computed once, by :func:`portable_exp` (the same bits on every
    CPU), and the row sums run over the full ``(n, n)`` matrix in numpy's fixed order.
    """
    i, j, slot = neighbour_pairs(neighbours) if pairs is None else pairs
    gap = f.take(i)
    if math.isfinite(np.add.reduce(f)):  # no inf or NaN (a sum that overflows takes the other branch: no harm)
        gap -= f.take(j)
    else:
        with np.errstate(invalid="ignore"):
            gap -= f.take(j)
        gap[np.isnan(gap)] = 0.0
    np.abs(gap, out=gap)
    e = np.empty(gap.size + 1)
    e[0] = 0.0  # slot 0: i itself and non-neighbours
    portable_exp(np.negative(gap, out=gap), out=e[1:])
    return strength * np.add.reduce(e.take(slot), axis=1)  # e.take(slot).sum(axis=1)


_EXP_TABLE_BITS = 8
_EXP_N = 1 << _EXP_TABLE_BITS


@functools.cache
def _exp_constants() -> tuple[FloatArray, FloatArray, float, float, float]:
    """``2^(j/N)`` for ``j < N`` as a high and a low double, ``N / ln 2``, and ``ln 2 / N`` as 32 high bits + the rest.

    Computed with :mod:`decimal` (software arithmetic, the same on every machine) once per process.
    """
    ctx = decimal.Context(prec=40)
    ln2 = ctx.ln(decimal.Decimal(2))
    exact = [ctx.exp(ln2 * j / _EXP_N) for j in range(_EXP_N)]
    hi = [float(v) for v in exact]
    lo = [float(v - decimal.Decimal(h)) for v, h in zip(exact, hi, strict=True)]
    step = ln2 / _EXP_N
    step_hi = math.ldexp(math.floor(math.ldexp(float(step), 40)), -40)  # 32 significant bits: k * step_hi is exact
    step_lo = float(step - decimal.Decimal(step_hi))
    return np.array(hi), np.array(lo), float(_EXP_N / ln2), step_hi, step_lo


def portable_exp(x: FloatArray, out: FloatArray | None = None) -> FloatArray:
    """``exp(x)`` for ``x <= 709`` (not NaN) from IEEE-rounded numpy operations only: the same bits on every CPU.

    numpy's ``exp`` takes an AVX-512 code path on CPUs that have it and libm's otherwise,
    and glibc's own ``exp`` differs with and without FMA (1 in 1500 values by one unit in
    the last place, measured): enough for a chaotic optimiser to diverge. Here ``x = (kN
    + j) ln 2 / N + r``, ``exp(x) = 2^k 2^(j/N) exp(r)`` with ``2^(j/N)`` tabulated to 106
    bits for ``N = 256``, ``|r| <= ln 2 / 2N`` and the Taylor polynomial of degree 5
    (truncation below 1e-20): within 1 unit in the last place and equal to glibc's in all
    but about 1 in 1000 values (measured). Values below -746 give 0. Each step is one add,
    multiply, rint or ldexp, which IEEE 754 rounds the same on every CPU and SIMD width.
    ``out``: where to write the result (an array of ``x``'s shape), else a new array.
    Temporaries are reused in place: a call costs about 20 numpy operations on ``x``'s size.
    """
    t_hi, t_lo, inv_step, step_hi, step_lo = _exp_constants()
    x = np.maximum(x, -746.0)  # exp(-746) underflows to 0; keeps k an integer for -inf
    k = np.multiply(x, inv_step)
    np.rint(k, out=k)
    r = np.multiply(k, step_hi)
    np.subtract(x, r, out=r)  # x - k step_hi, exact: |k| < 2^19, step_hi has 32 bits
    r -= np.multiply(k, step_lo, out=x)  # x is free from here on
    q = np.multiply(r, 1.0 / 120.0)
    q += 1.0 / 24.0
    q *= r
    q += 1.0 / 6.0
    q *= r
    q += 0.5
    q *= r
    q += 1.0
    q *= r  # exp(r) - 1
    ki = k.astype(np.int64)
    j = np.bitwise_and(ki, _EXP_N - 1)
    hi = t_hi.take(j, out=r)  # r is free from here on
    q *= hi
    q += t_lo.take(j, out=x)
    q += hi  # 2^(j/N) exp(r) = hi + (lo + hi (exp(r) - 1)), one rounding at the end
    return np.ldexp(q, np.right_shift(ki, _EXP_TABLE_BITS, out=ki), out=q if out is None else out)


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
    best = f == np.minimum.reduce(f)  # f.min() without its Python wrapper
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
    moved = O + drift
    moved += sigma[:, None] * z  # the same rounding as O + drift + sigma z
    np.maximum(moved, lower, out=moved)  # the box (as np.clip, without its call overhead)
    np.minimum(moved, upper, out=moved)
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
        self._pairs = neighbour_pairs(self._neighbours)
        load_distance_kernel()  # imports here, before the run's clock starts
        _exp_constants()
        self.O = self.rng.uniform(self.lower, self.upper, size=(n, self.dim))  # opinions O_i(0)
        if self.x0 is not None:
            self.O[0] = self.x0
        self._work = np.empty((n, self.dim, n))  # Eq. 22's products, reused every generation
        self._z = np.empty((n, self.dim))

    def _ask(self) -> FloatArray:
        return self.O.copy()  # a caller that edits the array cannot corrupt the society

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        # every kernel here gives the same bits on every CPU: no BLAS, no SIMD-dependent exp
        rank = social_rank(f)  # SR_j
        d = opinion_distances(X) if self._grid_d is None else self._grid_d  # d_ij
        W = influence_weights(rank, d, self._neighbours if self._grid_d is not None else None)  # w_ij, Eq. 21
        f_sigma = f if self.fitness_scale == "raw" else normalize_fitness(f)
        sigma = noise_sigma(f_sigma, float(self.strength), self._neighbours, self._pairs)  # sigma_i, Eq. 23
        if X.shape == self._z.shape:  # the run's own arrays (a batch of another size gets new ones)
            z, work = self.rng.standard_normal(out=self._z), self._work  # xi_i = sigma_i z_i
        else:
            z, work = self.rng.standard_normal(X.shape), None
        drift = opinion_drift_fixed_order(X, W, work)
        self.O = opinion_update(X, drift, sigma, z, moving_mask(f), self.lower, self.upper)
