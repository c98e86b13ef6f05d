"""Textbook test functions as pure vectorised kernels ``f(Z: (n, d)) -> (n,)``.

Every kernel takes the points ``Z`` as a float array of shape ``(n, d)`` (one row per
point, any ``d >= 1``; Rosenbrock needs ``d >= 2``) and returns their values, shape
``(n,)``. They are the unshifted, unrotated functions of the cited sources, on the
textbook coordinates; :mod:`problems.functions.instance` builds shifted and rotated
instances on top of them.

Where a formula has terms that cancel at the optimum (Rastrigin, Ackley, Griewank) it is
written as a sum of non-negative parts, algebraically identical to the textbook form, so
that the optimum value is exactly ``0.0`` in floating point and no point evaluates below it.

References
----------
.. [VLSE] S. Surjanovic, D. Bingham, "Virtual Library of Simulation Experiments: Test
   Functions and Datasets", Simon Fraser University, https://www.sfu.ca/~ssurjano/optimization.html
.. [BBOB] N. Hansen, S. Finck, R. Ros, A. Auger, "Real-parameter black-box optimization
   benchmarking 2009: noiseless functions definitions", INRIA RR-6829 (2009).
"""

from __future__ import annotations

import numpy as np

from metaopt.space import FloatArray

SCHWEFEL_CONSTANT = 418.9829
"""The constant of Schwefel 2.26 as usually printed ([VLSE]); ``418.98288727243...`` exactly."""

SCHWEFEL_Z_OPT = 420.96874635998203
"""Per-coordinate minimiser of Schwefel 2.26: root of ``sin(sqrt z) + sqrt(z)/2 cos(sqrt z)``
(computed with mpmath to 30 digits, rounded to the nearest double)."""

SCHWEFEL_BOUND = 500.0
"""Schwefel 2.26 is defined on ``[-500, 500]^d``; outside it the formula keeps decreasing."""

STYBLINSKI_TANG_Z_OPT = -2.903534027771177
"""Per-coordinate minimiser of Styblinski-Tang: root of ``4 z^3 - 32 z + 5`` (mpmath, 30 digits)."""


def sphere(Z: FloatArray) -> FloatArray:
    """Sphere (De Jong's F1): ``f(z) = sum_i z_i^2``; minimum 0 at ``z = 0`` ([VLSE]).

    Z : (n, d) -> (n,)
    """
    return np.sum(Z * Z, axis=1)


def ellipsoid(Z: FloatArray) -> FloatArray:
    """Separable ellipsoid, condition 1e6: ``f(z) = sum_i 10^(6 (i-1)/(d-1)) z_i^2``.

    [BBOB] f2 without its oscillation transform; minimum 0 at ``z = 0``. For ``d = 1`` the
    single weight is 1. Z : (n, d) -> (n,)
    """
    return np.sum(_ellipsoid_weights(Z.shape[1]) * Z * Z, axis=1)


def bent_cigar(Z: FloatArray) -> FloatArray:
    """Bent cigar: ``f(z) = z_1^2 + 10^6 sum_{i>=2} z_i^2`` ([BBOB] f12, CEC 2017 F1).

    Minimum 0 at ``z = 0``. Z : (n, d) -> (n,)
    """
    return Z[:, 0] ** 2 + 1e6 * np.sum(Z[:, 1:] ** 2, axis=1)


def rastrigin(Z: FloatArray) -> FloatArray:
    """Rastrigin: ``f(z) = 10 d + sum_i (z_i^2 - 10 cos(2 pi z_i))``; minimum 0 at ``z = 0``.

    L. A. Rastrigin, "Systems of extremal control" (1974); the d-dimensional form of
    H. Mühlenbein, M. Schomisch, J. Born, Parallel Computing 17 (1991) 619-632 ([VLSE]).
    Computed as ``sum_i (z_i^2 + 10 (1 - cos(2 pi z_i)))``. Z : (n, d) -> (n,)
    """
    return np.sum(Z * Z + 10.0 * (1.0 - np.cos(2.0 * np.pi * Z)), axis=1)


def rosenbrock(Z: FloatArray) -> FloatArray:
    """Rosenbrock: ``f(z) = sum_{i<d} 100 (z_{i+1} - z_i^2)^2 + (1 - z_i)^2``; minimum 0 at ``z = 1``.

    H. H. Rosenbrock, The Computer Journal 3 (1960) 175-184; the chained d-dimensional
    form of [VLSE]. Needs ``d >= 2``. Z : (n, d) -> (n,)
    """
    head, tail = Z[:, :-1], Z[:, 1:]
    return np.sum(100.0 * (tail - head * head) ** 2 + (1.0 - head) ** 2, axis=1)


