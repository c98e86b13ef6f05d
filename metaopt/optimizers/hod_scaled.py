"""Scaled HOD: the adaptive HOD with a population sized from the dimension, a full-rank noise and restarts.

This is **not** the seed paper's HOD (that is :mod:`metaopt.optimizers.hod`, kept as
published). The dynamics are :mod:`metaopt.optimizers.hod_adaptive`'s (the paper's social
influence, Eq. 21-22; rank-gap consensus ``phi_i``; selection; covariance-shaped noise;
Rechenberg's success rule for ``S``), with three changes::

    n       = clip(round(popsize_per_dim * d), min_popsize, 50)            (population)
    C       = Cov(O) + s diag(Cov(O)) + diag(eps^2)                         (noise covariance)
    s       = shrink if n < popsize_per_dim * d else 0                      (only when capped)
    xi_i    = S_t phi_i L z_i,   L L^T = C,   z_i ~ N(0, I)
    restart = a new random society of n when this one is done (:func:`stagnated`)

A society is done when ``S`` has sat at its lower limit for 5 generations (no trial is
adopted any more), when its best has moved by at most 1e-11 of its value over the last
``10 + ceil(30 d / n)`` generations (CMA-ES's ``tolfun`` and history window) once its widest
spread is below 0.1 of its first, or when that spread is below 1e-9 of the box.

With the defaults (``popsize_per_dim = 4``, ``min_popsize = 10``, ``shrink = 0.1``) that is
20 individuals at 5-D and 40 at 10-D with ``hod_adaptive``'s own noise, and 50 with the
shrunk covariance from 13-D on. Why (shifted Sphere and COCO's bbob, 1,000 x dim
evaluations, seed 0 unless said):

* **The population from the dimension.** Selection and the success rule make progress
  per generation, so a smaller society converges further in the same budget: shifted
  10-D Sphere reaches 1.3e-10 ... 1.9e-10 with 36 individuals, 2.2e-10 ... 1.3e-9 with 40,
  2.3e-9 ... 4.1e-9 with 44 (seeds 0-2), and 2.8e-8 with ``hod_adaptive``'s 50, above
  the target 1e-8. A society much smaller than that loses the multimodal functions and
  the covariance's shape: at 10-D with 30 individuals bbob f15 (Rastrigin) 43.8, f17 1.5,
  f18 1.4 where 40 reach 4.0, 0.032, 0.042; with 16 (the earlier rule, ``budget // 600``)
  even bbob f1 stalls at 0.25.
* **The shrunk covariance once the population is capped.** ``hod_adaptive``'s noise is
  drawn from the society's own covariance, and a society of fewer than about 4d
  individuals flattens: the covariance loses directions it has not had to search, the
  noise then lives in a subspace that does not contain the optimum, and the society
  stops with its spread gone and ``S`` at its upper limit (12 individuals on shifted 20-D
  Sphere: the best value frozen at 3e-5 from generation 330 to 1,666 while the spread
  fell to 3e-7; with 50 the error is still 3.21 at the end of the budget: the "slow
  convergence" of issue 20). Adding a share ``shrink`` of each coordinate's own variance
  to the diagonal keeps the noise full-rank at the society's own scale, so the success
  rule can shrink it as far as it must: shifted Sphere with 50 individuals, seeds 0-4,
  20-D median 1.8e-11 (worst 2.6e-11), 40-D 2.4e-10 (7.7e-10); 10-D (40 individuals,
  unshrunk) 6.2e-10 (1.3e-9). The shrinkage costs the rotated
  ill-conditioned functions their shape (10-D bbob f10, f11 at 148, 47 with 16 shrunk
  individuals against 1.4e-5, 4.6e-8 with 30 unshrunk; any ``shrink`` from 0.01 up does
  this at 10-D), hence it is applied only where the population cap leaves too few
  individuals for the plain covariance. At 20-D it is the better trade: bbob f1, f2, f13,
  f17, f21 at 1e-8, 9.4e-8, 1.25, 0.03, 1e-8 against 1.69, 135, 269, 2.55, 11.3 without.
  An isotropic floor instead (``shrink`` times the mean variance on every coordinate)
  also converged on Sphere but left shifted 20-D Ellipsoid at 1.2e3-1.8e3 (5e-12 with
  the diagonal share): it erases even the axis-aligned shape.

* **Restarts.** Without them ``hod_scaled`` is significantly behind CMA-ES on bbob at
  10-D (instances 1-5: mean rank 2.17 against 1.65, Wilcoxon p 0.042; held-out instances
  6-15: 2.17 against 1.48, p 0.0066): a society settles in one basin (f3, f15, f24) or its
  noise dies (f16, Weierstrass: ``S`` at its floor from generation 75 while the spread stays
  at 0.16 of the box) and spends the rest of the budget there. With them: instances 1-5
  1.96 against 1.77 (p 0.38), held-out 6-15 1.90 against 1.62 (p 0.27); 5-D and 20-D improve
  too. The test's two guards were each a measured failure: without "once its spread is
  below 0.1 of its first", 4 of the 360 ``hod_scaled`` jobs of a 100 x dim bbob sweep
  restarted a society still converging (its best individual unchanged while the others
  improved; f11 at 10-D, instance 5, ended 35 higher); with an absolute instead of a
  relative tolerance, the gyroscope calibration (cost about 1.5e-6) restarted on every
  seed while still refining and ended 1e-12 to 4e-12 higher. A society that grows at each restart
  (IPOP-style, from 2 d individuals) solved the separable functions but lost the rotated
  ill-conditioned ones, whose covariance its small first society cannot hold.

An explicit ``popsize`` overrides the rule; the shrinkage still follows ``n < popsize_per_dim * d``.
The whole rule's figures on COCO's bbob suite, beside pso, pyswarms_gbest and CMA-ES, are in
``benchmarks/results/hod_bbob.md`` (``benchmarks/bench_hod_bbob.py``) and docs/ALGORITHMS.md,
section 9.

Defaults as ``hod_adaptive``: ``strength = 2.5``, ``tau = 0.1``, ``target_success = 0.2``,
``adaptation = 1``, ``spread_floor = 1e-12``; and ``shrink = 0.1``, ``popsize_per_dim = 4``,
``min_popsize = 10``, ``restart = True`` (``False``: one society for the whole budget).
"""

