"""Adaptive HOD: the paper's social influence, a disintegrating force that follows the society's spread.

This is **not** the seed paper's HOD (that is :mod:`metaopt.optimizers.hod`, kept as
published). The social influence (Eq. 21-22) is the paper's; the noise of Eq. 23 is
replaced, and an opinion is only given up for a better one. Every individual holds an
opinion ``O_i`` with its value ``F_i``; each generation it forms a trial opinion ``T_i``
and adopts it if it is at least as good::

    SR_j    = dense rank of F, best = highest number, worst = 1             (paper)
    w_ij    = SR_j / d_ij,   d_ij = ||O_i - O_j||                             (Eq. 21, paper)
    T_i     = O_i + sum_j (O_j - O_i) w_ij / sum_j w_ij + xi_i,   j != i     (Eq. 22, paper)
    T_b     = O_b + xi_b     for the best individual(s) b (no drift)
    q_i     = (n - 1 - k_i) / (n - 1)  in [0, 1],  k_i = ordinal rank of F_i (0 = best, ties by index)
    phi_i   = mean_{j != i} exp(-|q_i - q_j| / tau)                           (rank-gap consensus)
    s_k     = max(std_i O_ik, eps_k),  the society's spread in dimension k
    xi_ik   ~ N(0, sigma_ik^2),   sigma_ik = S_t phi_i s_k                    (replaces Eq. 23)
    (O_i, F_i) <- (T_i, f(T_i))   if f(T_i) <= F_i                             (selection)
    S_{t+1} = S_t exp(a (p_t - p*) / (1 - p*)),  p_t = share of trials adopted (success rule)

What it changes from the paper and why:

* **Noise proportional to the spread.** The paper's ``sigma_i = S sum_j exp(-|f_i - f_j|)``
  grows to ``S (n - 1)`` as the fitness values agree, so the disintegrating force is
  largest exactly when the society has converged and the reachable precision is set by
  ``S`` (measured: 24x the noise floor on the IMU accelerometer problem). Here the noise
  is a multiple ``S_t`` of the society's spread per dimension: large while opinions
  disagree, vanishing as they agree, scaled per dimension (a diagonal step-size
  adaptation, as in evolution strategies) and independent of the coordinates' units.
* **Rank gaps instead of fitness gaps.** ``|f_i - f_j|`` depends on the units of ``f``
  (``S`` had to be re-tuned per problem). The rank positions ``q`` keep the paper's idea
  (an individual whose fitness is close to many others' is pushed harder) without a
  scale; ``phi_i`` lies in ``[exp(-1/tau), 1]``. The positions come from the ordinal rank
  (ties broken by index; the drift's ``SR`` stays the paper's dense rank), so ``phi`` is a
  lookup in a table computed once per run, not an ``(n, n)`` exponential per generation.
* **Selection.** In the paper every opinion moves every generation, good move or bad, so
  the society keeps no memory of where it was good, and a spread-following noise with a
  fixed ``S`` either collapses the society before it arrives (measured: shifted 10-D
  Sphere stalls at 20 with ``S`` = 1.5) or keeps it from converging (``S`` = 4): the
  spread shrinks at a rate set by the dynamics, not by progress. With selection the
  society is the set of the best opinions each individual has held, so the spread
  shrinks only as better opinions are found closer together (the mechanism of DE).
  A ``+inf`` value (NaN or inf objective) is never adopted over a finite one.
* **Success rule for S.** Which ``S`` balances the averaging's contraction depends on
  the dimension and the landscape; Rechenberg's rule (the step grows when more than a
  share ``p*`` of the trials succeed, shrinks otherwise; here in the smooth form of
  Kern et al. 2004) tunes it on line, so ``strength`` is only the start value.
  ``adaptation = 0`` keeps ``S`` fixed. ``S_t`` is kept in ``[1e-3, 20]``.
* **The best individual(s) search around themselves** (the paper freezes them): their
  trial is their opinion plus noise, no drift toward the worse.
* ``eps_k = spread_floor * (upper_k - lower_k)`` keeps the noise from being exactly zero
  when every opinion coincides.

As :mod:`metaopt.optimizers.hod` (full topology): synchronous update from one snapshot,
``d_ij = 0`` pairs skipped, ``+inf`` ranked worst, opinions uniform in the box
(individual 0 at ``x0``), every trial clipped to the box. The first generation evaluates
the initial opinions.

**Covariance noise.** ``noise="covariance"`` (default) draws ``xi_i = S_t phi_i L z_i``
with ``L L^T`` the society's covariance (plus ``diag(eps^2)``), so the noise follows
correlated valleys; its marginal standard deviations are the ``sigma_ik`` above.
``noise="diagonal"`` draws per dimension as written above. Measured on the IMU
accelerometer problem with the paper's sqrt cost (tri9, 20,000 evaluations, seeds 0-2):
diagonal noise stalled at 38-61x the floor, covariance noise reached 1.08, 31, 71x
(``tau = 0.25``) and 1.002x on all three (``tau = 0.1``).

Defaults: ``popsize = 50`` (as ``hod``), ``strength = 2.5`` (about the fixed ``S`` that
neither collapses nor stalls on 10-D Sphere; the success rule takes over from there),
``tau = 0.1`` (the sqrt-cost figures above; ``tau = 0.05`` also reached 1.001-1.002x but
left shifted 10-D Rastrigin at 23-36 after 20,000 evaluations against 6-14 at 0.1),
``p* = 0.2`` (Rechenberg's 1/5), ``a = 1``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer
from metaopt.optimizers.hod import BoolArray, influence_weights, opinion_distances, opinion_drift
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

NoiseShape = Literal["covariance", "diagonal"]

S_MIN, S_MAX = 1e-3, 20.0
"""The adapted strength ``S_t`` is kept within these limits."""


# -- pure kernels -------------------------------------------------------------------------
def rank_positions(rank: FloatArray) -> FloatArray:
    """``q_i = (SR_i - 1) / (max SR - 1)`` ``(n,)`` in ``[0, 1]`` (1 = best); all 0 when every rank is equal."""
    top = float(rank.max())
    if top <= 1.0:
        return np.zeros_like(rank)
    return (rank - 1.0) / (top - 1.0)


def ordinal_rank(f: FloatArray) -> NDArray[np.intp]:
    """``k`` ``(n,)``: position of each value in the stable ascending order of ``f`` (0 = best, ties by index)."""
    k = np.empty(f.size, dtype=np.intp)
    k[np.argsort(f, kind="stable")] = np.arange(f.size)
    return k


def dense_and_ordinal_rank(f: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
    """``(SR, k)`` from one stable sort: :func:`~metaopt.optimizers.hod.social_rank` and :func:`ordinal_rank`."""
    n = f.size
    order = np.argsort(f, kind="stable")
    fs = f[order]
    new = np.empty(n, dtype=np.intp)
    new[0] = 0
    np.not_equal(fs[1:], fs[:-1], out=new[1:], casting="unsafe")
    dense = np.cumsum(new)  # 0 for the smallest value, +1 at each new distinct value
    rank = np.empty(n)
    rank[order] = dense[-1] + 1 - dense
    k = np.empty(n, dtype=np.intp)
    k[order] = np.arange(n)
    return rank, k


def rank_gap_consensus(q: FloatArray, tau: float) -> FloatArray:
    """``phi_i = mean_{j != i} exp(-|q_i - q_j| / tau)`` ``(n,)``; 1 for a single individual."""
    n = q.size
    if n < 2:
        return np.ones(n)
    E = np.exp(-np.abs(q[:, None] - q[None, :]) / tau)
    return (E.sum(axis=1) - 1.0) / (n - 1)  # the diagonal term exp(0) = 1 removed


def society_spread(O: FloatArray, floor: FloatArray) -> FloatArray:
    """``max(std_i O_ik, floor_k)`` ``(d,)``: the population's spread per dimension, never below ``floor``."""
    return np.maximum(O.std(axis=0), floor)


