"""Cramer-Rao bound of the identifiable IMU calibration models (docs/IMU.md section 7).

For residuals ``r(theta)`` of measurements with Gaussian noise of covariance ``C`` the
Fisher information is ``J^T C^-1 J`` (``J = dr/dtheta`` at the truth), and every unbiased
estimator has ``cov >= (J^T C^-1 J)^-1``; with white noise of one level ``sigma`` this is
``sigma^2 (J^T J)^-1``. Maximum likelihood attains it asymptotically (Panahandeh, Skog,
Jansson, IPIN 2010; Skog and Handel 2006). Generic kernels: :func:`jacobian` (central
differences, one vectorised batch), :func:`crb_covariance`; :class:`CramerRao` holds the
result and gives z-scores.

Accelerometer (tri9, Tedaldi et al. ICRA 2014). A static sample is ``y_i = K^-1 G v_i + b + n_i``
with an unknown unit direction ``v_i`` per sample and white noise ``n_i`` of ``sigma`` counts
per axis. The direction is a nuisance: eliminating it leaves, to first order, the radial
residual ``e_i = ||K (y_i - b)|| - G`` with standard deviation ``s_i = sigma ||K^T v_i||``
(m/s^2), so the bound is ``(J^T diag(s^-2) J)^-1`` with ``J = de/dtheta``
(:func:`accel_crb`). Rounding to counts adds ``1/12`` count^2 to ``sigma^2``.

Gyroscope (gravity method, Tedaldi et al.; :mod:`problems.imu.fit.gyro`). The residual of
transition ``k`` is ``e_k = R_k^T u_k - u_k+1``. White gyro noise ``n_j`` (counts) perturbs
the integrated rotation by ``dphi_k = sum_j w_j C_j K_g n_j`` in the end frame (``C_j`` the
rotation from the body frame at sample ``j`` to the end, ``w_j`` the trapezoid weight of
sample ``j``), hence ``de_k = [R_k^T u_k]_x dphi_k``; the noise of the static means behind
``u_k`` adds ``R_k^T du_k - du_k+1`` (:func:`gyro_residual_covariance`). Each ``e_k`` lies in
the plane orthogonal to ``R_k^T u_k`` (to first order), so residuals and Jacobian are
projected on that plane (2 numbers per transition) before the bound is formed
(:func:`gyro_crb`). The still-period gyro bias enters as a nuisance with the prior
information ``N_init / sigma^2`` per axis.

Units: raw counts for samples and biases, m/s^2 (accelerometer) and rad/s (gyro) for
calibrated values, the parameters in their problem's units.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray
from problems.imu.model.kinematics import (
    Motions,
    _quat_multiply_into,
    gravity_residuals,
    quat_to_matrix,
    rk4_step_propagators,
)
from problems.imu.model.triad import TRI9, paper_K, param_names, params_to_Kb, squared_norms

NORM_JACOBIAN_CHUNK = 16384  # samples per batch of norm_jacobian: its arrays stay in the cache
COVARIANCE_CHUNK = 1 << 18  # transitions times samples per chunk of transition_covariance (18 MB of matrices)
QUANTIZATION_VARIANCE = 1.0 / 12.0  # count^2: rounding to integer counts (uniform error of width 1)


# -- generic kernels -------------------------------------------------------------------------
def jacobian(fun: Callable[[FloatArray], FloatArray], x: ArrayLike, step: ArrayLike) -> FloatArray:
    """Central-difference Jacobian ``dr/dx`` (m, d) of a vectorised residual ``fun(X (n, d)) -> (n, m)``.

    ``step`` (d,) or scalar: absolute step per coordinate. All ``2 d`` points go in one call.
    """
    x = np.asarray(x, dtype=float)
    h = np.broadcast_to(np.asarray(step, dtype=float), x.shape)
    if not np.all(h > 0):
        raise MetaoptError("jacobian: every step must be positive")
    E = np.diag(h)
    R = np.asarray(fun(np.vstack([x + E, x - E])), dtype=float).reshape(2 * x.size, -1)
    return np.asarray((R[: x.size] - R[x.size :]).T / (2.0 * h[None, :]))


def norm_jacobian(x9: FloatArray, Y: FloatArray, gravity: float, span: FloatArray) -> FloatArray:
    """d(||K (y - b)|| - g)/dx of the tri9 parameters ``x9`` at the raw readings ``Y`` (n, 3), forward
    differences with steps relative to ``span`` (the readings' range per axis) and to the scales."""
    step = np.concatenate([1e-6 * np.maximum(span, 1e-12), 1e-6 * np.abs(x9[3:6]), np.full(3, 1e-6)])

    def resid(X: FloatArray, Ys: FloatArray) -> FloatArray:
        K, b = TRI9.Kb(X)
        # the 6 bias points share the solution's K: K y once per distinct K (the einsum is most of the time;
        # each row's sums are the same with fewer rows), and the norm as its sum of 3 squares in order (the
        # bits of np.linalg.norm, without its reduction over an axis of 3)
        uniq, inv = np.unique(K.reshape(K.shape[0], 9), axis=0, return_inverse=True)
        a = np.einsum("nij,sj->nsi", uniq.reshape(-1, 3, 3), Ys)[inv.ravel()]
        a -= np.einsum("nij,nj->ni", K, b)[:, None, :]
        return np.asarray(np.sqrt((a[..., 0] * a[..., 0] + a[..., 1] * a[..., 1]) + a[..., 2] * a[..., 2]) - gravity)

    # by chunks of samples: the 18 stencil points times N samples would otherwise be one (18, N, 3)
    # array and its temporaries (gigabytes at millions of samples); the rows do not depend on each other
    J = np.empty((Y.shape[0], x9.size))
    for s in range(0, Y.shape[0], NORM_JACOBIAN_CHUNK):
        Ys = Y[s : s + NORM_JACOBIAN_CHUNK]
        J[s : s + Ys.shape[0]] = jacobian(partial(resid, Ys=Ys), x9, step)
    return J


def crb_covariance(
    J: ArrayLike,
    *,
    sigma: float | ArrayLike = 1.0,
    noise_cov: ArrayLike | None = None,
    prior_information: ArrayLike | None = None,
) -> FloatArray:
    """Cramer-Rao bound ``(J^T C^-1 J + P)^-1`` (d, d) for residuals with Jacobian ``J`` (m, d).

    ``C`` is ``noise_cov`` (m, m) when given, else ``diag(sigma^2)`` (``sigma`` a scalar or
    (m,), in the residuals' unit); ``P`` an optional prior information matrix (d, d), e.g.
    from a separate measurement of some parameters. Raises when the information matrix is
    singular: some direction of the parameters is not identifiable from these residuals.
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 2:
        raise MetaoptError(f"crb_covariance: J must be (m, d), got shape {J.shape}")
    if noise_cov is None:
        s = np.broadcast_to(np.asarray(sigma, dtype=float), (J.shape[0],))
        if not np.all(s > 0):
            raise MetaoptError("crb_covariance: the noise standard deviations must be positive")
        Jw = J / s[:, None]
    else:
        C = np.asarray(noise_cov, dtype=float)
        if C.shape != (J.shape[0], J.shape[0]):
            raise MetaoptError(f"crb_covariance: noise_cov must be ({J.shape[0]}, {J.shape[0]}), got {C.shape}")
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            raise MetaoptError("crb_covariance: noise_cov is not positive definite") from None
        Jw = np.linalg.solve(L, J)  # whitened: L^-1 J
    F = Jw.T @ Jw
    if prior_information is not None:
        F = F + np.asarray(prior_information, dtype=float)
    # scale to unit diagonal before inverting: parameters differ by orders of magnitude
    d = np.sqrt(np.diag(F))
    if not np.all(d > 0):
        raise MetaoptError("crb_covariance: a parameter has zero information (the residuals do not depend on it)")
    Fn = F / np.outer(d, d)
    if np.linalg.cond(Fn) > 1e12:
        raise MetaoptError(
            "crb_covariance: the Fisher information is singular (condition number above 1e12): some direction "
            "of the parameters is not identifiable (e.g. the 12-parameter norm model); use an identifiable model"
        )
    return np.asarray(np.linalg.inv(Fn) / np.outer(d, d))


@dataclass(frozen=True)
class CramerRao:
    """A Cramer-Rao bound: covariance (d, d), standard deviations (d,) and parameter names."""

    cov: FloatArray
    names: tuple[str, ...]

    @property
    def sd(self) -> FloatArray:
        """Standard deviations (d,), the square roots of the diagonal."""
        return np.asarray(np.sqrt(np.diag(self.cov)))

    def z_scores(self, estimate: ArrayLike, truth: ArrayLike) -> FloatArray:
        """``(estimate - truth) / sd`` (d,) per parameter."""
        return np.asarray((np.asarray(estimate, dtype=float) - np.asarray(truth, dtype=float)) / self.sd)


# -- accelerometer -------------------------------------------------------------------------
def accel_norm_residuals(P: FloatArray, Y: FloatArray, gravity: float, model: str = "tri9") -> FloatArray:
    """``||K (y_i - b)|| - G`` (n, N) in m/s^2 for parameters ``P`` (n, d) and raw samples ``Y`` (N, 3)."""
    K, b = params_to_Kb(P, model)
    return np.sqrt(np.maximum(squared_norms(K, b, Y), 0.0)) - gravity


def accel_crb(
    params: ArrayLike,
    Y: ArrayLike,
    gravity: float,
    noise: float,
    *,
    model: str = "tri9",
    quantized: bool = True,
) -> CramerRao:
    """Cramer-Rao bound of the accelerometer parameters from static samples ``Y`` (N, 3), raw counts.

    ``params`` (d,): the true parameters of ``model`` (tri9 for an identifiable bound; the
    12-parameter model raises, its information is singular); ``noise``: white-noise std per
    axis in counts, plus 1/12 count^2 when ``quantized``. Evaluated at the measured samples
    (the noise-free ones differ by O(noise), a relative change of about 1e-3).
    """
    p = np.asarray(params, dtype=float)
    Y = np.asarray(Y, dtype=float)
    var = noise**2 + (QUANTIZATION_VARIANCE if quantized else 0.0)
    if not var > 0:
        raise MetaoptError("accel_crb: the noise level must be positive")
    K, b = params_to_Kb(p[None, :], model)
    a = (Y - b[0]) @ K[0].T
    v = a / np.linalg.norm(a, axis=1, keepdims=True)
    s = np.sqrt(var) * np.linalg.norm(v @ K[0], axis=1)  # std of ||a|| - G per sample, m/s^2
    step = np.full(p.size, 1e-6)  # misalignments (dimensionless)
    step[:3], step[3:6] = 1e-3, 1e-6 * np.abs(p[3:6])  # biases in counts, scales relative
    J = jacobian(lambda X: accel_norm_residuals(X, Y, gravity, model), p, step)
    return CramerRao(crb_covariance(J, sigma=s), param_names(model))


# -- gyroscope -----------------------------------------------------------------------------
def motion_rotations(
    t: FloatArray, gyro: FloatArray, starts: ArrayLike, stops: ArrayLike, K: FloatArray, b: FloatArray
) -> tuple[Motions, FloatArray]:
    """Body-to-motion-start rotations (P, L + 1, 3, 3) at every sample of every transition.

    Entry ``[p, c]`` is the orientation of sample ``first_p + c`` relative to the start of
    transition ``p`` (``c = 0`` the identity), by the RK4 steps of
    :func:`problems.imu.model.kinematics.rk4_step_propagators`; entries past a transition's end repeat
    its last rotation. Also returns the :class:`~problems.imu.model.kinematics.Motions` used.
    """
    mot, q = motion_quaternions(t, gyro, starts, stops, K, b)
    return mot, quat_to_matrix(np.transpose(q, (1, 2, 0)))


def motion_quaternions(
    t: FloatArray,
    gyro: FloatArray,
    starts: ArrayLike,
    stops: ArrayLike,
    K: FloatArray,
    b: FloatArray,
    motions: Motions | None = None,
) -> tuple[Motions, FloatArray]:
    """The rotations of :func:`motion_rotations` as unit quaternions (L + 1, 4, P), time first: a quarter
    of the memory of the (P, L + 1, 3, 3) matrices, which :func:`transition_covariance` forms by chunks.
    ``motions``: the :class:`Motions` of these times and intervals when the caller has it."""
    mot = motions if motions is not None else Motions(t, np.asarray(starts), np.asarray(stops))
    w = (np.asarray(gyro, dtype=float) - b) @ np.asarray(K, dtype=float).T  # rad/s (N, 3)
    phi = rk4_step_propagators(w[mot.start].T, w[mot.end].T, mot.dt)  # (4, M)
    del w
    padded = np.zeros((mot.length, 4, mot.n))  # time first: each step below reads and writes contiguous rows
    padded[:, 0] = 1.0
    padded[mot.col, :, mot.row] = phi.T
    del phi
    q = np.zeros((mot.length + 1, 4, mot.n))
    q[0, 0] = 1.0
    tmp = np.empty(mot.n)
    for c in range(mot.length):  # sequential in time, vectorised over transitions, into preallocated rows
        nxt = q[c + 1]
        _quat_multiply_into(q[c], padded[c], nxt, tmp)
        np.divide(nxt, np.sqrt(np.sum(nxt * nxt, axis=0)), out=nxt)
    return mot, q


@dataclass(frozen=True)
class TransitionCovariance:
    """The covariance (3P, 3P) of the stacked transition residuals, kept in its structure: block
    tridiagonal (each transition's own noise; neighbours share a static mean) plus a low-rank part
    (a bias error common to all), ``C = T + L L^T``. Its products, trace and Frobenius norm cost
    O(P), where the dense matrix costs O(P^2) memory and O(P^3) products (20 s at 1M samples).

    Attributes
    ----------
    diag : (P, 3, 3) array
        The diagonal blocks of ``T``.
    upper : (P - 1, 3, 3) array
        The blocks ``(p, p + 1)`` of ``T`` (the blocks ``(p + 1, p)`` are their transposes).
    low : (3P, r) array
        ``L`` (``r = 0``: none).
    """

    diag: FloatArray
    upper: FloatArray
    low: FloatArray

    @property
    def n(self) -> int:
        """Rows (and columns): 3P."""
        return 3 * self.diag.shape[0]

    def with_low_rank(self, L: FloatArray) -> TransitionCovariance:
        """``C + L L^T`` (``L`` (3P, r))."""
        return TransitionCovariance(self.diag, self.upper, np.hstack([self.low, np.asarray(L, dtype=float)]))

    def matmul(self, X: FloatArray) -> FloatArray:
        """``C X`` (3P, k) for ``X`` (3P, k)."""
        X = np.asarray(X, dtype=float)
        P = self.diag.shape[0]
        Xb = X.reshape(P, 3, -1)
        out = self.diag @ Xb
        out[:-1] += self.upper @ Xb[1:]
        out[1:] += np.transpose(self.upper, (0, 2, 1)) @ Xb[:-1]
        out = out.reshape(X.shape)
        if self.low.shape[1]:
            out += self.low @ (self.low.T @ X)
        return np.asarray(out)

    def trace(self) -> float:
        return float(np.trace(self.diag, axis1=1, axis2=2).sum() + np.sum(self.low**2))

    def frobenius2(self) -> float:
        """``||C||_F^2``, the sum of its squared eigenvalues."""
        t2 = float(np.sum(self.diag**2) + 2.0 * np.sum(self.upper**2))
        if not self.low.shape[1]:
            return t2
        T = TransitionCovariance(self.diag, self.upper, self.low[:, :0])
        return t2 + 2.0 * float(np.sum(self.low * T.matmul(self.low))) + float(np.sum((self.low.T @ self.low) ** 2))

    def dense(self) -> FloatArray:
        """The (3P, 3P) matrix."""
        P = self.diag.shape[0]
        cov = np.zeros((3 * P, 3 * P))
        for p in range(P):  # P small blocks
            cov[3 * p : 3 * p + 3, 3 * p : 3 * p + 3] = self.diag[p]
        for p in range(P - 1):
            cov[3 * p : 3 * p + 3, 3 * p + 3 : 3 * p + 6] = self.upper[p]
            cov[3 * p + 3 : 3 * p + 6, 3 * p : 3 * p + 3] = self.upper[p].T
        return cov + self.low @ self.low.T


def gyro_residual_covariance(
    t: FloatArray,
    gyro: FloatArray,
    starts: ArrayLike,
    stops: ArrayLike,
    K: FloatArray,
    b: FloatArray,
    u: FloatArray,
    gyro_noise: float,
    *,
    acc_K: FloatArray | None = None,
    acc_noise: float = 0.0,
    gravity: float | None = None,
    quantized: bool = True,
) -> FloatArray:
    """Covariance (3P, 3P) of the stacked transition residuals ``e_k = R_k^T u_k - u_k+1``, dense
    (:func:`transition_covariance`, whose arguments these are, keeps its structure)."""
    return transition_covariance(
        t, gyro, starts, stops, K, b, u, gyro_noise,
        acc_K=acc_K, acc_noise=acc_noise, gravity=gravity, quantized=quantized,
    ).dense()  # fmt: skip


def transition_covariance(
    t: FloatArray,
    gyro: FloatArray,
    starts: ArrayLike,
    stops: ArrayLike,
    K: FloatArray,
    b: FloatArray,
    u: FloatArray,
    gyro_noise: float,
    *,
    acc_K: FloatArray | None = None,
    acc_noise: float = 0.0,
    gravity: float | None = None,
    quantized: bool = True,
    motions: Motions | None = None,
) -> TransitionCovariance:
    """Covariance of the stacked transition residuals ``e_k = R_k^T u_k - u_k+1`` (3P, 3P), by blocks.

    Gyro noise: ``gyro_noise`` counts per axis and sample (plus 1/12 when ``quantized``),
    propagated through the integration (module docstring); ``K`` (3, 3), ``b`` (3,) the
    gyro calibration, ``u`` (P+1, 3) the unit gravity directions of the static intervals.
    With ``acc_K`` (3, 3) and ``acc_noise`` (counts), the noise of the static means behind
    ``u`` is added (it couples neighbouring transitions: ``de = A du`` with blocks ``R_k^T`` and
    ``-I``, so ``A U A^T`` is block tridiagonal); ``gravity`` (m/s^2, the local value the
    accelerometer was calibrated against) is then required. ``motions``: the
    :class:`~problems.imu.model.kinematics.Motions` of ``t``, ``starts``, ``stops`` when the caller has it.
    """
    if acc_K is not None and gravity is None:
        raise MetaoptError("gyro_residual_covariance: pass the local gravity with acc_K")
    q2 = QUANTIZATION_VARIANCE if quantized else 0.0
    starts, stops = np.asarray(starts), np.asarray(stops)
    mot, q = motion_quaternions(t, gyro, starts, stops, K, b, motions)
    P = mot.n
    counts = np.bincount(mot.row, minlength=P)
    R_end = quat_to_matrix(q[counts, :, np.arange(P)].T)  # (P, 3, 3)
    # trapezoid weight of each sample of a transition: half of each adjacent step
    dt = np.zeros((P, mot.length + 1))
    dt[mot.row, mot.col] = mot.dt
    wts = 0.5 * dt
    wts[:, 1:] += 0.5 * dt[:, :-1]
    w2 = wts**2
    Kg = np.asarray(K, dtype=float)
    # sum over the samples of w^2 (C K)(C K)^T, C the body-at-sample to end-frame rotation, by chunks of
    # samples: the (P, L + 1, 3, 3) matrices of every sample at once were most of the peak memory
    S = np.zeros((P, 3, 3))
    step = max(1, COVARIANCE_CHUNK // max(P, 1))
    for c0 in range(0, mot.length + 1, step):
        Rs = quat_to_matrix(np.transpose(q[c0 : c0 + step], (1, 2, 0)))  # (P, chunk, 3, 3)
        CK = np.einsum("pji,pcjk->pcik", R_end, Rs) @ Kg
        S += np.einsum("pc,pcik,pcjk->pij", w2[:, c0 : c0 + step], CK, CK)
    S *= gyro_noise**2 + q2  # cov of dphi (P, 3, 3)
    w = np.einsum("pji,pj->pi", R_end, u[:-1])  # predicted end direction R^T u
    Wx = _skew(w)
    diag = Wx @ S @ np.transpose(Wx, (0, 2, 1))
    upper = np.zeros((max(P - 1, 0), 3, 3))
    if acc_K is not None and acc_noise > 0:
        assert gravity is not None  # checked on entry
        n_k = stops - starts
        Ka = np.asarray(acc_K, dtype=float)
        proj = np.eye(3)[None] - np.einsum("ki,kj->kij", u, u)
        U = proj @ Ka @ Ka.T @ proj * ((acc_noise**2 + q2) / (n_k * gravity**2))[:, None, None]  # cov of u_k
        Rt = np.transpose(R_end, (0, 2, 1))
        diag = diag + Rt @ U[:-1] @ R_end + U[1:]  # R_p^T U_p R_p + U_p+1
        upper = -U[1:-1] @ R_end[1:]  # (p, p+1): -U_p+1 R_p+1
    return TransitionCovariance(diag, upper, np.zeros((3 * P, 0)))


def tangent_bases(w: FloatArray) -> FloatArray:
    """Orthonormal bases (P, 3, 2) of the planes orthogonal to the unit vectors ``w`` (P, 3)."""
    a = np.where(np.abs(w[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = np.cross(w, a)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(w, e1)
    return np.stack([e1, e2], axis=2)


def gyro_crb(
    t: ArrayLike,
    gyro: ArrayLike,
    acc: ArrayLike,
    starts: ArrayLike,
    stops: ArrayLike,
    acc_params: ArrayLike,
    gyro_params12: ArrayLike,
    gyro_noise: float,
    *,
    acc_noise: float = 0.0,
    gravity: float,
    n_init: int | None = None,
    quantized: bool = True,
) -> CramerRao:
    """Cramer-Rao bound (12 parameters) of the gyro calibration by the gravity method.

    ``t`` (N,) s, ``gyro``/``acc`` (N, 3) raw counts, static intervals ``[starts, stops)``;
    ``acc_params`` the accelerometer calibration (tri9 (9,) or paper12 (12,)) that defines the
    gravity directions ``u_k``, ``gyro_params12`` (12,) the true gyro parameters in that frame
    (``[b_x, b_y, b_z, s_x, ..., a_yx]``, see :func:`problems.imu.data.synthetic.truth_in_accelerometer_frame`).
    Residuals ``e_k`` as in :mod:`problems.imu.fit.gyro` (same kernels), their covariance from
    :func:`gyro_residual_covariance`, both projected on the tangent planes of ``R_k^T u_k``.
    ``n_init``: samples of the still period whose mean gives the gyro bias (prior information
    ``n_init / sigma^2`` per axis); None leaves the bias free without a prior. Take
    ``cov[3:, 3:]`` for the 9 parameters of the ``gravity`` method.
    """
    t, gyro, acc = (np.asarray(a, dtype=float) for a in (t, gyro, acc))
    starts, stops = np.asarray(starts, dtype=np.intp), np.asarray(stops, dtype=np.intp)
    pa, p = np.asarray(acc_params, dtype=float), np.asarray(gyro_params12, dtype=float)
    Ka, ba = params_to_Kb(pa[None, :], "tri9" if pa.size == 9 else "paper12")
    csum = np.concatenate([np.zeros((1, 3)), np.cumsum(acc, axis=0)])
    means = (csum[stops] - csum[starts]) / (stops - starts)[:, None]
    u = (means - ba[0]) @ Ka[0].T
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    mot = Motions(t, starts, stops)

    def residuals(X: FloatArray) -> FloatArray:
        K, b = paper_K(X)
        return gravity_residuals(mot.rotations(K, b, gyro), u).reshape(X.shape[0], -1)

    Kg, bg = paper_K(p[None, :])
    P = mot.n
    w = residuals(p[None, :])[0].reshape(P, 3) + u[1:]  # R_k^T u_k
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    cov_e = gyro_residual_covariance(
        t, gyro, starts, stops, Kg[0], bg[0], u, gyro_noise,
        acc_K=Ka[0], acc_noise=acc_noise, gravity=gravity, quantized=quantized,
    )  # fmt: skip
    step = np.concatenate([np.full(3, 1e-2), 1e-6 * np.abs(p[3:6]), np.full(6, 1e-6)])
    J = jacobian(residuals, p, step)
    E = tangent_bases(w)
    T = np.zeros((2 * P, 3 * P))  # projection on the tangent planes
    for k in range(P):
        T[2 * k : 2 * k + 2, 3 * k : 3 * k + 3] = E[k].T
    prior = None
    if n_init is not None:
        prior = np.zeros((12, 12))
        prior[:3, :3] = np.eye(3) * n_init / (gyro_noise**2 + (QUANTIZATION_VARIANCE if quantized else 0.0))
    cov = crb_covariance(T @ J, noise_cov=T @ cov_e @ T.T, prior_information=prior)
    return CramerRao(cov, param_names("paper12"))


def _skew(v: FloatArray) -> FloatArray:
    """``[v]_x`` (n, 3, 3) with ``[v]_x w = v x w``."""
    z = np.zeros(v.shape[0])
    return np.stack(
        [
            np.stack([z, -v[:, 2], v[:, 1]], axis=1),
            np.stack([v[:, 2], z, -v[:, 0]], axis=1),
            np.stack([-v[:, 1], v[:, 0], z], axis=1),
        ],
        axis=1,
    )


__all__ = [
    "QUANTIZATION_VARIANCE",
    "CramerRao",
    "TransitionCovariance",
    "accel_crb",
    "accel_norm_residuals",
    "crb_covariance",
    "gyro_crb",
    "gyro_residual_covariance",
    "jacobian",
    "motion_rotations",
    "tangent_bases",
    "transition_covariance",
]