from __future__ import annotations

import math

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.optimizers.hod_adaptive import S_MIN, HODAdaptive
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

MAX_POPSIZE = 50
"""The population the rule never exceeds (``hod``'s and ``hod_adaptive``'s default)."""

DEAD_GENERATIONS = 5
"""A restart when ``S`` has sat at its lower limit this many generations: no trial is adopted any more."""
FLAT_TOLERANCE = 1e-11
"""A restart when the society's best moved by at most this share of its value over the last ``10 + ceil(30 d / n)``
generations (CMA-ES's ``tolfun`` and history window; relative, so that the units of f do not decide: an IMU
cost of 1.5e-6 still refining by 1e-12 per generation is not flat)."""
SPREAD_GONE = 1e-9
"""A restart when the society's widest spread is below this share of the box: it has converged."""
GATHERED = 0.1
"""The best's flatness counts once the society's widest spread is below this share of its first one: a
society still spread over the box can hold one best for many generations while the others improve."""


def stagnated(bests: list[float], dim: int, n: int, dead_for: int, spread_share: float, start_share: float) -> bool:
    """Whether a society is done: its noise dead, its best flat over CMA-ES's history window once it has
    gathered, or its spread gone (``spread_share``: its widest spread as a share of the box; ``start_share``:
    the same for its first generation)."""
    window = 10 + math.ceil(30 * dim / n)
    flat = len(bests) > window and bests[-window - 1] - bests[-1] <= FLAT_TOLERANCE * abs(bests[-1])
    gathered = spread_share < GATHERED * start_share
    return dead_for >= DEAD_GENERATIONS or (flat and gathered) or spread_share < SPREAD_GONE


def scaled_popsize(dim: int, per_dim: float, min_popsize: int) -> int:
    """``clip(round(per_dim * dim), min_popsize, 50)``."""
    return int(min(max(round(float(per_dim) * int(dim)), int(min_popsize)), MAX_POPSIZE))


def shrunk_covariance_factor(O: FloatArray, floor: FloatArray, shrink: float) -> tuple[FloatArray, FloatArray | None]:
    """``(spread, L)``: ``L L^T = Cov(O) + shrink diag(Cov(O)) + diag(floor^2)``, spread its marginal std.

    Population covariance (``ddof = 0``). ``L`` is ``None`` when the Cholesky factorisation
    fails in floating point.
    """
    n, d = O.shape
    Oc = O - O.sum(axis=0) * (1.0 / n)  # as hod_adaptive's covariance_factor, to the last bit
    C = Oc.T @ Oc
    C *= 1.0 / n
    var = C.diagonal().copy()
    C.flat[:: d + 1] += shrink * var + floor * floor  # the diagonal
    spread = np.maximum(np.sqrt(var * (1.0 + shrink)), floor)
    try:
        return spread, np.linalg.cholesky(C)
    except np.linalg.LinAlgError:
        return spread, None


def _is_int(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | np.integer)


