"""How good a Ferraris calibration is: the calibrated residuals, their floors and the uncertainty.

* Accelerometer: the RMS of ``||a|| - g`` over the six faces' samples, as every IMU verdict of
  the project. Unlike the face-mean residuals the fit minimises, it does not see where a face
  was placed (a tilted face reads ``g`` in norm), so a perfect calibration leaves only the
  noise: the floor is ``sqrt(mean_i u_i^T Sigma u_i) sqrt(1 - p/N)``, ``Sigma = K diag(sd^2)
  K^T`` with ``sd`` the per-axis noise within the faces (a Ferraris session has no initial
  still period; the faces are its still parts).
* Gyroscope: the error angle of each turn, the calibrated rate (``K_ga a`` subtracted)
  integrated as a rotation (quaternion RK4, :mod:`problems.imu.model.kinematics`) and compared
  with the turn the protocol prescribes. The fit matches the turns' rectangle sums exactly (9
  numbers, 9 parameters of ``M_g``), so this angle is what the model does not explain: a turn
  that wobbles off its axis. Floor: the white noise integrated over the turn, ``sd sqrt(n) dt``.
* Uncertainty: ``(J^T W J)^-1`` over the 45 (or 18) residuals, each block's variance factor
  estimated from its own residuals where it has degrees of freedom (faces: 18 numbers for 12
  parameters, twice), the noise alone for the turns, which have none: their sd is conditional
  on turns of exactly ``turn_angle_deg`` (a turn 1 deg off moves a scale by 1/360 = 0.28 %).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from metaopt.space import FloatArray
from problems.imu.ferraris.evidence import FerrarisEvidence
from problems.imu.ferraris.model import calibration_matrix, g_matrix
from problems.imu.ferraris.session import FACES, TURNS
from problems.imu.judge.crb import crb_covariance, jacobian
from problems.imu.judge.verdict import AT_FLOOR, WORSE, Verdict, floor_threshold, low_note, word
from problems.imu.model.kinematics import Motions
from problems.imu.model.triad import apply_calibration, norm_rms

Residuals = Callable[[FloatArray], FloatArray]  # scaled residuals (n, m) of candidates (n, d)


def face_samples(ev: FerrarisEvidence, x: FloatArray) -> FloatArray:
    """The raw accelerometer samples of the six faces (N, 3), face after face."""
    s = ev.session
    return np.concatenate([s.part(f, s.acc) for f in FACES])


def calibrated_acc(x: FloatArray, raw: FloatArray) -> FloatArray:
    """``a = K (y - b)`` of the accelerometer parameters (the first 12 of ``x``) for raw samples (N, 3)."""
    K, b = calibration_matrix(np.asarray(x, dtype=float)[None, :12])
    return apply_calibration(K[0], b[0], raw)


def static_norm_rms(ev: FerrarisEvidence, x: FloatArray) -> float:
    """RMS of ``||a|| - g`` over the faces' samples, m/s^2."""
    return norm_rms(calibrated_acc(x, face_samples(ev, x)), ev.gravity)


def turn_errors_deg(ev: FerrarisEvidence, x: FloatArray) -> FloatArray:
    """Error angle (deg) of each turn: the calibrated rotation against ``turn_angle`` about the turn's axis."""
    s = ev.session
    x = np.asarray(x, dtype=float)
    acc = calibrated_acc(x, s.acc)
    Pg = x[None, 12:33]
    Kg, bg = calibration_matrix(Pg)
    y = s.gyr - acc @ g_matrix(Pg)[0].T  # the g-dependent part of the bias removed
    out = []
    for axis, name in enumerate(TURNS):
        start, end = s.sections[name]
        R = Motions(s.t, np.array([start, end - 1]), np.array([start + 1, end])).rotations(Kg, bg, y)[0, 0]
        half = 0.5 * ev.turn_angle
        e = np.zeros(3)
        e[axis] = 1.0
        c, v = np.cos(half), np.sin(half) * e  # the prescribed turn as a quaternion
        expected = _quat_to_matrix(np.array([c, *v]))
        cos = np.clip((np.trace(expected.T @ R) - 1.0) / 2.0, -1.0, 1.0)
        out.append(np.degrees(np.arccos(cos)))
    return np.asarray(out)


def _quat_to_matrix(q: FloatArray) -> FloatArray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


OPTIMUM_DECREMENT = 1e-6  # a Gauss-Newton step lowering the cost by less than this share: at the optimum


def gauss_newton_decrement(fun: Residuals, x: FloatArray) -> float:
    """The share of the cost ``sum r^2`` one Gauss-Newton step from ``x`` would remove (0: at the optimum)."""
    x = np.asarray(x, dtype=float)
    J = jacobian(fun, x, 1e-6 * np.maximum(np.abs(x), 1e-3))
    r = np.asarray(fun(x[None]), dtype=float)[0]
    d = np.linalg.norm(J, axis=0)
    step, *_ = np.linalg.lstsq(J / np.where(d > 0, d, 1.0), r, rcond=None)
    fit = (J / np.where(d > 0, d, 1.0)) @ step
    return float(fit @ fit / max(r @ r, 1e-300))


