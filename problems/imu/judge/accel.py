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
differ by 3 to 5 of those standard deviations (RMS). A cluster-robust sandwich over the static
intervals needs only independence between poses, but with few poses it is itself a noisy
estimate: with ``G`` intervals and 9 parameters it has about ``G - 9`` degrees of freedom, and
the CR1 form ``(J^T J)^-1 (sum_k J_k^T r_k r_k^T J_k) (J^T J)^-1 G/(G - 9)`` used before gave
RMS z of 2.3 on synthetic recordings with 12 poses (benchmarks/results/imu_sd_coverage.md). The
jackknife over the poses (CR3) overshoots: a leveraged pose left out leaves a parameter nearly
free. The default ``errors="robust"`` is therefore the larger, in every direction (:func:`loewner_max`),
of the white-noise covariance ``W`` and the CR2 sandwich (:func:`cluster_sandwiches`: Bell and
McCaffrey's small-sample correction, unbiased under white noise) shrunk towards ``W`` by its
degrees of freedom, ``(1 - w) W + w CR2`` with ``w = (G - 9)/G``: where the poses are too few
to estimate the cluster structure the model-based sd holds (the larger of two noisy estimates
alone overstates it: RMS z 0.68 at 12 poses and 3x noise), where the errors are correlated
within a pose the sandwich does. ``"cr2"``, ``"cr3"`` and ``"cr1"`` give the sandwiches alone.

Predicted floor: with ``Sigma = K diag(sd^2) K^T`` (``sd`` the per-axis standard deviation of
the raw samples over ``t < t0 + t_init``) and ``u_i`` the calibrated gravity direction of sample
``i``, ``sqrt(mean_i u_i^T Sigma u_i) sqrt(1 - 9/N)``; when the poses are noisier than the still
period (their own radial scatter about each pose's mean, ``floor_poses``, is larger) that is the
floor.

Units: raw samples in the recording's unit, residuals in m/s^2, parameters in their model's units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from metaopt.errors import MetaoptError, check_choice
from metaopt.space import FloatArray
from problems.imu.data.recording import ImuRecording
from problems.imu.data.static import StaticIntervals
from problems.imu.judge.coverage import Coverage, coverage, direction_name, interval_means
from problems.imu.judge.crb import crb_covariance, norm_jacobian
from problems.imu.judge.verdict import (
    AT_FLOOR,
    CLOSE,
    NOT_CONVERGED,
    REFLECTED,
    UNDETERMINED,
    Uncertainty,
    Verdict,
    correlation,
    fit_once,
    floor_threshold,
    low_note,
    still_noise,
    word,
)
from problems.imu.model.triad import TRI9_NAMES, TriadModel, apply_calibration, nominal_accelerometer, norm_rms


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
    fits: dict[bytes, _AccelFit] = field(default_factory=dict, init=False, repr=False, compare=False)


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
    """The fit at ``x``, once per evidence and solution (the verdict, the uncertainty and the coverage read it)."""
    return fit_once(ev.fits, x, lambda: _new_fit(ev, x))


def _new_fit(ev: AccelEvidence, x: ArrayLike) -> _AccelFit:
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


ERRORS = ("robust", "white", "cr2", "cr3", "cr1")  # the estimators of uncertainty(errors=...), the default first


def uncertainty(ev: AccelEvidence, x: ArrayLike, errors: str = "robust") -> Uncertainty:
    """Standard deviation per tri9 parameter (the tri9 equivalent for paper12) and their correlations at ``x``.

    ``errors="robust"`` (default): the larger, in every direction, of the white-noise covariance
    and the CR2 cluster-robust sandwich over the static intervals shrunk towards it by the
    sandwich's degrees of freedom (weight ``(G - p)/G``: with few poses it is a noisy estimate);
    ``"white"``: ``s^2 (J^T J)^-1``;
    ``"cr2"``: the CR2 sandwich alone; ``"cr3"``: the jackknife over the intervals; ``"cr1"``: the
    CR1 sandwich (the default before). The last three are kept to compare (module docstring,
    docs/IMU.md section 11).
    """
    check_choice("errors", errors, ERRORS)
    fit = _fit(ev, x)
    if fit.x9 is None:
        raise MetaoptError("K^T K of this solution is not positive definite: no identifiable parameters to bound")
    x9, Y = fit.x9, fit.Y
    J = norm_jacobian(x9, Y, ev.gravity, np.ptp(Y, axis=0))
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
        cr1, cr2, cr3 = cluster_sandwiches(J, fit.r, fit.lengths)
        over = f"over the G = {G} static intervals (errors correlated within a pose are allowed), {head}"
        if errors == "cr1":
            cov = cr1
            method = f"cr1: cluster-robust sandwich B (sum_k J_k^T r_k r_k^T J_k) B G/(G - {p}), B = (J^T J)^-1, {over}"
        elif errors == "cr3":
            cov = cr3
            method = (
                "cr3: jackknife over the intervals, (G - 1)/G sum_k D_k D_k^T, D_k = (J^T J - J_k^T J_k)^-1 J_k^T r_k "
                f"(the one-step change of the fit without interval k), {over}"
            )
        elif errors == "cr2":
            cov = cr2
            method = f"cr2: cluster-robust sandwich with the CR2 correction (I - H_kk)^-1/2 of each interval, {over}"
        else:
            weight = (G - p) / G  # how far the sandwich's own estimate is trusted: its degrees of freedom
            cov = loewner_max(white, (1 - weight) * white + weight * cr2)
            method = (
                "robust: the larger, in every direction, of the white-noise W = s^2 (J^T J)^-1 and the CR2 "
                f"cluster-robust sandwich shrunk towards it, (1 - w) W + w CR2 with w = (G - {p})/G = {weight:.2f}, "
                f"CR2 = B (sum_k J_k^T (I - H_kk)^-1/2 r_k r_k^T (I - H_kk)^-1/2 J_k) B, {over}"
            )
        ratio = np.sqrt(np.diag(cov) / np.diag(white))
        method += f"; its sd over the white-noise s^2 (J^T J)^-1: {ratio.min():.2f} to {ratio.max():.2f}"
    sd, corr = correlation(cov)
    return Uncertainty("accelerometer", TRI9_NAMES, np.asarray(x9, dtype=float), sd, corr, method)


def loewner_max(A: FloatArray, B: FloatArray) -> FloatArray:
    """A covariance at least ``A`` and at least ``B`` (positive definite ``A``, semi-definite ``B``, (p, p)).

    ``A^1/2 Q max(L, 1) Q^T A^1/2``, with ``Q L Q^T`` the eigen-decomposition of
    ``A^-1/2 B A^-1/2``: in the directions where ``B`` is the larger it is ``B``, elsewhere
    ``A`` (the two coincide when one dominates the other). Computed on the unit-diagonal
    rescaling of ``A``, so that parameters of very different units keep their digits.
    """
    d = np.sqrt(np.diag(A))
    An, Bn = A / np.outer(d, d), B / np.outer(d, d)
    la, V = np.linalg.eigh(An)
    half = (V * np.sqrt(la)) @ V.T
    ihalf = (V / np.sqrt(la)) @ V.T
    lb, Q = np.linalg.eigh(ihalf @ Bn @ ihalf)
    out = half @ ((Q * np.maximum(lb, 1.0)) @ Q.T) @ half
    return np.asarray((out + out.T) / 2.0 * np.outer(d, d))


def cluster_sandwiches(
    J: FloatArray, r: FloatArray, lengths: NDArray[np.intp]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """CR1, CR2 and CR3 cluster-robust covariances (p, p) of least squares: Jacobian ``J`` (n, p), residuals ``r``.

    The clusters are consecutive runs of ``lengths`` rows (the static intervals). With
    ``B = (J^T J)^-1`` and cluster scores ``s_k``: ``cov = B (sum_k s_k s_k^T) B``. CR1:
    ``s_k = J_k^T r_k``, times ``G / (G - p)``. CR2 (Bell and McCaffrey 2002): ``s_k = J_k^T
    (I - H_kk)^-1/2 r_k``, ``H_kk = J_k B J_k^T`` the interval's block of the hat matrix, which
    undoes the shrinking of the residuals of leveraged intervals; exactly unbiased under white
    noise. Computed in p x p: with the thin SVD ``J_k = U S V^T`` and ``S V^T B V S = Q L Q^T``,
    ``J_k^T (I - H_kk)^-1/2 r_k = J_k^T r_k + V S Q ((1 - L)^-1/2 - 1) Q^T U^T r_k``. CR3, the
    jackknife over the clusters: the power -1 instead of -1/2 gives ``B s_k = (J^T J - J_k^T
    J_k)^-1 J_k^T r_k``, the one-step change of the fit without cluster ``k``, times ``(G - 1)/G``.
    Columns are scaled to unit norm first (the leverages do not change).
    """
    G, p = lengths.size, J.shape[1]
    D = np.linalg.norm(J, axis=0)
    Jn = J / D
    B = np.linalg.inv(Jn.T @ Jn)
    s1 = np.empty((G, p))
    s2 = np.empty((G, p))
    s3 = np.empty((G, p))
    start = 0
    for k, m in enumerate(np.asarray(lengths, dtype=np.intp)):
        Jk, rk = Jn[start : start + m], r[start : start + m]
        start += m
        U, S, Vt = np.linalg.svd(Jk, full_matrices=False)
        VS = Vt.T * S
        L, Q = np.linalg.eigh(VS.T @ B @ VS)
        L = np.clip(L, 0.0, 1.0 - 1e-12)  # leverages: eigenvalues of H_kk, in [0, 1)
        s1[k] = Jk.T @ rk
        ur = Q.T @ (U.T @ rk)
        s2[k] = s1[k] + VS @ (Q @ ((1.0 / np.sqrt(1.0 - L) - 1.0) * ur))
        s3[k] = s1[k] + VS @ (Q @ ((1.0 / (1.0 - L) - 1.0) * ur))
    scale = np.outer(D, D)
    cr1 = (G / (G - p)) * (B @ (s1.T @ s1) @ B) / scale
    cr2 = (B @ (s2.T @ s2) @ B) / scale
    cr3 = ((G - 1) / G) * (B @ (s3.T @ s3) @ B) / scale
    return np.asarray(cr1), np.asarray(cr2), np.asarray(cr3)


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
    if np.linalg.det(fit.K) <= 0:  # a norm cost cannot tell K from -K: the same residual, every axis flipped
        said = REFLECTED
        step = (
            "K reverses the orientation of the axes (det K < 0): refit from the problem's start with optimizer=lm "
            "and problem.model=tri9 (whose scales are positive), or keep the tri9 equivalent"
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


__all__ = ["ERRORS", "AccelEvidence", "cluster_sandwiches", "loewner_max", "pose_coverage", "uncertainty", "verdict"]