@register_optimizer("hod_scaled")
class HODScaled(HODAdaptive):
    """``hod_adaptive``'s dynamics with a population from the dimension and, when capped, a shrunk covariance.

    Parameters
    ----------
    popsize
        Number of individuals ``n`` (at least 2); ``None`` (default) sizes it from the
        dimension by :func:`scaled_popsize`.
    strength
        ``S_0``: the initial noise as a multiple of the society's spread.
    tau
        Width of the rank-gap kernel ``exp(-|q_i - q_j| / tau)`` (rank positions in ``[0, 1]``).
    target_success
        ``p*``: the share of adopted trials at which ``S`` stays put.
    adaptation
        ``a``: the rate of the success rule; 0 keeps ``S`` fixed at ``strength``.
    shrink
        The share of each coordinate's own variance added to the covariance's diagonal
        when the population is below ``popsize_per_dim * d``.
    spread_floor
        Lower limit of the spread, as a fraction of the box width per dimension.
    popsize_per_dim
        Individuals per dimension of the automatic population (capped at 50); with fewer
        than ``popsize_per_dim * d`` individuals the covariance is shrunk.
    min_popsize
        The smallest population the automatic rule chooses.
    restart
        Start a new random society of the same size when this one is done (:func:`stagnated`);
        the run loop keeps the best-so-far. ``False``: one society for the whole budget.

    Run state after :meth:`setup`: as ``hod_adaptive`` (``O``, ``F``, ``T``, ``S``; after
    each tell ``sigma``, ``spread``, ``adopted``, ``success``), plus ``n`` (the population used) and ``shrink_used``
    (``shrink`` or 0) and ``restarts`` (the societies started after the first).
    """

    def __init__(
        self,
        popsize: int | None = None,
        strength: float = 2.5,
        tau: float = 0.1,
        target_success: float = 0.2,
        adaptation: float = 1.0,
        shrink: float = 0.1,
        spread_floor: float = 1e-12,
        popsize_per_dim: float = 4.0,
        min_popsize: int = 10,
        restart: bool = True,
    ) -> None:
        self.popsize = popsize
        self.strength = strength
        self.tau = tau
        self.target_success = target_success
        self.adaptation = adaptation
        self.shrink = shrink
        self.spread_floor = spread_floor
        self.popsize_per_dim = popsize_per_dim
        self.min_popsize = min_popsize
        self.restart = restart
        self.noise = "covariance"  # hod_adaptive's tell; _covariance_factor shrinks it

    def _check(self) -> None:
        def bad(what: str, value: object) -> MetaoptError:
            return MetaoptError(f"hod_scaled: {what}, got {value!r}")

        if not (isinstance(self.popsize_per_dim, int | float) and self.popsize_per_dim > 0):
            raise bad("popsize_per_dim must be a positive number", self.popsize_per_dim)
        if not (_is_int(self.min_popsize) and 2 <= self.min_popsize <= MAX_POPSIZE):
            raise bad(f"min_popsize must be an integer from 2 to {MAX_POPSIZE}", self.min_popsize)
        if not (self.popsize is None or (_is_int(self.popsize) and self.popsize >= 2)):
            raise bad("popsize must be None (sized from the dimension) or an integer >= 2", self.popsize)
        if not self.strength > 0:
            raise bad("strength must be positive", self.strength)
        if not self.tau > 0:
            raise bad("tau must be positive", self.tau)
        if not 0 < self.target_success < 1:
            raise bad("target_success must lie in (0, 1)", self.target_success)
        if not self.adaptation >= 0:
            raise bad("adaptation must be non-negative", self.adaptation)
        if not self.shrink >= 0:
            raise bad("shrink must be non-negative", self.shrink)
        if not self.spread_floor >= 0:
            raise bad("spread_floor must be non-negative", self.spread_floor)
        if not isinstance(self.restart, bool | np.bool_):
            raise bad("restart must be true or false", self.restart)

    def _setup(self) -> None:
        self._check()
        n = (
            int(self.popsize)
            if self.popsize is not None
            else scaled_popsize(self.dim, float(self.popsize_per_dim), int(self.min_popsize))
        )
        self.n = n
        # too few individuals to hold a d-dimensional shape: shrink (see the module docstring)
        self.shrink_used = float(self.shrink) if n < float(self.popsize_per_dim) * self.dim else 0.0
        self.restarts = 0
        self._new_society()

    def _new_society(self) -> None:
        self._start_society(self.n)
        self._bests: list[float] = []
        self._dead_for = 0
        self._start_share: float | None = None

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        super()._tell(X, f)
        if not self.restart:
            return
        self._bests.append(float(self.F.min()))
        self._dead_for = self._dead_for + 1 if self.S <= S_MIN else 0
        spread_share = float((self.spread / (self.upper - self.lower)).max())
        if self._start_share is None:
            self._start_share = spread_share
        if stagnated(self._bests, self.dim, self.n, self._dead_for, spread_share, self._start_share):
            self.restarts += 1
            x0, self.x0 = self.x0, None  # a new society is random: x0 was the first one's
            self._new_society()
            self.x0 = x0

    def _covariance_factor(self) -> tuple[FloatArray, FloatArray | None]:
        return shrunk_covariance_factor(self.O, self._floor, self.shrink_used)
