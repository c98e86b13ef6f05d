"""Data moments that make the squared norm cost O(1) per evaluation in the number of samples.

The squared residual cost of Tedaldi et al. (ICRA 2014) for a candidate ``(K, b)``::

    C = (1/N) sum_i (||K (y_i - b)||^2 - G^2)^2

is a polynomial in the parameters whose coefficients are moments of the data up to fourth
order. With the data centred (``z = y - c``, ``d = b - c``, ``Q = K^T K``) the per-sample
residual is linear in a 10-vector of features of the sample::

    p(z) = theta . f(z),   f(z) = [z_x^2, z_y^2, z_z^2, z_x z_y, z_x z_z, z_y z_z, z_x, z_y, z_z, 1]
    theta = [Q_xx, Q_yy, Q_zz, 2 Q_xy, 2 Q_xz, 2 Q_yz, -2 Q d, d^T Q d - G^2]

so ``C = theta^T (F^T F / N) theta``. Instead of the 10x10 moment matrix ``F^T F / N`` we
keep its triangular factor ``R`` from a QR decomposition of ``F / sqrt(N)`` (``R^T R``
equals the moment matrix but is formed without squaring the conditioning), and
``C = ||R theta||^2``. The 10 numbers ``R theta`` are themselves a residual vector with
the same sum of squares, which least-squares solvers can use: computed once per data set,
each evaluation costs a few hundred flops whatever ``N`` is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from metaopt.space import FloatArray
from problems.imu.fit.bounds import data_bounds
from problems.imu.model.triad import SYM_INDEX, gram, params_to_Kb


def features(Z: FloatArray) -> FloatArray:
    """The 10 features ``f(z)`` (N, 10) of centred samples ``Z`` (N, 3).

    Column-major (Fortran order), the layout LAPACK's QR works in, so :meth:`NormMoments.from_samples`
    factors it in place without the transposed copy ``numpy.linalg.qr`` makes.
    """
    Z = np.asarray(Z, dtype=float)
    F = np.empty((Z.shape[0], 10), order="F")
    for k, (i, j) in enumerate(SYM_INDEX):
        np.multiply(Z[:, i], Z[:, j], out=F[:, k])
    F[:, 6:9] = Z
    F[:, 9] = 1.0
    return F


def coefficients(K: FloatArray, b: FloatArray, center: FloatArray, gravity: float) -> FloatArray:
    """``theta`` (n, 10) of candidates ``K`` (n, 3, 3), ``b`` (n, 3) for data centred on ``center``."""
    Q = gram(K)
    d = np.asarray(b, dtype=float) - np.asarray(center, dtype=float)
    sym = np.stack([Q[:, i, j] * (1.0 if i == j else 2.0) for i, j in SYM_INDEX], axis=1)
    lin = -2.0 * np.einsum("nij,nj->ni", Q, d)
    const = np.einsum("ni,nij,nj->n", d, Q, d) - float(gravity) ** 2
    return np.concatenate([sym, lin, const[:, None]], axis=1)


@dataclass(frozen=True)
class NormMoments:
    """Moments of one data set for the squared norm cost.

    Attributes
    ----------
    center : (3,) array
        The sample mean the data were centred on (raw units).
    R : (10, 10) array
        Upper-triangular factor with ``R^T R = F^T F / N`` (``F`` the features, N samples).
    n_samples : int
        ``N``.
    """

    center: FloatArray
    R: FloatArray
    n_samples: int

    @classmethod
    def from_samples(cls, Y: FloatArray) -> NormMoments:
        """Moments of samples ``Y`` (N, 3), in raw units. One O(N) pass and a QR of (N, 10)."""
        Y = np.asarray(Y, dtype=float)
        c = Y.mean(axis=0)
        F = features(Y - c)
        F /= np.sqrt(Y.shape[0])
        if F.shape[0] < F.shape[1]:
            R = np.asarray(np.linalg.qr(F, mode="r"))
        else:  # LAPACK dgeqrf in place on the column-major features (what numpy.linalg.qr calls, after a copy)
            from scipy.linalg import lapack  # imported on use: scipy.linalg costs 0.2 s at start-up

            qr, _, _, info = lapack.dgeqrf(F, overwrite_a=1)
            if info != 0:
                raise np.linalg.LinAlgError(f"dgeqrf failed (info={info})")
            R = np.triu(qr[: F.shape[1]])
        return cls(center=c, R=R, n_samples=int(Y.shape[0]))

    def residuals(self, K: FloatArray, b: FloatArray, gravity: float) -> FloatArray:
        """``R theta`` (n, 10); their sum of squares is the mean squared norm residual."""
        return coefficients(K, b, self.center, gravity) @ self.R.T

    def cost(self, K: FloatArray, b: FloatArray, gravity: float) -> FloatArray:
        """``(1/N) sum_i (||K (y_i - b)||^2 - G^2)^2`` (n,) in (calibrated unit)^4."""
        r = self.residuals(K, b, gravity)
        return np.einsum("ni,ni->n", r, r)


def calibrate_accelerometer(acc_static: FloatArray, gravity: float) -> tuple[FloatArray, float]:
    """tri9 accelerometer parameters (9,) and their mean squared norm cost, by LM on static samples.

    Solved in the unit cube of :func:`problems.imu.fit.bounds.data_bounds` (``trf``, the box as
    bounds) from its centre, on the 10 moment residuals (O(1) per evaluation). ``gravity``
    is the local gravity in m/s^2.
    """
    from scipy.optimize import least_squares  # imported on use: scipy.optimize is slow to import

    lo, hi = data_bounds(acc_static, gravity, 9)
    mom = NormMoments.from_samples(acc_static)
    width = hi - lo

    def fun(u: FloatArray) -> FloatArray:
        K, b = params_to_Kb((lo + u * width)[None, :], "tri9")
        return mom.residuals(K, b, gravity)[0]

    sol = least_squares(fun, np.full(9, 0.5), bounds=(0.0, 1.0), xtol=1e-12, ftol=1e-12, gtol=1e-12)
    x = np.asarray(lo + sol.x * width)
    return x, float(2.0 * sol.cost)  # scipy's cost is half the sum of squares


__all__ = ["NormMoments", "calibrate_accelerometer", "coefficients", "features"]