def spread_sigma(phi: FloatArray, spread: FloatArray, strength: float) -> FloatArray:
    """``sigma_ik = S phi_i s_k`` ``(n, d)``."""
    return strength * phi[:, None] * spread[None, :]


def covariance_factor(O: FloatArray, floor: FloatArray) -> tuple[FloatArray, FloatArray | None]:
    """``(spread, L)``: :func:`society_spread` of ``O`` and ``L`` with ``L L^T = Cov(O) + diag(floor^2)``.

    Population covariance (``ddof = 0``); ``L`` is ``None`` when the Cholesky factorisation
    fails (a covariance that is not positive definite in floating point).
    """
    n, d = O.shape
    Oc = O - O.sum(axis=0) * (1.0 / n)
    C = Oc.T @ Oc
    C *= 1.0 / n
    var = C.diagonal().copy()
    C.flat[:: d + 1] += floor * floor  # the diagonal
    spread = np.sqrt(np.maximum(var, 0.0, out=var), out=var)
    np.maximum(spread, floor, out=spread)
    try:
        return spread, np.linalg.cholesky(C)
    except np.linalg.LinAlgError:
        return spread, None


def covariance_noise(O: FloatArray, floor: FloatArray, z: FloatArray) -> FloatArray:
    """``L z_i`` ``(n, d)`` for ``z`` ``(n, d)`` standard normal, ``L`` of :func:`covariance_factor`.

    Falls back to the diagonal (``z`` times the per-dimension spread) when ``L`` is ``None``.
    """
    spread, L = covariance_factor(O, floor)
    return z * spread if L is None else z @ L.T


