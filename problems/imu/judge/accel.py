"""The accelerometer's judge: uncertainty per identifiable parameter and the verdict, from the samples.

It reads an :class:`AccelEvidence` (the recording, its static intervals, the triad model
fitted), never the problem: ``imu_accel`` builds the evidence and asks (``ImuAccel.verdict``,
``ImuAccel.uncertainty``).

The residuals are the per-sample norm errors ``r_i = ||K (y_i - b)|| - g`` over the static
samples (not the moments cost's 10 numbers), for the identifiable tri9 parameters; a
``paper12`` solution is first mapped to its tri9 equivalent (``gram_to_tri9``: biases and
``K^T K``), because 3 of its 12 directions are flat (docs/IMU.md section 2) and have no
uncertainty to speak of. ``errors="white"``: ``s^2 (J^T J)^-1`` with ``s^2 = sum r^2 / (N - 9)``,
right for white noise. Real sensors' errors are correlated within a pose (low-frequency noise,
pose-dependent errors): on the shared Xsens recording the fits of two halves of the poses
differ by 3 to 5 of those standard deviations (RMS). The default ``errors="robust"`` is
therefore the cluster-robust sandwich over the static intervals,
``(J^T J)^-1 (sum_k J_k^T r_k r_k^T J_k) (J^T J)^-1 G/(G - 9)`` (``G`` intervals), which needs
only independence between poses. Predicted floor: with ``Sigma = K diag(sd^2) K^T`` (``sd`` the
per-axis standard deviation of the raw samples over ``t < t0 + t_init``) and ``u_i`` the
calibrated gravity direction of sample ``i``, ``sqrt(mean_i u_i^T Sigma u_i) sqrt(1 - 9/N)``;
when the poses are noisier than the still period (their own radial scatter about each pose's
mean, ``floor_poses``, is larger) that is the floor.

Units: raw samples in the recording's unit, residuals in m/s^2, parameters in their model's units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from metaopt.errors import MetaoptError, check_choice
from metaopt.space import FloatArray
from problems.imu.data.recording import ImuRecording
from problems.imu.data.static import StaticIntervals
from problems.imu.judge.coverage import Coverage, coverage, direction_name, interval_means
from problems.imu.judge.crb import crb_covariance, jacobian
from problems.imu.judge.verdict import (
    AT_FLOOR,
    CLOSE,
    NOT_CONVERGED,
    UNDETERMINED,
    Uncertainty,
    Verdict,
    correlation,
    floor_threshold,
    low_note,
    still_noise,
    word,
)
from problems.imu.model.triad import TRI9, TRI9_NAMES, TriadModel, apply_calibration, nominal_accelerometer, norm_rms


@dataclass(frozen=True, eq=False)
class AccelEvidence:
    """What the accelerometer judge reads of a fit: data, static intervals, the model and the cost's reach.

    Attributes
    ----------
    recording : ImuRecording
        The raw samples (and times: the initial still period gives the noise).
    static : StaticIntervals or None
        The static intervals (None: detection failed, ``static_error`` says why).
    static_error : str or None
    t_init : float
        Initial still period, s.
    gravity : float
        Local gravity, m/s^2.
    model : TriadModel
        The parameterisation of the solutions judged.
    formulation : str
        How the verdict names the fit (``"model=tri9, cost=moments"``).
    polish_works : bool
        Whether ``polish=lm`` can run on the problem's cost (the next step recommended).
    gravity_caveat : str or None
        Said in the verdict's headline when the gravity was not checked (``check_gravity=false``).
    """

    recording: ImuRecording
    static: StaticIntervals | None
    static_error: str | None
    t_init: float
    gravity: float
    model: TriadModel
    formulation: str
    polish_works: bool
    gravity_caveat: str | None = None


@dataclass(frozen=True, eq=False)
class _AccelFit:
    Y: FloatArray  # static raw samples (N, 3), interval after interval
    lengths: NDArray[np.intp]  # samples per static interval (G,)
    x9: FloatArray | None  # tri9 (equivalent) parameters; None when K^T K is not positive definite
    r: FloatArray  # ||a_i|| - g (N,)
    u: FloatArray  # calibrated unit directions (N, 3)
    K: FloatArray
    b: FloatArray


def _fit(ev: AccelEvidence, x: ArrayLike) -> _AccelFit:
    st = ev.static
    if st is None:
        raise MetaoptError(f"the accelerometer quality needs static intervals, but detection failed: {ev.static_error}")
    acc = np.asarray(ev.recording.acc, dtype=float)
    Y = acc[np.asarray(st.mask(acc.shape[0]), dtype=bool)]
    xx = np.asarray(x, dtype=float)
    K, b = ev.model.Kb(xx[None, :])
    a = apply_calibration(K[0], b[0], Y)
    norm = np.linalg.norm(a, axis=1)
    x9: FloatArray | None
    try:
        x9 = ev.model.to_tri9(xx, K, b)
    except MetaoptError:
        x9 = None
    lengths = np.asarray(st.stops - st.starts, dtype=np.intp)
    return _AccelFit(Y, lengths, x9, norm - ev.gravity, a / np.maximum(norm, 1e-300)[:, None], K[0], b[0])


def uncertainty(ev: AccelEvidence, x: ArrayLike, errors: str = "robust") -> Uncertainty:
    """Standard deviation per tri9 parameter (the tri9 equivalent for paper12) and their correlations at ``x``.

    ``errors="robust"`` (default): the cluster-robust sandwich over the static intervals;
    ``"white"``: ``s^2 (J^T J)^-1`` (module docstring).
    """
    check_choice("errors", errors, ("robust", "white"))
    fit = _fit(ev, x)
    if fit.x9 is None:
        raise MetaoptError("K^T K of this solution is not positive definite: no identifiable parameters to bound")
    x9, Y, g = fit.x9, fit.Y, ev.gravity
    span = np.ptp(Y, axis=0)
    step = np.concatenate([1e-6 * np.maximum(span, 1e-12), 1e-6 * np.abs(x9[3:6]), np.full(3, 1e-6)])

    def resid(X: FloatArray) -> FloatArray:
        K, b = TRI9.Kb(X)
        a = np.einsum("nij,sj->nsi", K, Y) - np.einsum("nij,nj->ni", K, b)[:, None, :]
        return np.asarray(np.linalg.norm(a, axis=2) - g)

    J = jacobian(resid, x9, step)
    n, p = J.shape
    s2 = float(fit.r @ fit.r) / (n - p)
    src = "" if ev.model.identifiable else " of the tri9 equivalent (biases and K^T K) of the paper12 solution"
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
    sd, corr = correlation(cov)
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


def verdict(ev: AccelEvidence, x: ArrayLike) -> Verdict:
    """Residual, predicted noise floor, no-fit baseline, verdict word and next step for the solution ``x``."""
    fit = _fit(ev, x)
    sd_acc, _, _ = still_noise(ev.recording, ev.t_init)
    N, p = fit.r.size, 9  # the identifiable parameters, also for paper12
    Sigma = fit.K @ np.diag(sd_acc**2) @ fit.K.T
    s2 = np.einsum("ni,ij,nj->n", fit.u, Sigma, fit.u)  # variance of ||a_i|| - g per sample
    still = float(np.sqrt(np.mean(s2) * (1.0 - p / N)))
    poses = float(np.sqrt(_pose_variance(fit) * (1.0 - p / N)))
    floor = max(still, poses)
    residual = float(np.sqrt(np.mean(fit.r**2)))
    Kn, bn = nominal_accelerometer(fit.Y, ev.gravity)
    baseline = norm_rms(apply_calibration(Kn, bn, fit.Y), ev.gravity)
    dof = float(np.sum(s2) ** 2 / np.sum(s2**2)) - p
    threshold = floor_threshold(dof)
    said = word(residual, floor, baseline, threshold)
    if said == AT_FLOOR:
        step = "nothing to do: the residual is at the noise floor of this recording"
    elif said in (CLOSE, NOT_CONVERGED):
        step = (
            "add polish=lm (or run optimizer=lm), or raise budget"
            if ev.polish_works
            else "use problem.cost=moments with polish=lm (or optimizer=lm): the paper cost has no residual form; "
            "or raise budget"
        )
    else:
        step = (
            "the solution is worse than no fit: check problem.gravity (local g) and the data units, then run "
            "optimizer=lm with problem.model=tri9 problem.cost=moments"
        )
    cov = pose_coverage(ev, x, fit)
    if said == AT_FLOOR and cov is not None and cov.poorly_covered:  # explains its poses, which do not determine it
        said = UNDETERMINED
        step = (
            f"add a pose reading +g along {direction_name(cov.next_pose)} (sensor axes) and refit: the poses leave "
            "a direction poorly covered (coverage in the solution report)"
        )
    if not ev.model.identifiable and said != AT_FLOOR:
        step += "; problem.model=tri9 is the identifiable form of the same fit"
    ratio = residual / floor
    notes = [n for n in (low_note(ratio, threshold) if said == AT_FLOOR else None, cov and cov.warning()) if n]
    return Verdict(
        sensor="accelerometer",
        formulation=ev.formulation,
        unit="m/s^2",
        residual=residual,
        predicted_floor=floor,
        ratio=ratio,
        baseline=float(baseline),
        verdict=said,
        next_step=step,
        threshold=threshold,
        noise_sd=tuple(float(v) for v in sd_acc),
        n_residuals=int(N),
        n_params=p,
        floor_still_period=still,
        floor_poses=poses,
        note="; ".join(notes) or None,
        caveat=ev.gravity_caveat,
    )


def pose_coverage(ev: AccelEvidence, x: ArrayLike, fit: _AccelFit | None = None) -> Coverage | None:
    """How the static poses cover the directions at the solution ``x`` (:mod:`problems.imu.judge.coverage`);
    None without static intervals or an identifiable equivalent."""
    try:
        fit = _fit(ev, x) if fit is None else fit
    except MetaoptError:
        return None
    if fit.x9 is None:
        return None
    return coverage(interval_means(fit.Y, fit.lengths), fit.x9, ev.gravity)


__all__ = ["AccelEvidence", "pose_coverage", "uncertainty", "verdict"]
