"""How good is an IMU calibration: per-parameter uncertainty, and a verdict against the noise floor.

Two questions a user asks of a fitted calibration, answered from the recording itself:

* :func:`uncertainty`: a standard deviation for every identifiable parameter and their
  correlation matrix, from the Jacobian of the residuals at the solution.
* :func:`verdict`: the residual reached, the residual a perfect calibration would reach on
  *this* recording (predicted from the sensor noise of the initial still period), their
  ratio, the residual of no fit at all, one word and the next step.

Accelerometer (``imu_accel``, any cost). The residuals are the per-sample norm errors
``r_i = ||K (y_i - b)|| - g`` over the static samples (not the moments cost's 10 numbers),
for the identifiable tri9 parameters; a ``paper12`` solution is first mapped to its tri9
equivalent (``gram_to_tri9``: biases and ``K^T K``), because 3 of its 12 directions are flat
(docs/IMU.md section 2) and have no uncertainty to speak of. ``errors="white"``:
``s^2 (J^T J)^-1`` with ``s^2 = sum r^2 / (N - 9)``, right for white noise. Real sensors'
errors are correlated within a pose (low-frequency noise, pose-dependent errors): on the
shared Xsens recording the fits of two halves of the poses differ by 3 to 5 of those
standard deviations (RMS). The default ``errors="robust"`` is therefore the cluster-robust
sandwich over the static intervals, ``(J^T J)^-1 (sum_k J_k^T r_k r_k^T J_k) (J^T J)^-1 G/(G - 9)``
(``G`` intervals), which needs only independence between poses. Predicted floor: with
``Sigma = K diag(sd^2) K^T`` (``sd`` the per-axis standard deviation of the raw samples over
``t < t0 + t_init``) and ``u_i`` the calibrated gravity direction of sample ``i``,
``sqrt(mean_i u_i^T Sigma u_i) sqrt(1 - 9/N)``; when the poses are noisier than the still period
(their own radial scatter about each pose's mean, ``floor_poses``, is larger) that is the floor.

Gyroscope (``imu_gyro``, ``method="gravity"`` or ``"gravity_bias"``). The residuals
``e_k = R_k^T u_k - u_k+1`` are neither independent nor of one variance (each lies in a plane,
longer motions integrate more noise, neighbouring transitions share a static mean), so the
plain ``s^2 (J^T J)^-1`` with ``m = 3P`` overstates the degrees of freedom. Used instead: the
noise covariance ``C`` of the residuals (:func:`problems.imu.judge.crb.gyro_residual_covariance`,
from the still-period noise of both sensors, plus the still-period bias error for
``gravity``) in the least-squares sandwich ``A C A^T``, ``A = (J^T J)^-1 J^T``
(``errors="white"``), by default (``"robust"``) scaled by ``phi = ||e||^2 / tr(M C M^T)``
(``M = I - J A``): observed over expected residual, the analogue of ``s^2`` (for
``C = sigma^2 I`` it is exactly ``s^2 (J^T J)^-1``). Predicted floor: ``sqrt(tr(M C M^T) / P)``
as an angle. On real sensors the gyro bias also moves with the orientation
(g-sensitivity): when the static gyro means depend on the calibrated specific force
(weighted regression on ``[1, a_k]``, chi-square test against white noise, ``p < 1e-3``), that
dependence is applied along the actual motions and its contribution to the residuals added to
the floor: a perfect calibration of this model, which has one constant bias, cannot remove it.
On the shared recording it is most of the floor (``verdict(...).floor_g_sensitivity`` against
``floor_still_period``; tests/test_imu_quality.py).

Verdict words: ``"at the noise floor"`` (ratio at most :func:`floor_threshold`: the larger of
1.05 and the 99.9 % point of the ratio a perfect calibration shows on this many residuals),
``"close"`` (ratio at most 2), ``"not converged"`` (worse, but better than no fit),
``"worse than no calibration"`` (residual at or above the no-fit baseline), and for the
paper's Earth-rate gyro fitness ``"degenerate fitness"`` (docs/IMU.md section 3).

Units: raw samples in the recording's unit, accelerometer residuals in m/s^2, gyro residuals
in degrees (direction angle per transition), parameters in their problem's units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from metaopt.errors import MetaoptError, check_choice
from metaopt.plain import to_plain
from metaopt.space import FloatArray
from problems.imu.fit.accel import ImuAccel
from problems.imu.fit.gyro import GRAVITY_NAMES, ImuGyro
from problems.imu.fit.reports import AT_FLOOR
from problems.imu.judge.crb import crb_covariance, gyro_residual_covariance, jacobian
from problems.imu.model.kinematics import Motions, gravity_residuals
from problems.imu.model.triad import PAPER12_NAMES, TRI9_NAMES, gram, gram_to_tri9, paper_K, params_to_Kb
from problems.imu.output.calibration import apply_calibration, nominal_accelerometer, norm_rms

CLOSE = "close"
NOT_CONVERGED = "not converged"
WORSE = "worse than no calibration"
DEGENERATE = "degenerate fitness"
VERDICTS = (AT_FLOOR, CLOSE, NOT_CONVERGED, WORSE, DEGENERATE)

FLOOR_RATIO = 1.05  # smallest "at the noise floor" threshold: room for a floor predicted a few per cent low
CLOSE_RATIO = 2.0
FLOOR_QUANTILE = 0.999  # a perfect calibration exceeds the statistical threshold once in 1000 recordings
G_SENSITIVITY_P = 1e-3  # significance of the static gyro means' dependence on the specific force


# -- results -----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Uncertainty:
    """Standard deviations and correlations of the identifiable parameters of a calibration.

    Attributes
    ----------
    sensor : str
        ``"accelerometer"`` or ``"gyroscope"``.
    names : tuple of str
        Parameter names (tri9 names for the accelerometer, also for a paper12 solution).
    values : (d,) array
        The parameter values at the solution (the tri9 equivalent for paper12).
    sd : (d,) array
        One standard deviation per parameter, in the parameter's unit.
    correlation : (d, d) array
        Correlation matrix (unit diagonal).
    method : str
        How the covariance was formed (formula, residuals, scale factor).
    """

    sensor: str
    names: tuple[str, ...]
    values: FloatArray
    sd: FloatArray
    correlation: FloatArray
    method: str

    @property
    def cov(self) -> FloatArray:
        """The covariance matrix (d, d)."""
        return np.asarray(self.correlation * np.outer(self.sd, self.sd))

    def z_scores(self, truth: ArrayLike) -> FloatArray:
        """``(value - truth) / sd`` (d,) per parameter."""
        return np.asarray((self.values - np.asarray(truth, dtype=float)) / self.sd)

    def to_dict(self) -> dict[str, Any]:
        """Plain values: ``{"sensor", "method", "parameters": {name: {value, sd}}, "names", "correlation"}``."""
        return {
            "sensor": self.sensor,
            "method": self.method,
            "parameters": {
                n: {"value": float(v), "sd": float(s)} for n, v, s in zip(self.names, self.values, self.sd, strict=True)
            },
            "names": list(self.names),
            "correlation": to_plain(np.round(self.correlation, 6)),
        }


@dataclass(frozen=True, eq=False)
class Verdict:
    """How a solution compares with the noise floor of its recording and with no fit at all.

    Attributes
    ----------
    sensor : str
        ``"accelerometer"`` or ``"gyroscope"``.
    formulation : str
        The problem's model/cost or method.
    unit : str
        Unit of the residuals: ``"m/s^2"`` (RMS of ``||a|| - g`` over the static samples) or
        ``"deg"`` (RMS direction residual per transition).
    residual : float
        Achieved residual.
    predicted_floor : float or None
        Residual a perfect calibration would reach on this recording (None: degenerate fitness).
    ratio : float or None
        ``residual / predicted_floor``.
    baseline : float
        Residual of no fit (accelerometer: nominal scale and mid-range bias; gyroscope:
        ``problem.initial_guess()``).
    verdict : str
        One of :data:`VERDICTS`.
    next_step : str
        What the user should do next.
    threshold : float or None
        The ratio at or below which the residual counts as at the noise floor.
    noise_sd : tuple of float
        Per-axis standard deviation of the raw samples over the initial still period (raw units).
    n_residuals, n_params : int
        Static samples (accelerometer) or transitions (gyroscope); fitted parameters.
    floor_still_period : float or None
        The floor predicted from the white noise of the initial still period.
    floor_poses : float or None
        Accelerometer: the floor from the poses' own scatter (radial deviations of the
        calibrated samples from each static interval's mean).
    floor_g_sensitivity : float or None
        Gyroscope: the part due to the bias's measured dependence on the specific force (None
        when the static means show none).
    note : str or None
        Anything else the user should know about this verdict.
    """

    sensor: str
    formulation: str
    unit: str
    residual: float
    predicted_floor: float | None
    ratio: float | None
    baseline: float
    verdict: str
    next_step: str
    threshold: float | None
    noise_sd: tuple[float, ...]
    n_residuals: int
    n_params: int
    floor_still_period: float | None = None
    floor_poses: float | None = None
    floor_g_sensitivity: float | None = None
    note: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain values; fields that do not apply (None) are left out."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        return {k: to_plain(v) for k, v in d.items() if v is not None}

    def summary(self) -> str:
        """One line for a printed report."""
        floor = "" if self.predicted_floor is None else f", floor {self.predicted_floor:.4g} (ratio {self.ratio:.2f})"
        return (
            f"{self.sensor} {self.formulation}: residual {self.residual:.4g} {self.unit}{floor}, "
            f"no fit {self.baseline:.4g}: {self.verdict}. Next: {self.next_step}"
        )


# -- shared helpers ------------------------------------------------------------------------------
def still_noise(problem: ImuAccel | ImuGyro) -> tuple[FloatArray, FloatArray | None, int]:
    """Per-axis sd of the raw accelerometer and gyro samples over ``t < t0 + t_init``, and their count."""
    rec = problem.dataset.recording
    t = np.asarray(rec.t, dtype=float)
    n = int(np.searchsorted(t, t[0] + float(problem.dataset.options.t_init), side="left"))
    if n < 10:
        raise MetaoptError(
            f"the initial still period (t_init={problem.dataset.options.t_init} s) holds {n} samples; "
            "the noise floor needs at least 10: raise problem.t_init"
        )
    acc = np.asarray(rec.acc, dtype=float)[:n].std(axis=0)
    gyro = None if rec.gyro is None else np.asarray(rec.gyro, dtype=float)[:n].std(axis=0)
    return acc, gyro, n


def floor_threshold(dof: float) -> float:
    """Largest ratio residual/floor still "at the noise floor" for ``dof`` effective degrees of freedom.

    ``max(1.05, sqrt(chi2.ppf(0.999, dof) / dof))``: a perfect calibration's ratio is the root
    of a chi-square over its degrees of freedom, so with few residuals (a gyro with 30
    transitions: about 48, threshold 1.32) its spread alone is large; with many (an
    accelerometer's 20000 static samples: 1.03) the fixed 1.05 leaves room for a floor
    predicted a little low (LM's accelerometer ratios on synthetic and on the shared
    recording stay within 2 % of 1: tests/test_imu_quality.py), and a solution 10 % above the
    floor is "close": worth a polish.
    """
    if not dof > 0:
        return FLOOR_RATIO
    from scipy.special import chdtri  # chi-square tail, without scipy.stats' import cost; on use

    return float(max(FLOOR_RATIO, np.sqrt(chdtri(dof, 1.0 - FLOOR_QUANTILE) / dof)))


def _word(residual: float, floor: float, baseline: float, threshold: float) -> str:
    if residual >= baseline:
        return WORSE
    ratio = residual / floor
    if ratio <= threshold:
        return AT_FLOOR
    if ratio <= max(CLOSE_RATIO, threshold):
        return CLOSE
    return NOT_CONVERGED


def _low_note(ratio: float, threshold: float) -> str | None:
    if ratio < 1.0 / threshold:
        return (
            "the residual is below the predicted floor: the initial still period is noisier than the poses "
            "(movement during t < t0 + t_init?); check problem.t_init"
        )
    return None


def _correlation(cov: FloatArray) -> tuple[FloatArray, FloatArray]:
    sd = np.sqrt(np.diag(cov))
    corr = cov / np.outer(sd, sd)
    np.fill_diagonal(corr, 1.0)
    return sd, np.asarray(corr)


# -- accelerometer ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _AccelFit:
    Y: FloatArray  # static raw samples (N, 3), interval after interval
    lengths: NDArray[np.intp]  # samples per static interval (G,)
    x9: FloatArray | None  # tri9 (equivalent) parameters; None when K^T K is not positive definite
    r: FloatArray  # ||a_i|| - g (N,)
    u: FloatArray  # calibrated unit directions (N, 3)
    K: FloatArray
    b: FloatArray


def _accel_fit(problem: ImuAccel, x: ArrayLike) -> _AccelFit:
    st = problem.dataset.static
    if st is None:
        raise MetaoptError(
            f"the accelerometer quality needs static intervals, but detection failed: {problem.dataset.static_error}"
        )
    acc = np.asarray(problem.dataset.recording.acc, dtype=float)
    Y = acc[np.asarray(st.mask(acc.shape[0]), dtype=bool)]
    xx = np.asarray(x, dtype=float)
    K, b = params_to_Kb(xx[None, :], problem.model)
    a = apply_calibration(K[0], b[0], Y)
    norm = np.linalg.norm(a, axis=1)
    x9: FloatArray | None
    try:
        x9 = xx if problem.model == "tri9" else gram_to_tri9(gram(K), b)[0]
    except MetaoptError:
        x9 = None
    lengths = np.asarray(st.stops - st.starts, dtype=np.intp)
    return _AccelFit(Y, lengths, x9, norm - problem.gravity, a / np.maximum(norm, 1e-300)[:, None], K[0], b[0])


def _accel_uncertainty(problem: ImuAccel, x: ArrayLike, errors: str) -> Uncertainty:
    fit = _accel_fit(problem, x)
    if fit.x9 is None:
        raise MetaoptError("K^T K of this solution is not positive definite: no identifiable parameters to bound")
    x9, Y, g = fit.x9, fit.Y, problem.gravity
    span = np.ptp(Y, axis=0)
    step = np.concatenate([1e-6 * np.maximum(span, 1e-12), 1e-6 * np.abs(x9[3:6]), np.full(3, 1e-6)])

    def resid(X: FloatArray) -> FloatArray:
        K, b = params_to_Kb(X, "tri9")
        a = np.einsum("nij,sj->nsi", K, Y) - np.einsum("nij,nj->ni", K, b)[:, None, :]
        return np.asarray(np.linalg.norm(a, axis=2) - g)

    J = jacobian(resid, x9, step)
    n, p = J.shape
    s2 = float(fit.r @ fit.r) / (n - p)
    src = "" if problem.model == "tri9" else " of the tri9 equivalent (biases and K^T K) of the paper12 solution"
    head = f"J = d(||K (y_i - b)|| - g)/dx{src} over the {n} static samples"
    white = crb_covariance(J, sigma=np.sqrt(s2))
    if errors == "white":
        cov = white
        method = f"white: s^2 (J^T J)^-1, {head}, s^2 = sum r^2 / (N - {p}) = ({np.sqrt(s2):.4g} m/s^2)^2"
    else:
        G = fit.lengths.size
        if G <= p:
            raise MetaoptError(f"{G} static intervals for {p} parameters: too few for a clustered covariance")
        offsets = np.concatenate([[0], np.cumsum(fit.lengths)[:-1]])
        scores = np.add.reduceat(J * fit.r[:, None], offsets, axis=0)  # J_k^T r_k per interval (G, p)
        B = white / s2  # (J^T J)^-1
        cov = (G / (G - p)) * B @ (scores.T @ scores) @ B
        ratio = np.sqrt(np.diag(cov) / np.diag(white))
        method = (
            f"robust: cluster-robust sandwich (J^T J)^-1 (sum_k J_k^T r_k r_k^T J_k) (J^T J)^-1 G/(G - {p}) over "
            f"the G = {G} static intervals (errors correlated within a pose are allowed), {head}; its sd over the "
            f"white-noise s^2 (J^T J)^-1: {ratio.min():.2f} to {ratio.max():.2f}"
        )
    sd, corr = _correlation(cov)
    return Uncertainty("accelerometer", TRI9_NAMES, np.asarray(x9, dtype=float), sd, corr, method)


def _pose_variance(fit: _AccelFit) -> float:
    """Variance of the radial scatter of the calibrated samples about each static interval's mean (m/s^2)^2."""
    a = apply_calibration(fit.K, fit.b, fit.Y)
    offsets = np.concatenate([[0], np.cumsum(fit.lengths)[:-1]])
    means = np.add.reduceat(a, offsets, axis=0) / fit.lengths[:, None]
    u = means / np.linalg.norm(means, axis=1, keepdims=True)
    label = np.repeat(np.arange(fit.lengths.size), fit.lengths)
    d = np.einsum("ni,ni->n", a - means[label], u[label])
    return float(d @ d) / float(np.sum(fit.lengths - 1))


def _polish_works(problem: ImuAccel) -> bool:
    """Whether ``polish=lm`` can run on this problem (its own residuals, or a least-squares form of its cost)."""
    form = getattr(problem, "least_squares_form", None)  # newer metaopt: the paper cost polishes its squared form
    return bool(problem.has_residuals or (callable(form) and form() is not None))


def _accel_verdict(problem: ImuAccel, x: ArrayLike) -> Verdict:
    fit = _accel_fit(problem, x)
    sd_acc, _, _ = still_noise(problem)
    N, p = fit.r.size, 9  # the identifiable parameters, also for paper12
    Sigma = fit.K @ np.diag(sd_acc**2) @ fit.K.T
    s2 = np.einsum("ni,ij,nj->n", fit.u, Sigma, fit.u)  # variance of ||a_i|| - g per sample
    still = float(np.sqrt(np.mean(s2) * (1.0 - p / N)))
    poses = float(np.sqrt(_pose_variance(fit) * (1.0 - p / N)))
    floor = max(still, poses)
    residual = float(np.sqrt(np.mean(fit.r**2)))
    Kn, bn = nominal_accelerometer(fit.Y, problem.gravity)
    baseline = norm_rms(apply_calibration(Kn, bn, fit.Y), problem.gravity)
    dof = float(np.sum(s2) ** 2 / np.sum(s2**2)) - p
    threshold = floor_threshold(dof)
    word = _word(residual, floor, baseline, threshold)
    lsq = _polish_works(problem)
    if word == AT_FLOOR:
        step = "nothing to do: the residual is at the noise floor of this recording"
    elif word in (CLOSE, NOT_CONVERGED):
        step = (
            "add polish=lm (or run optimizer=lm), or raise budget"
            if lsq
            else "use problem.cost=moments with polish=lm (or optimizer=lm): the paper cost has no residual form; "
            "or raise budget"
        )
    else:
        step = (
            "the solution is worse than no fit: check problem.gravity (local g) and the data units, then run "
            "optimizer=lm with problem.model=tri9 problem.cost=moments"
        )
    if problem.model == "paper12" and word != AT_FLOOR:
        step += "; problem.model=tri9 is the identifiable form of the same fit"
    ratio = residual / floor
    return Verdict(
        sensor="accelerometer",
        formulation=f"model={problem.model}, cost={problem.cost}",
        unit="m/s^2",
        residual=residual,
        predicted_floor=floor,
        ratio=ratio,
        baseline=float(baseline),
        verdict=word,
        next_step=step,
        threshold=threshold,
        noise_sd=tuple(float(v) for v in sd_acc),
        n_residuals=int(N),
        n_params=p,
        floor_still_period=still,
        floor_poses=poses,
        note=_low_note(ratio, threshold) if word == AT_FLOOR else None,
    )


# -- gyroscope ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _GyroFit:
    e: FloatArray  # stacked residuals (3P,)
    J: FloatArray  # de/dx (3P, d)
    C: FloatArray  # noise covariance of e (3P, 3P)
    M: FloatArray  # I - J (J^T J)^-1 J^T
    A: FloatArray  # (J^T J)^-1 J^T
    P12: FloatArray
    sd_gyro: FloatArray
    sd_acc: FloatArray
    kernel: Any  # P12 (n, 12), gyro (N, 3) -> e (n, 3P)
    u: FloatArray


def _params12(problem: ImuGyro, X: FloatArray) -> FloatArray:
    if problem.method == "gravity":
        return np.concatenate([np.broadcast_to(problem.gyro_bias0, (X.shape[0], 3)), X], axis=1)
    return X


def _acc_Kb(problem: ImuGyro) -> tuple[FloatArray, FloatArray]:
    """The accelerometer calibration ``(K, b)`` that defines the gyro problem's frame and gravity directions."""
    pa = np.asarray(problem.acc_params, dtype=float)
    Ka, ba = params_to_Kb(pa[None, :], "tri9" if pa.size == 9 else "paper12")
    return Ka[0], ba[0]


def _gyro_kernel(problem: ImuGyro) -> tuple[Any, FloatArray]:
    """``e(P12, gyro)`` (n, 3P) on the problem's motions and gravity directions, and those directions (P+1, 3)."""
    ds = problem.dataset
    st = ds.static
    assert st is not None  # imu_gyro requires static intervals
    acc = np.asarray(ds.recording.acc, dtype=float)
    Ka, ba = _acc_Kb(problem)
    u = apply_calibration(Ka, ba, np.asarray(st.means(acc)))
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    mot = Motions(np.asarray(ds.recording.t, dtype=float), st.starts, st.stops)

    def kernel(P12: FloatArray, gyro: FloatArray) -> FloatArray:
        K, b = paper_K(P12)
        e = gravity_residuals(mot.rotations(K, b, gyro), u)
        return np.asarray(e.reshape(e.shape[0], -1))

    return kernel, u


def _gyro_fit(problem: ImuGyro, x: ArrayLike) -> _GyroFit:
    if problem.method == "paper":
        raise MetaoptError("method='paper' has a degenerate fitness (docs/IMU.md section 3); use method='gravity'")
    ds, rec = problem.dataset, problem.dataset.recording
    st = ds.static
    assert st is not None and rec.gyro is not None  # imu_gyro requires both
    gyro = np.asarray(rec.gyro, dtype=float)
    sd_acc, sd_gyro, n_init = still_noise(problem)
    assert sd_gyro is not None
    kernel, u = _gyro_kernel(problem)
    xx = np.asarray(x, dtype=float)
    P12 = _params12(problem, xx[None, :])[0]
    e = kernel(P12[None], gyro)[0]
    step = np.concatenate([1e-3 * np.maximum(sd_gyro, 1e-12), 1e-6 * np.abs(P12[3:6]), np.full(6, 1e-6)])
    step = step[3:] if problem.method == "gravity" else step
    J = jacobian(lambda X: kernel(_params12(problem, X), gyro), xx, step)
    K, b = paper_K(P12[None])
    # per-axis noise: scaling the raw axes by their sd makes the noise isotropic of unit sd
    C = gyro_residual_covariance(
        np.asarray(rec.t, dtype=float), gyro / sd_gyro, st.starts, st.stops, K[0] * sd_gyro[None, :],
        b[0] / sd_gyro, u, 1.0, acc_K=_acc_Kb(problem)[0] * sd_acc[None, :], acc_noise=1.0,
        gravity=problem.gravity, quantized=False,
    )  # fmt: skip
    if problem.method == "gravity":  # the still-period bias is a mean of n_init noisy samples
        bias_J = jacobian(
            lambda B: kernel(np.concatenate([B, np.broadcast_to(P12[3:], (B.shape[0], 9))], axis=1), gyro),
            P12[:3],
            1e-3 * np.maximum(sd_gyro, 1e-12),
        )
        C = C + bias_J @ np.diag(sd_gyro**2 / n_init) @ bias_J.T
    JtJ_inv = crb_covariance(J)
    A = JtJ_inv @ J.T
    M = np.eye(J.shape[0]) - J @ A
    return _GyroFit(e, J, C, M, A, P12, sd_gyro, sd_acc, kernel, u)


def _gyro_uncertainty(problem: ImuGyro, x: ArrayLike, errors: str) -> Uncertainty:
    fit = _gyro_fit(problem, x)
    expected = float(np.trace(fit.M @ fit.C @ fit.M.T))
    phi = float(fit.e @ fit.e) / expected if errors == "robust" else 1.0
    cov = phi * fit.A @ fit.C @ fit.A.T
    sd, corr = _correlation(cov)
    P = fit.e.size // 3
    scale = (
        f"scaled by phi = |e|^2 / tr(M C M^T) = {phi:.3g} (observed over expected residual, M = I - J A)"
        if errors == "robust"
        else "unscaled (phi = 1)"
    )
    method = (
        f"{errors}: phi A C A^T, A = (J^T J)^-1 J^T over the {P} transition residuals e_k (3 each); C = their "
        "covariance from the still-period white noise of both sensors (crb.gyro_residual_covariance"
        + (", plus the still-period bias error" if problem.method == "gravity" else "")
        + f"), {scale}"
    )
    names = GRAVITY_NAMES if problem.method == "gravity" else PAPER12_NAMES
    return Uncertainty("gyroscope", names, np.asarray(x, dtype=float), sd, corr, method)


def _g_sensitivity(problem: ImuGyro, fit: _GyroFit) -> tuple[FloatArray | None, float, float]:
    """Residual part (3P,) due to the bias's dependence on specific force, when significant; p-value, max coef.

    Weighted regression of the static gyro means on ``[1, a_k]`` (``a_k`` the calibrated mean
    specific force of interval ``k``, weights ``n_k / sd^2``): the chi-square drop against a
    constant mean tests the dependence (9 degrees of freedom). When ``p < 1e-3`` the bias
    ``c + G a(t)`` is applied along the recording and the change of the residuals returned.
    """
    ds = problem.dataset
    st, rec = ds.static, ds.recording
    assert st is not None and rec.gyro is not None
    gyro = np.asarray(rec.gyro, dtype=float)
    acc = np.asarray(rec.acc, dtype=float)
    Ka, ba = _acc_Kb(problem)
    means = np.asarray(st.means(gyro))
    a_k = apply_calibration(Ka, ba, np.asarray(st.means(acc)))
    n_k = np.asarray(st.lengths, dtype=float)
    X1 = np.column_stack([np.ones(n_k.size), a_k])
    w = np.sqrt(n_k)[:, None]
    coef = np.linalg.lstsq(X1 * w, means * w, rcond=None)[0]  # (4, 3)
    rss1 = np.sum((means - X1 @ coef) ** 2 * n_k[:, None], axis=0)
    c0 = np.sum(means * n_k[:, None], axis=0) / n_k.sum()
    rss0 = np.sum((means - c0) ** 2 * n_k[:, None], axis=0)
    drop = float(np.sum((rss0 - rss1) / fit.sd_gyro**2))
    from scipy.special import chdtrc

    pval = float(chdtrc(9, drop))
    gmax = float(np.max(np.abs(coef[1:])))
    if pval >= G_SENSITIVITY_P:
        return None, pval, gmax
    bias_t = coef[0] + apply_calibration(Ka, ba, acc) @ coef[1:]  # (N, 3) raw units
    corrected = fit.kernel(fit.P12[None], gyro - (bias_t - fit.P12[:3]))[0]
    return fit.e - corrected, pval, gmax


def _angle(chord2_mean: float) -> float:
    """Degrees of an RMS chord (small angles: chord = angle)."""
    return float(np.degrees(np.sqrt(max(chord2_mean, 0.0))))


def _gyro_verdict(problem: ImuGyro, x: ArrayLike) -> Verdict:
    xx = np.asarray(x, dtype=float)
    residual = float(np.sqrt(np.mean(problem.direction_residuals_deg(xx) ** 2)))
    baseline = float(np.sqrt(np.mean(problem.direction_residuals_deg(problem.initial_guess()) ** 2)))
    P = int(problem.direction_residuals_deg(xx).size)
    if problem.method == "paper":
        _, sd_gyro, _ = still_noise(problem)
        return Verdict(
            sensor="gyroscope",
            formulation="method=paper",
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
            n_params=problem.dim,
            note=(
                "the paper's Earth-rate fitness (Eq. 11-15) is degenerate for MEMS gyros: their noise is far above "
                "the Earth rate, so it is minimised by shrinking the scale, not by the true calibration; the residual "
                "shown is the gravity-direction residual of this solution"
            ),
        )
    fit = _gyro_fit(problem, xx)
    MCM = fit.M @ fit.C @ fit.M.T
    white = float(np.trace(MCM)) / P
    d, pval, gmax = _g_sensitivity(problem, fit)
    gs = 0.0 if d is None else float(np.sum((fit.M @ d) ** 2)) / P
    floor = _angle(white + gs)
    lam = np.linalg.eigvalsh(MCM)
    dof = float(lam.sum() ** 2 / np.sum(lam**2))
    threshold = floor_threshold(dof)
    word = _word(residual, floor, baseline, threshold)
    if word == AT_FLOOR:
        step = "nothing to do: the residual is at the noise floor of this recording"
    elif word in (CLOSE, NOT_CONVERGED):
        step = "run optimizer=lm or add polish=lm, or raise budget"
    else:
        step = "the solution is worse than no fit: run optimizer=lm from problem.initial_guess(), or raise budget"
    note = _low_note(residual / floor, threshold) if word == AT_FLOOR else None
    if d is not None:
        sig = "p < 1e-12" if pval < 1e-12 else f"p = {pval:.2g}"
        gnote = (
            f"the gyro bias depends on the specific force (g-sensitivity, up to {gmax:.3g} raw units per m/s^2, "
            f"{sig} against white noise in the static means); it sets {_angle(gs):.3g} deg of the "
            f"{floor:.3g} deg floor, which a model with one constant bias cannot go below"
        )
        note = gnote if note is None else f"{note}; {gnote}"
    return Verdict(
        sensor="gyroscope",
        formulation=f"method={problem.method}",
        unit="deg",
        residual=residual,
        predicted_floor=floor,
        ratio=residual / floor,
        baseline=baseline,
        verdict=word,
        next_step=step,
        threshold=threshold,
        noise_sd=tuple(float(v) for v in fit.sd_gyro),
        n_residuals=P,
        n_params=problem.dim,
        floor_still_period=_angle(white),
        floor_g_sensitivity=None if d is None else _angle(gs),
        note=note,
    )


# -- public entry points -----------------------------------------------------------------------------
def uncertainty(problem: ImuAccel | ImuGyro, x: ArrayLike, *, errors: str = "robust") -> Uncertainty:
    """Standard deviation per identifiable parameter and their correlations at the solution ``x``.

    ``imu_accel`` (any model and cost; paper12 through its tri9 equivalent) or ``imu_gyro``
    with ``method="gravity"`` / ``"gravity_bias"``; the paper's gyro method raises (degenerate).

    ``errors="robust"`` (default): the accelerometer's cluster-robust sandwich over the static
    intervals, the gyro's sandwich scaled by observed over expected residual; both calibrated
    on synthetic data and, unlike the white-noise forms, consistent between halves of the
    shared recording (module docstring). ``errors="white"``: the white-noise forms,
    ``s^2 (J^T J)^-1`` for the accelerometer and the unscaled sandwich for the gyro.
    """
    check_choice("errors", errors, ("robust", "white"))
    if isinstance(problem, ImuAccel):
        return _accel_uncertainty(problem, x, errors)
    if isinstance(problem, ImuGyro):
        return _gyro_uncertainty(problem, x, errors)
    raise MetaoptError(f"uncertainty() takes an imu_accel or imu_gyro problem, got {type(problem).__name__}")


def verdict(problem: ImuAccel | ImuGyro, x: ArrayLike) -> Verdict:
    """Residual, predicted noise floor, no-fit baseline, verdict word and next step for the solution ``x``."""
    if isinstance(problem, ImuAccel):
        return _accel_verdict(problem, x)
    if isinstance(problem, ImuGyro):
        return _gyro_verdict(problem, x)
    raise MetaoptError(f"verdict() takes an imu_accel or imu_gyro problem, got {type(problem).__name__}")


def report_fields(problem: ImuAccel | ImuGyro, x: ArrayLike) -> dict[str, Any]:
    """``verdict`` and ``uncertainty`` (plain dicts) for a problem's solution report; None where none applies."""
    try:
        unc: dict[str, Any] | None = uncertainty(problem, x).to_dict()
    except MetaoptError:  # degenerate fitness or a non-positive K^T K: no uncertainty to state
        unc = None
    try:
        judged: dict[str, Any] | None = verdict(problem, x).to_dict()
    except MetaoptError as exc:  # no static intervals (samples=all): no floor to compare with
        judged = {"verdict": "no verdict", "reason": str(exc)}
    return {"verdict": judged, "uncertainty": unc}


__all__ = [
    "AT_FLOOR",
    "CLOSE",
    "DEGENERATE",
    "NOT_CONVERGED",
    "VERDICTS",
    "WORSE",
    "Uncertainty",
    "Verdict",
    "floor_threshold",
    "report_fields",
    "still_noise",
    "uncertainty",
    "verdict",
]