def ackley(Z: FloatArray) -> FloatArray:
    """Ackley: ``f(z) = -20 exp(-0.2 sqrt(mean z_i^2)) - exp(mean cos(2 pi z_i)) + 20 + e``.

    D. H. Ackley, "A connectionist machine for genetic hillclimbing" (1987); the
    d-dimensional form of T. Bäck, "Evolutionary Algorithms in Theory and Practice" (1996)
    ([VLSE], a=20, b=0.2, c=2 pi). Minimum 0 at ``z = 0``. Computed as
    ``20 (1 - exp(-0.2 r)) + (e - exp(mean cos))``. Z : (n, d) -> (n,)
    """
    r = np.sqrt(np.mean(Z * Z, axis=1))
    c = np.mean(np.cos(2.0 * np.pi * Z), axis=1)
    return 20.0 * (1.0 - np.exp(-0.2 * r)) + (np.exp(1.0) - np.exp(c))


def griewank(Z: FloatArray) -> FloatArray:
    """Griewank: ``f(z) = 1 + sum_i z_i^2 / 4000 - prod_i cos(z_i / sqrt(i))``; minimum 0 at ``z = 0``.

    A. O. Griewank, J. Optimization Theory and Applications 34 (1981) 11-39 ([VLSE]).
    Z : (n, d) -> (n,)
    """
    i = np.arange(1, Z.shape[1] + 1, dtype=float)
    return np.sum(Z * Z, axis=1) / 4000.0 + (1.0 - np.prod(np.cos(Z / np.sqrt(i)), axis=1))


def schwefel(Z: FloatArray) -> FloatArray:
    """Schwefel 2.26: ``f(z) = 418.9829 d - sum_i z_i sin(sqrt|z_i|)`` on ``[-500, 500]^d``.

    H.-P. Schwefel, "Numerical Optimization of Computer Models" (1981), problem 2.26
    ([VLSE]). Minimum ``d * 1.2727e-5`` (the printed constant is rounded) at
    ``z_i = 420.9687...``. Outside ``[-500, 500]`` the formula takes lower values, so use
    :func:`schwefel_walled` where points can leave the domain. Z : (n, d) -> (n,)
    """
    return SCHWEFEL_CONSTANT * Z.shape[1] - np.sum(Z * np.sin(np.sqrt(np.abs(Z))), axis=1)


def schwefel_walled(Z: FloatArray) -> FloatArray:
    """Schwefel 2.26 extended to all of R^d so that its domain minimum stays the global one.

    ``f(z) = schwefel(clip(z, -500, 500)) + sum_i max(0, |z_i| - 500)^2``: inside the
    domain it is the textbook function; outside, the value at the nearest domain point plus
    the squared distance to the domain (continuous, like the boundary penalty of [BBOB] f20).
    Z : (n, d) -> (n,)
    """
    clipped = np.clip(Z, -SCHWEFEL_BOUND, SCHWEFEL_BOUND)
    excess = np.maximum(np.abs(Z) - SCHWEFEL_BOUND, 0.0)
    return schwefel(clipped) + np.sum(excess * excess, axis=1)


def styblinski_tang(Z: FloatArray) -> FloatArray:
    """Styblinski-Tang: ``f(z) = 1/2 sum_i (z_i^4 - 16 z_i^2 + 5 z_i)``.

    M. A. Styblinski, T.-S. Tang, Neural Networks 3 (1990) 467-483 ([VLSE]). Minimum
    ``-39.16616570377142 d`` at ``z_i = -2.903534...``, the global minimum over all of R^d
    (the quartic term dominates). Z : (n, d) -> (n,)
    """
    Z2 = Z * Z
    return 0.5 * np.sum(Z2 * Z2 - 16.0 * Z2 + 5.0 * Z, axis=1)


# -- residual forms: f(z) = sum_j r_j(z)^2, for least-squares solvers --------------------------
def sphere_residuals(Z: FloatArray) -> FloatArray:
    """Residuals of :func:`sphere`: ``r = z``. Z : (n, d) -> (n, d)"""
    return Z.copy()


def ellipsoid_residuals(Z: FloatArray) -> FloatArray:
    """Residuals of :func:`ellipsoid`: ``r_i = 10^(3 (i-1)/(d-1)) z_i``. Z : (n, d) -> (n, d)"""
    return np.sqrt(_ellipsoid_weights(Z.shape[1])) * Z


def bent_cigar_residuals(Z: FloatArray) -> FloatArray:
    """Residuals of :func:`bent_cigar`: ``r = (z_1, 10^3 z_2, ..., 10^3 z_d)``. Z : (n, d) -> (n, d)"""
    R = 1e3 * Z
    R[:, 0] = Z[:, 0]
    return R


def rosenbrock_residuals(Z: FloatArray) -> FloatArray:
    """Residuals of :func:`rosenbrock`: ``10 (z_{i+1} - z_i^2)`` and ``1 - z_i``, i < d.

    Z : (n, d) -> (n, 2 (d - 1))
    """
    head, tail = Z[:, :-1], Z[:, 1:]
    return np.concatenate([10.0 * (tail - head * head), 1.0 - head], axis=1)


def _ellipsoid_weights(d: int) -> FloatArray:
    return 10.0 ** (6.0 * np.arange(d) / (d - 1)) if d > 1 else np.ones(1)