def _step(said: str, sensor: str, optimum: bool) -> str:
    if said == AT_FLOOR:
        return "nothing to do: the residual is at the noise floor of this recording"
    if said == WORSE:
        return (
            "the solution is worse than no fit: check problem.gravity, the section list and turn_angle_deg, then "
            "run optimizer=lm"
        )
    if not optimum:
        return "add polish=lm (or run optimizer=lm), or raise budget: the fit is not at its least-squares optimum"
    if sensor == "gyroscope":
        return (
            "the fit is at its least-squares optimum: what is left is the turns' wobble off their axes, which the "
            "Ferraris model (each turn a rotation about one axis, its rate summed) does not describe; turn about "
            "a fixed axis (against a table edge or on a turntable) to lower it"
        )
    return (
        "the fit is at its least-squares optimum: what is left is the faces' placement, which the Ferraris model "
        "(each face exactly along an axis) does not describe; place the faces against a square reference"
    )


def acc_verdict(ev: FerrarisEvidence, x: FloatArray, formulation: str, optimum: bool) -> Verdict:
    """The accelerometer's verdict: the static norm error of the faces against its noise floor."""
    Y = face_samples(ev, x)
    a = calibrated_acc(x, Y)
    K, _ = calibration_matrix(np.asarray(x, dtype=float)[None, :12])
    norm = np.linalg.norm(a, axis=1)
    u = a / norm[:, None]
    Sigma = K[0] @ np.diag(ev.acc_sd**2) @ K[0].T
    s2 = np.einsum("ni,ij,nj->n", u, Sigma, u)
    N, p = Y.shape[0], 12
    floor = float(np.sqrt(np.mean(s2) * (1.0 - p / N)))
    residual = float(np.sqrt(np.mean((norm - ev.gravity) ** 2)))
    baseline = norm_rms(Y, ev.gravity)  # SI input: no calibration is the recorded values
    threshold = floor_threshold(float(N - p))
    return _verdict("accelerometer", "m/s^2", residual, floor, baseline, threshold, ev.acc_sd, int(N), p,
                    formulation, optimum)  # fmt: skip


def gyro_verdict(ev: FerrarisEvidence, x: FloatArray, formulation: str, optimum: bool) -> Verdict:
    """The gyroscope's verdict: the turns' error angles against the integrated white noise."""
    err = turn_errors_deg(ev, x)
    residual = float(np.sqrt(np.mean(err**2)))
    floor = float(np.degrees(np.sqrt(np.mean(ev.turn_n * np.sum(ev.gyr_sd**2))) * ev.dt))
    none = np.array(x, dtype=float)  # no gyro calibration: the raw rates as they are
    none[12:] = 0.0
    none[15:18] = 1.0
    baseline = float(np.sqrt(np.mean(turn_errors_deg(ev, none) ** 2)))
    threshold = floor_threshold(float(2 * len(TURNS)))  # two directions of each turn's error carry the noise
    return _verdict("gyroscope", "deg", residual, floor, baseline, threshold, ev.gyr_sd, len(TURNS), 21,
                    formulation, optimum)  # fmt: skip


def _verdict(
    sensor: str,
    unit: str,
    residual: float,
    floor: float,
    baseline: float,
    threshold: float,
    noise_sd: FloatArray,
    n_residuals: int,
    n_params: int,
    formulation: str,
    optimum: bool,
) -> Verdict:
    """One sensor's verdict from its residual, predicted floor, no-fit baseline and threshold (both sensors alike)."""
    said = word(residual, floor, baseline, threshold)
    ratio = residual / floor
    return Verdict(
        sensor=sensor,
        formulation=formulation,
        unit=unit,
        residual=residual,
        predicted_floor=floor,
        ratio=ratio,
        baseline=baseline,
        verdict=said,
        next_step=_step(said, sensor, optimum),
        threshold=threshold,
        noise_sd=tuple(float(v) for v in noise_sd),
        n_residuals=n_residuals,
        n_params=n_params,
        floor_still_period=floor,
        note=low_note(ratio, threshold) if said == AT_FLOOR else None,
    )


def covariance(fun: Residuals, x: FloatArray, blocks: list[tuple[int, int, int]]) -> tuple[FloatArray, list[float]]:
    """``(J^T W J)^-1`` of the scaled residuals ``fun`` at ``x`` and each block's variance factor.

    ``blocks``: ``(first row, last row + 1, parameters the block determines)``; a block with
    no degrees of freedom keeps the factor 1 (its noise alone).
    """
    x = np.asarray(x, dtype=float)
    step = 1e-6 * np.maximum(np.abs(x), 1e-3)
    J = jacobian(fun, x, step)
    r = np.asarray(fun(x[None]), dtype=float)[0]
    sigma = np.ones(r.size)
    factors = []
    for lo, hi, p in blocks:
        dof = hi - lo - p
        phi = float(r[lo:hi] @ r[lo:hi]) / dof if dof > 0 else 1.0
        factors.append(phi)
        sigma[lo:hi] = np.sqrt(max(phi, 1e-12))
    return crb_covariance(J, sigma=sigma), factors


__all__ = [
    "acc_verdict",
    "calibrated_acc",
    "covariance",
    "face_samples",
    "gauss_newton_decrement",
    "gyro_verdict",
    "static_norm_rms",
    "turn_errors_deg",
]
