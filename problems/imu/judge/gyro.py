"""The gyroscope's judge: uncertainty of the gravity methods and the verdict, from the recording.

It reads a :class:`GyroEvidence` (the recording, its static intervals, the accelerometer
calibration that gives the frame, how the problem turns its parameters into the paper's 12 and
into direction residuals), never the problem: ``imu_gyro`` builds the evidence and asks
(``ImuGyro.verdict``, ``ImuGyro.uncertainty``).

The residuals ``e_k = R_k^T u_k - u_k+1`` are neither independent nor of one variance (each
lies in a plane, longer motions integrate more noise, neighbouring transitions share a static
mean), so the plain ``s^2 (J^T J)^-1`` with ``m = 3P`` overstates the degrees of freedom. Used
instead: the noise covariance ``C`` of the residuals
(:func:`problems.imu.judge.crb.gyro_residual_covariance`, from the still-period noise of both
sensors, plus the still-period bias error for ``gravity``) in the least-squares sandwich
``A C A^T``, ``A = (J^T J)^-1 J^T`` (``errors="white"``), by default (``"robust"``) scaled by
``phi = ||e||^2 / tr(M C M^T)`` (``M = I - J A``): observed over expected residual, the analogue
of ``s^2`` (for ``C = sigma^2 I`` it is exactly ``s^2 (J^T J)^-1``). Predicted floor:
``sqrt(tr(M C M^T) / P)`` as an angle (what the fit reaches); "at the noise floor" up to the 99.9 %
point of a perfect calibration's residual, which has all of ``C`` (``floor_threshold`` of ``C``'s
degrees of freedom times ``sqrt(tr C / tr(M C M^T))``, about 1.4). On real sensors the gyro bias also moves with the
orientation (g-sensitivity): when the static gyro means depend on the calibrated specific force
(weighted regression on ``[1, a_k]``, F test against the means' own
residual scatter, ``p < 1e-3``: :func:`g_sensitivity_test`), that
dependence is applied along the actual motions and its contribution to the residuals added to
the floor: a perfect calibration of this model, which has one constant bias, cannot remove it.
On the shared recording it is most of the floor (``floor_g_sensitivity`` against
``floor_still_period``; tests/test_imu_quality.py). The paper's Earth-rate fitness has no
uncertainty and the verdict ``"degenerate fitness"`` (docs/IMU.md section 3). A method with a
g-sensitivity matrix (``gravity_gsens``, evidence with ``specific_force``) fits it: its Jacobian
has 9 more columns and its floor no g-sensitivity part.

Units: gyro residuals in degrees (direction angle per transition), parameters in their units.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError, check_choice
from metaopt.space import FloatArray
from problems.imu.constants import EARTH_RATE
from problems.imu.data.recording import ImuRecording
from problems.imu.data.static import StaticIntervals
from problems.imu.judge.crb import TransitionCovariance, crb_covariance, jacobian, transition_covariance
from problems.imu.judge.verdict import (
    AT_FLOOR,
    CLOSE,
    DEGENERATE,
    NOT_CONVERGED,
    Uncertainty,
    Verdict,
    correlation,
    fit_once,
    floor_threshold,
    low_note,
    still_noise,
    word,
)
from problems.imu.model.kinematics import Motions, gravity_residuals
from problems.imu.model.triad import apply_calibration, paper_K

G_SENSITIVITY_P = 1e-3  # significance of the static gyro means' dependence on the specific force

Kernel = Callable[[FloatArray, FloatArray], FloatArray]  # P12 (n, 12), gyro (N, 3) -> e (n, 3P)


@dataclass(frozen=True, eq=False)
class GyroEvidence:
    """What the gyroscope judge reads of a fit.

    Attributes
    ----------
    recording : ImuRecording
        Raw accelerometer and gyro samples with their times.
    static : StaticIntervals
        The static intervals the transitions run between.
    t_init, gravity : float
        Initial still period (s) and local gravity (m/s^2).
    acc_K, acc_b : (3, 3), (3,) arrays
        The accelerometer calibration whose frame and gravity directions the gyro is fitted in.
    names : tuple of str
        The fitted parameters' names.
    formulation : str
        How the verdict names the fit (``"method=gravity"``).
    degenerate : bool
        The paper's Earth-rate fitness: no floor, no uncertainty.
    fits_bias : bool
        The bias is fitted (else it is the still-period mean, whose error adds to the noise).
    params12 : callable
        The paper's 12 parameters (n, 12) of candidates (n, d).
    residuals_deg : callable
        Direction residual per transition (P,) of a solution (d,), degrees.
    baseline_x : (d,) array
        The no-fit solution (the problem's initial guess).
    specific_force : (N, 3) array or None
        ``a(t) - a0`` (m/s^2) of a method with a g-sensitivity matrix (its last 9 parameters,
        row-major ``G``: the gyro is corrected by ``G (a(t) - a0)``); None for the others.
    motions : Motions or None
        The problem's :class:`~problems.imu.model.kinematics.Motions` of ``static`` on the recording's
        times, shared (its index arrays cost about 130 bytes a sample in motion); None: built here.
    """

    recording: ImuRecording
    static: StaticIntervals
    t_init: float
    gravity: float
    acc_K: FloatArray
    acc_b: FloatArray
    names: tuple[str, ...]
    formulation: str
    degenerate: bool
    fits_bias: bool
    params12: Callable[[FloatArray], FloatArray]
    residuals_deg: Callable[[FloatArray], FloatArray]
    baseline_x: FloatArray
    specific_force: FloatArray | None = None
    motions: Motions | None = None
    fits: dict[bytes, _GyroFit] = field(default_factory=dict, init=False, repr=False, compare=False)

    def corrected_gyro(self, x: FloatArray) -> FloatArray:
        """The raw gyro (N, 3) less ``G (a(t) - a0)`` of the solution ``x`` (d,) (the raw gyro without ``G``)."""
        gyro = np.asarray(self.recording.gyro, dtype=float)
        if self.specific_force is None:
            return gyro
        return np.asarray(gyro - self.specific_force @ np.asarray(x[9:18], dtype=float).reshape(3, 3).T)


@dataclass(frozen=True, eq=False)
class _GyroFit:
    """What the verdict and the uncertainty share at one solution, computed once (:func:`_fit`). ``M = I - J A``
    is never formed (3P x 3P): its products with ``C`` come from ``C J`` (:meth:`expected`, :meth:`residual_of`)."""

    e: FloatArray  # stacked residuals (3P,)
    J: FloatArray  # de/dx (3P, d)
    C: TransitionCovariance  # noise covariance of e (3P, 3P), by blocks
    F: FloatArray  # (J^T J)^-1 (d, d)
    A: FloatArray  # F J^T (d, 3P)
    CJ: FloatArray  # C J (3P, d)
    P12: FloatArray
    sd_gyro: FloatArray
    sd_acc: FloatArray
    kernel: Kernel
    u: FloatArray

    def sandwich(self) -> FloatArray:
        """``A C A^T`` = ``A (C J) F`` (d, d)."""
        return np.asarray(self.A @ self.CJ @ self.F)

    def expected(self) -> float:
        """``tr(M C M^T)`` = ``tr C - 2 tr(A C J) + tr(A C A^T J^T J)``: the residual a perfect fit reaches."""
        JtJ = self.J.T @ self.J
        return self.C.trace() - 2.0 * float(np.trace(self.A @ self.CJ)) + float(np.sum(self.sandwich() * JtJ))

    def residual_of(self, d: FloatArray) -> FloatArray:
        """``M d`` (3P,): what a fit leaves of a residual change ``d``."""
        return np.asarray(d - self.J @ (self.A @ d))


def _kernel(ev: GyroEvidence) -> tuple[Kernel, FloatArray]:
    """``e(P12, gyro)`` (n, 3P) on the evidence's motions and gravity directions, and those directions (P+1, 3)."""
    st = ev.static
    acc = np.asarray(ev.recording.acc, dtype=float)
    u = apply_calibration(ev.acc_K, ev.acc_b, np.asarray(st.means(acc)))
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    mot = ev.motions or Motions(np.asarray(ev.recording.t, dtype=float), st.starts, st.stops)

    def kernel(P12: FloatArray, gyro: FloatArray) -> FloatArray:
        K, b = paper_K(P12)
        e = gravity_residuals(mot.rotations(K, b, gyro), u)
        return np.asarray(e.reshape(e.shape[0], -1))

    return kernel, u


def _fit(ev: GyroEvidence, x: ArrayLike) -> _GyroFit:
    """The fit at ``x``, once per evidence and solution (the verdict and the uncertainty both read it)."""
    return fit_once(ev.fits, x, lambda: _new_fit(ev, x))


def _new_fit(ev: GyroEvidence, x: ArrayLike) -> _GyroFit:
    if ev.degenerate:
        raise MetaoptError("method='paper' has a degenerate fitness (docs/IMU.md section 3); use method='gravity'")
    rec, st = ev.recording, ev.static
    assert rec.gyro is not None  # imu_gyro requires gyroscope samples
    gyro = np.asarray(rec.gyro, dtype=float)
    sd_acc, sd_gyro, n_init = still_noise(rec, ev.t_init)
    assert sd_gyro is not None
    kernel, u = _kernel(ev)
    xx = np.asarray(x, dtype=float)
    P12 = ev.params12(xx[None, :])[0]
    gyro = ev.corrected_gyro(xx)  # the raw gyro for the methods without G
    e = kernel(P12[None], gyro)[0]
    step = np.concatenate([1e-3 * np.maximum(sd_gyro, 1e-12), 1e-6 * np.abs(P12[3:6]), np.full(6, 1e-6)])
    step = step if ev.fits_bias else step[3:]
    if ev.specific_force is None:
        J = jacobian(lambda X: kernel(ev.params12(X), gyro), xx, step)
    else:  # G's columns: one corrected gyro per stencil point
        step = np.concatenate([step, np.full(9, 1e-3 * float(np.mean(sd_gyro)) / ev.gravity)])
        J = jacobian(
            lambda X: np.concatenate([kernel(ev.params12(Xi[None]), ev.corrected_gyro(Xi)) for Xi in X]), xx, step
        )
    K, b = paper_K(P12[None])
    # per-axis noise: scaling the raw axes by their sd makes the noise isotropic of unit sd
    C = transition_covariance(
        np.asarray(rec.t, dtype=float), gyro / sd_gyro, st.starts, st.stops, K[0] * sd_gyro[None, :],
        b[0] / sd_gyro, u, 1.0, acc_K=ev.acc_K * sd_acc[None, :], acc_noise=1.0,
        gravity=ev.gravity, quantized=False, motions=ev.motions,
    )  # fmt: skip
    if not ev.fits_bias:  # the still-period bias is a mean of n_init noisy samples
        bias_J = jacobian(
            lambda B: kernel(np.concatenate([B, np.broadcast_to(P12[3:], (B.shape[0], 9))], axis=1), gyro),
            P12[:3],
            1e-3 * np.maximum(sd_gyro, 1e-12),
        )
        C = C.with_low_rank(bias_J * (sd_gyro / np.sqrt(n_init))[None, :])  # + bias_J diag(sd^2 / n) bias_J^T
    JtJ_inv = crb_covariance(J)
    A = JtJ_inv @ J.T
    return _GyroFit(e, J, C, JtJ_inv, A, C.matmul(J), P12, sd_gyro, sd_acc, kernel, u)


def uncertainty(ev: GyroEvidence, x: ArrayLike, errors: str = "robust") -> Uncertainty:
    """Standard deviation per parameter and their correlations at ``x`` (gravity methods; the paper's raises).

    ``errors="robust"`` (default): the sandwich scaled by observed over expected residual;
    ``"white"``: unscaled (module docstring).
    """
    check_choice("errors", errors, ("robust", "white"))
    fit = _fit(ev, x)
    expected = fit.expected()
    phi = float(fit.e @ fit.e) / expected if errors == "robust" else 1.0
    cov = phi * fit.sandwich()
    sd, corr = correlation(cov)
    P = fit.e.size // 3
    scale = (
        f"scaled by phi = |e|^2 / tr(M C M^T) = {phi:.3g} (observed over expected residual, M = I - J A)"
        if errors == "robust"
        else "unscaled (phi = 1)"
    )
    method = (
        f"{errors}: phi A C A^T, A = (J^T J)^-1 J^T over the {P} transition residuals e_k (3 each); C = their "
        "covariance from the still-period white noise of both sensors (crb.gyro_residual_covariance"
        + ("" if ev.fits_bias else ", plus the still-period bias error")
        + f"), {scale}"
    )
    if ev.fits_bias:
        return Uncertainty("gyroscope", ev.names, np.asarray(x, dtype=float), sd, corr, method)
    bias, bias_sd = still_bias(ev.recording, ev.t_init, paper_K(fit.P12[None])[0][0])
    method += (
        "; the still-period bias b_x, b_y, b_z (not fitted): sd^2 = sigma^2 / N_init (the noise of the mean of "
        "the N_init still samples) + the Earth rate seen from an unknown heading, K^-1 (|Omega_E|^2 / 3) K^-T"
    )
    return Uncertainty(
        "gyroscope", ev.names, np.asarray(x, dtype=float), sd, corr, method,
        fixed_names=("b_x", "b_y", "b_z"), fixed_values=bias, fixed_sd=bias_sd,
    )  # fmt: skip


def still_bias(recording: ImuRecording, t_init: float, K: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The still-period mean of the raw gyro (3,) and its standard deviation as the bias (3,), raw units.

    Two parts: the white noise of a mean of ``N_init`` samples, ``sigma / sqrt(N_init)`` per axis,
    and the Earth rate, which the still sensor measures and the bias absorbs: its body-frame
    direction depends on the heading, which nothing in the recording fixes, so it is taken
    isotropic, ``cov = K^-1 (|Omega_E|^2 / 3) K^-T`` in raw units (``K`` the gyro's ``K`` at the
    solution, (3, 3)). On a real sensor, bias drift within the still period adds to this.
    """
    if recording.gyro is None:
        raise MetaoptError(f"{recording.source} has no gyroscope samples: no still-period gyro bias")
    _, sd_gyro, n_init = still_noise(recording, t_init)
    assert sd_gyro is not None
    mean = np.asarray(recording.gyro, dtype=float)[:n_init].mean(axis=0)
    Kinv = np.linalg.inv(np.asarray(K, dtype=float))
    earth = (EARTH_RATE**2 / 3.0) * np.sum(Kinv**2, axis=1)
    return mean, np.sqrt(sd_gyro**2 / n_init + earth)


@dataclass(frozen=True)
class GSensitivityTest:
    """The test of the static gyro means' dependence on the specific force (docs/IMU.md section 14).

    Attributes
    ----------
    coef : (4, 3) array
        Weighted least-squares fit of the means on ``[1, a_k]``: the constant, then ``G^T``
        (raw units, raw units per m/s^2).
    statistic, pvalue : float
        The test's statistic and its p-value.
    test : str
        ``"F"`` (the one used: against the means' own residual scatter) or ``"chi2"`` (the
        former one: against the still-period white noise).
    """

    coef: FloatArray
    statistic: float
    pvalue: float
    test: str

    @property
    def significant(self) -> bool:
        return self.pvalue < G_SENSITIVITY_P

    @property
    def gmax(self) -> float:
        return float(np.max(np.abs(self.coef[1:])))


def g_sensitivity_test(ev: GyroEvidence, test: str = "F") -> GSensitivityTest:
    """Weighted regression of the static gyro means on ``[1, a_k]``; is ``G`` non-zero?

    ``a_k`` is the calibrated mean specific force of interval ``k`` of the evidence (whose
    inner edges ``imu_gyro`` has trimmed: ``StaticIntervals.trimmed``), the weights ``n_k``.
    ``test="F"`` (used): the drop of the residual sum of squares against a constant mean (9
    degrees of freedom, each axis over its own residual variance) is compared with the
    residual scatter of the means (``3 (K - 4)`` degrees of freedom): an F test, which excess
    scatter of the means (motion left in, bias wander) cannot make significant by itself.
    ``test="chi2"``: the former test, the drop over the still-period white noise against a
    chi-square with 9 degrees of freedom: it alarmed on noisy recordings without g-sensitivity.
    """
    from scipy.special import chdtrc, fdtrc  # on use: scipy.special costs import time

    check_choice("test", test, ("F", "chi2"))
    st, rec = ev.static, ev.recording
    assert rec.gyro is not None
    gyro = np.asarray(rec.gyro, dtype=float)
    acc = np.asarray(rec.acc, dtype=float)
    starts, stops = np.asarray(st.starts), np.asarray(st.stops)
    cg = np.concatenate((np.zeros((1, 3)), np.cumsum(gyro, axis=0)))
    ca = np.concatenate((np.zeros((1, 3)), np.cumsum(acc, axis=0)))
    n_k = (stops - starts).astype(float)
    means = (cg[stops] - cg[starts]) / n_k[:, None]
    a_k = apply_calibration(ev.acc_K, ev.acc_b, (ca[stops] - ca[starts]) / n_k[:, None])
    X1 = np.column_stack([np.ones(n_k.size), a_k])
    w = np.sqrt(n_k)[:, None]
    coef = np.linalg.lstsq(X1 * w, means * w, rcond=None)[0]  # (4, 3)
    rss1 = np.sum((means - X1 @ coef) ** 2 * n_k[:, None], axis=0)
    c0 = np.sum(means * n_k[:, None], axis=0) / n_k.sum()
    rss0 = np.sum((means - c0) ** 2 * n_k[:, None], axis=0)
    if test == "chi2":
        _, sd_gyro, _ = still_noise(rec, ev.t_init)
        assert sd_gyro is not None
        drop = float(np.sum((rss0 - rss1) / sd_gyro**2))
        return GSensitivityTest(coef, drop, float(chdtrc(9, drop)), test)
    dof = n_k.size - 4
    if dof < 1:  # as many coefficients as intervals: nothing to test against
        return GSensitivityTest(coef, 0.0, 1.0, test)
    F = float(np.sum((rss0 - rss1) / np.maximum(rss1 / dof, 1e-300)) / 9.0)
    return GSensitivityTest(coef, F, float(fdtrc(9, 3 * dof, F)), test)


def _g_sensitivity(ev: GyroEvidence, fit: _GyroFit) -> tuple[FloatArray | None, GSensitivityTest]:
    """Residual part (3P,) due to the bias's dependence on specific force, when significant; and the test.

    When :func:`g_sensitivity_test` finds ``G`` (``p < G_SENSITIVITY_P``) the bias
    ``c + G a(t)`` is applied along the recording and the change of the residuals returned.
    """
    rec = ev.recording
    assert rec.gyro is not None
    gyro = np.asarray(rec.gyro, dtype=float)
    res = g_sensitivity_test(ev)
    if not res.significant:
        return None, res
    coef = res.coef
    bias_t = coef[0] + apply_calibration(ev.acc_K, ev.acc_b, np.asarray(rec.acc, dtype=float)) @ coef[1:]
    corrected = fit.kernel(fit.P12[None], gyro - (bias_t - fit.P12[:3]))[0]
    return fit.e - corrected, res


def _angle(chord2_mean: float) -> float:
    """Degrees of an RMS chord (small angles: chord = angle)."""
    return float(np.degrees(np.sqrt(max(chord2_mean, 0.0))))


def _degenerate(ev: GyroEvidence, residual: float, baseline: float, P: int) -> Verdict:
    _, sd_gyro, _ = still_noise(ev.recording, ev.t_init)
    return Verdict(
        sensor="gyroscope",
        formulation=ev.formulation,
        unit="deg",
        residual=residual,
        predicted_floor=None,
        ratio=None,
        baseline=baseline,
        verdict=DEGENERATE,
        next_step="problem.method=gravity (gravity directions between static poses, Tedaldi et al. 2014)",
        threshold=None,
        noise_sd=tuple(float(v) for v in (sd_gyro if sd_gyro is not None else ())),
        n_residuals=P,
        n_params=len(ev.names),
        note=(
            "the paper's Earth-rate fitness (Eq. 11-15) is degenerate for MEMS gyros: their noise is far above "
            "the Earth rate, so it is minimised by shrinking the scale, not by the true calibration; the residual "
            "shown is the gravity-direction residual of this solution"
        ),
    )


def verdict(ev: GyroEvidence, x: ArrayLike) -> Verdict:
    """Residual, predicted noise floor, no-fit baseline, verdict word and next step for the solution ``x``."""
    xx = np.asarray(x, dtype=float)
    angles = ev.residuals_deg(xx)
    residual = float(np.sqrt(np.mean(angles**2)))
    baseline = float(np.sqrt(np.mean(ev.residuals_deg(ev.baseline_x) ** 2)))
    P = int(angles.size)
    if ev.degenerate:
        return _degenerate(ev, residual, baseline, P)
    fit = _fit(ev, xx)
    white = fit.expected() / P
    d, gtest = (None, None) if ev.specific_force is not None else _g_sensitivity(ev, fit)
    gs = 0.0 if d is None else float(np.sum(fit.residual_of(d) ** 2)) / P
    floor = _angle(white + gs)
    # the threshold is a perfect calibration's 99.9 % point: its residual has all of C (tr C, not tr M C M^T,
    # what the fit reaches), so it lies above the floor by sqrt(tr C / tr M C M^T) on average (about 1.08)
    dof = fit.C.trace() ** 2 / fit.C.frobenius2()  # (sum of eigenvalues)^2 / sum of their squares
    perfect = fit.C.trace() / P
    threshold = floor_threshold(dof) * float(np.sqrt((perfect + gs) / (white + gs)))
    said = word(residual, floor, baseline, threshold)
    if said == AT_FLOOR:
        step = "nothing to do: the residual is at the noise floor of this recording"
    elif said in (CLOSE, NOT_CONVERGED):
        step = "run optimizer=lm or add polish=lm, or raise budget"
    else:
        step = "the solution is worse than no fit: run optimizer=lm from problem.initial_guess(), or raise budget"
    note = low_note(residual / floor, threshold) if said == AT_FLOOR else None
    if d is not None and gtest is not None:
        sig = "p < 1e-12" if gtest.pvalue < 1e-12 else f"p = {gtest.pvalue:.2g}"
        gnote = (
            f"the gyro bias depends on the specific force (g-sensitivity, up to {gtest.gmax:.3g} raw units per "
            f"m/s^2, {sig}, F test against the scatter of the static means); it sets {_angle(gs):.3g} deg of the "
            f"{floor:.3g} deg floor, which a model with one constant bias cannot go below: "
            "problem.method=gravity_gsens fits it"
        )
        note = gnote if note is None else f"{note}; {gnote}"
    return Verdict(
        sensor="gyroscope",
        formulation=ev.formulation,
        unit="deg",
        residual=residual,
        predicted_floor=floor,
        ratio=residual / floor,
        baseline=baseline,
        verdict=said,
        next_step=step,
        threshold=threshold,
        noise_sd=tuple(float(v) for v in fit.sd_gyro),
        n_residuals=P,
        n_params=len(ev.names),
        floor_still_period=_angle(white),
        floor_g_sensitivity=None if d is None else _angle(gs),
        note=note,
    )


__all__ = [
    "G_SENSITIVITY_P",
    "GSensitivityTest",
    "GyroEvidence",
    "g_sensitivity_test",
    "still_bias",
    "uncertainty",
    "verdict",
]