def consensus_table(n: int, tau: float) -> FloatArray:
    """:func:`rank_gap_consensus` of the ``n`` positions ``q = k / (n - 1)``, indexed by ``n - 1 - k``.

    With ordinal ranks ``k`` the positions are always these ``n`` values, so ``phi`` is a
    table lookup instead of an ``(n, n)`` exponential per generation.
    """
    return rank_gap_consensus(np.arange(n, dtype=float) / max(n - 1, 1), tau)


def success_rule(S: float, success: float, target: float, adaptation: float) -> float:
    """``S exp(a (p - p*) / (1 - p*))``, kept in ``[S_MIN, S_MAX]``."""
    return min(max(S * math.exp(adaptation * (success - target) / (1.0 - target)), S_MIN), S_MAX)


def adopt_better(
    O: FloatArray, F: FloatArray, T: FloatArray, f: FloatArray
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Greedy selection: ``(O_i, F_i) <- (T_i, f_i)`` where ``f_i <= F_i``; returns new ``(O, F, adopted)``.

    ``+inf`` never replaces a finite ``F_i`` (``inf <= finite`` is False); an ``+inf`` trial
    may replace an ``+inf`` opinion, so an individual in a non-finite region keeps moving.
    """
    adopted = f <= F
    return np.where(adopted[:, None], T, O), np.where(adopted, f, F), adopted


def trial_opinions(
    O: FloatArray, drift: FloatArray, xi: FloatArray, best: BoolArray, lower: FloatArray, upper: FloatArray
) -> FloatArray:
    """``T_i = O_i + drift_i + xi_i``, no drift for ``best``, clipped to the box; all ``(n, d)``."""
    T = O + xi
    T += drift * (~best)[:, None]
    np.minimum(T, upper, out=T)
    return np.maximum(T, lower, out=T)


# -- the optimiser ------------------------------------------------------------------------
@register_optimizer("hod_adaptive")
class HODAdaptive(Optimizer):
    """HOD with spread-following noise, rank gaps, selection and a success rule for ``S``.

    Parameters
    ----------
    popsize
        Number of individuals ``n`` (at least 2).
    strength
        ``S_0``: the initial noise as a multiple of the society's spread per dimension.
    tau
        Width of the rank-gap kernel ``exp(-|q_i - q_j| / tau)`` (rank positions in ``[0, 1]``).
    target_success
        ``p*``: the share of adopted trials at which ``S`` stays put.
    adaptation
        ``a``: the rate of the success rule; 0 keeps ``S`` fixed at ``strength``.
    spread_floor
        Lower limit of the spread, as a fraction of the box width per dimension.

    Run state after :meth:`setup`: ``O`` ``(n, d)`` opinions held and ``F`` ``(n,)`` their
    values (``+inf`` before the first tell), ``T`` the trials to evaluate next, ``S`` the
    current strength; after each tell ``sigma`` ``(n, d)``, ``spread`` ``(d,)``,
    ``adopted`` ``(n,)`` and ``success`` (the share adopted).
    """

    def __init__(
        self,
        popsize: int = 50,
        strength: float = 2.5,
        tau: float = 0.1,
        target_success: float = 0.2,
        adaptation: float = 1.0,
        noise: NoiseShape = "covariance",
        spread_floor: float = 1e-12,
    ) -> None:
        self.popsize: int | None = popsize  # None is hod_scaled's (its own rule); checked in _setup
        self.noise = noise
        self.strength = strength
        self.tau = tau
        self.target_success = target_success
        self.adaptation = adaptation
        self.spread_floor = spread_floor

    def _setup(self) -> None:
        n = self.popsize
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise MetaoptError(f"hod_adaptive: popsize must be an integer of at least 2, got {n!r}")
        if not self.strength > 0:
            raise MetaoptError(f"hod_adaptive: strength must be positive, got {self.strength!r}")
        if not self.tau > 0:
            raise MetaoptError(f"hod_adaptive: tau must be positive, got {self.tau!r}")
        if not 0 < self.target_success < 1:
            raise MetaoptError(f"hod_adaptive: target_success must lie in (0, 1), got {self.target_success!r}")
        if not self.adaptation >= 0:
            raise MetaoptError(f"hod_adaptive: adaptation must be non-negative, got {self.adaptation!r}")
        if self.noise not in ("covariance", "diagonal"):
            raise MetaoptError(f"hod_adaptive: noise must be 'covariance' or 'diagonal', got {self.noise!r}")
        if not self.spread_floor >= 0:
            raise MetaoptError(f"hod_adaptive: spread_floor must be non-negative, got {self.spread_floor!r}")
        self._start_society(int(n))

    def _start_society(self, n: int) -> None:
        """The initial society of ``n`` individuals (``hod_scaled`` sizes ``n`` its own way)."""
        self._floor = float(self.spread_floor) * (self.upper - self.lower)
        self._phi_table = consensus_table(n, float(self.tau))
        self.O = self.rng.uniform(self.lower, self.upper, size=(n, self.dim))  # opinions O_i(0)
        if self.x0 is not None:
            self.O[0] = self.x0
        self.F = np.full(n, np.inf)
        self.T = self.O.copy()  # the first generation evaluates the initial opinions
        self.S = float(self.strength)
        self.spread = society_spread(self.O, self._floor)
        self._phi = np.zeros(n)
        self._S_used = 0.0
        self.adopted = np.zeros(n, dtype=bool)
        self.success = float("nan")
        self.generation = 0

    def _covariance_factor(self) -> tuple[FloatArray, FloatArray | None]:
        """``(spread, L)`` of the covariance noise: the society's own (``hod_scaled`` shrinks it)."""
        return covariance_factor(self.O, self._floor)

    @property
    def sigma(self) -> FloatArray:
        """``sigma_ik`` ``(n, d)`` of the last generation: the marginal standard deviations of ``xi``."""
        return spread_sigma(self._phi, self.spread, self._S_used)

    def _ask(self) -> FloatArray:
        return self.T.copy()  # a caller that edits the array cannot corrupt the society

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        self.O, self.F, self.adopted = adopt_better(self.O, self.F, X, f)
        if self.generation > 0:  # the first generation is the initial society, not trials
            self.success = np.count_nonzero(self.adopted & (f < np.inf)) / len(f)
            self.S = success_rule(self.S, self.success, float(self.target_success), float(self.adaptation))
        self.generation += 1
        rank, k = dense_and_ordinal_rank(self.F)  # SR_j (as social_rank) and the ordinal rank
        W = influence_weights(rank, opinion_distances(self.O), None)  # Eq. 21, everyone else (d_ii = 0)
        phi = self._phi_table[len(rank) - 1 - k]  # phi_i by lookup: q_i from the ordinal rank
        z = self.rng.standard_normal(self.O.shape)
        if self.noise == "covariance":
            self.spread, L = self._covariance_factor()
            xi = (self.S * phi)[:, None] * (z @ L.T) if L is not None else spread_sigma(phi, self.spread, self.S) * z
        else:
            self.spread = society_spread(self.O, self._floor)
            xi = spread_sigma(phi, self.spread, self.S) * z
        self._phi, self._S_used = phi, self.S
        best = self.F == self.F.min()
        self.T = trial_opinions(self.O, opinion_drift(self.O, W), xi, best, self.lower, self.upper)
