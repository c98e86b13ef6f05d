"""``imu_ferraris``: the Ferraris calibration (six faces, three turns) of imucal's model, as an optimisation problem.

Ferraris, Grimaldi and Parvis (1995) as imucal implements it (``FerrarisCalibration``, a closed
form); here the same model (:mod:`problems.imu.ferraris.model`) is fitted by least squares over
the residuals of :mod:`problems.imu.ferraris.evidence`, so that every registered optimiser
solves it: a box around the session's nominal values, a cost vectorised over candidates (a few
3x3 products each: every residual is a sum over a section), residuals for LM, named parameters.

``sensor="both"`` (default): 33 parameters, the accelerometer's 12 then the gyroscope's 21
(``acc_*``, ``gyr_*``); ``"accelerometer"``: the 12 alone. ``method="norm"`` asks for the
project's norm model (tri9) on the same recording and is refused in one line: six poses for 9
parameters (docs/IMU.md section 15).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError, check_choice
from metaopt.problem import Problem
from metaopt.record import RunRecord
from metaopt.registry import register_problem
from metaopt.space import FloatArray
from problems.imu.ferraris import judge
from problems.imu.ferraris.evidence import FerrarisEvidence
from problems.imu.ferraris.model import ACC_NAMES, GYR_NAMES
from problems.imu.ferraris.session import EXAMPLE_RATE, EXAMPLE_SECTIONS, EXAMPLE_SESSION, FerrarisSession, load_session
from problems.imu.fit.reports import _Judged
from problems.imu.judge.coverage import check_pose_count, distinct_poses
from problems.imu.judge.verdict import AT_FLOOR, NoVerdict, Uncertainty, Verdict, correlation, judgement

SENSORS = ("both", "accelerometer")
METHODS = ("ferraris", "norm")
FACE_WEIGHTS = ("placement", "equal")
MISALIGNMENT_HALF_WIDTH = 0.1  # |R_ij|: imucal's example sensor has up to 0.04
SCALE_BAND = 0.2  # scales within +-20 % of the session's nominal value
G_HALF_WIDTH = 2e-3  # rad/s per m/s^2 (about 1.1 deg/s per g), as imu_gyro's gravity_gsens box
TURN_SD_NOTE = (
    "The gyroscope's scales and misalignments come from three turns, 9 numbers for their 9 parameters: nothing "
    "checks the turn angles, so their sds are the noise's alone, conditional on turns of exactly turn_angle_deg "
    "(a turn 1 deg off moves its axis's scale by 1/360 = 0.28 %)."
)


@dataclass(frozen=True)
class FerrarisSolution(_Judged):
    """``imu_ferraris``: calibrated residuals, both verdicts and the uncertainty of every parameter.

    Units: m/s^2 (accelerometer), deg (turn errors), rad/s (gyroscope at rest).
    """

    sensor: str
    gravity_m_s2: float
    turn_angle_deg: float
    sections_found_by: str
    static_norm_rms_m_s2: float
    static_norm_rms_raw_m_s2: float
    face_residual_rms_m_s2: float
    turn_error_deg: list[float] | None = None
    turn_error_rms_deg: float | None = None
    accelerometer_verdict: Verdict | NoVerdict | None = None
    gyroscope_verdict: Verdict | NoVerdict | None = None
    verdict: Verdict | NoVerdict | None = (
        None  # the gyroscope's when it is fitted and the accelerometer is at the floor
    )
    uncertainty: Uncertainty | None = None  # every fitted parameter, accelerometer and gyroscope together
    note: str | None = None

    def warnings(self) -> tuple[str, ...]:
        other = self.accelerometer_verdict if self.verdict is not self.accelerometer_verdict else None
        lines = [] if other is None else [f"accelerometer: {other.headline()}"]
        return (*lines, *super().warnings())


@register_problem("imu_ferraris")
class ImuFerraris(Problem):
    """Ferraris calibration of an accelerometer and gyroscope from six faces and three turns (imucal's model).

    Parameters
    ----------
    data : str
        imucal's session CSV (``acc_x..acc_z`` m/s^2, ``gyr_x..gyr_z`` deg/s), plain or gzipped;
        ``"example"`` (default): imucal's own ``example_ferraris_session.csv``, shipped with the project.
    sections : str or None
        imucal's section list (JSON); ``"auto"``: found in the data; None (default): the example's
        list for ``data="example"``, found in the data otherwise.
    sensor : str
        ``"both"`` (default, 33 parameters) or ``"accelerometer"`` (12).
    method : str
        ``"ferraris"`` (default) or ``"norm"`` (the norm model: refused, six poses are too few).
    rate : float
        Sampling rate, Hz (102.4, the example's).
    gravity : float
        Local gravity, m/s^2 (9.81, imucal's default).
    turn_angle_deg : float
        The angle of each turn, signed as the gyroscope reads it (-360: imucal's default, clockwise).
    face_weights : str
        ``"placement"`` (default): the faces' components across their axes weighted by the placement's
        sd, those along by the noise (:mod:`problems.imu.ferraris.evidence`); ``"equal"``: all alike.
    """

    single_basin = True  # least squares from a box around the nominal values
    wants_polish = True
    description = "IMU Ferraris calibration (six faces, three turns; imucal's model): accelerometer and gyroscope"

    def __init__(
        self,
        *,
        data: str = "example",
        sections: str | None = None,
        sensor: str = "both",
        method: str = "ferraris",
        rate: float = EXAMPLE_RATE,
        gravity: float = 9.81,
        turn_angle_deg: float = -360.0,
        face_weights: str = "placement",
    ) -> None:
        self.sensor = check_choice("sensor", sensor, SENSORS)
        self.method = check_choice("method", method, METHODS)
        self.face_weights = check_choice("face_weights", face_weights, FACE_WEIGHTS)
        if not (np.isfinite(gravity) and 9.7 < gravity < 9.9):
            raise MetaoptError(f"gravity={gravity!r} m/s^2 is not found on Earth; pass the local gravity (about 9.81)")
        if not (np.isfinite(turn_angle_deg) and abs(turn_angle_deg) >= 90):
            raise MetaoptError(f"turn_angle_deg={turn_angle_deg!r}: give the signed angle of each turn, e.g. -360")
        path = EXAMPLE_SESSION if data == "example" else Path(data)
        listed: str | Path | None
        if sections == "auto":
            listed = None
        elif sections is None:
            listed = EXAMPLE_SECTIONS if data == "example" else None
        else:
            listed = sections
        session = load_session(path, listed, rate=rate, turn_angle_deg=turn_angle_deg)
        self._build(session, gravity, turn_angle_deg)

    @classmethod
    def from_session(
        cls,
        session: FerrarisSession,
        *,
        sensor: str = "both",
        gravity: float = 9.81,
        turn_angle_deg: float = -360.0,
        face_weights: str = "placement",
    ) -> ImuFerraris:
        """The problem on a session already read (no file is read)."""
        self = cls.__new__(cls)
        self.sensor = check_choice("sensor", sensor, SENSORS)
        self.face_weights = check_choice("face_weights", face_weights, FACE_WEIGHTS)
        self.method = "ferraris"
        self._build(session, gravity, turn_angle_deg)
        return self

    def _build(self, session: FerrarisSession, gravity: float, turn_angle_deg: float) -> None:
        ev = FerrarisEvidence.of(session, gravity, turn_angle_deg, self.face_weights)
        self.evidence_ = ev
        self.session = session
        self.gravity = float(gravity)
        self.turn_angle_deg = float(turn_angle_deg)
        if self.method == "norm":
            refuse_norm_method(ev)
        _check_turn_sense(ev, turn_angle_deg)
        lower, upper = _box(ev, self.sensor)
        names = ACC_NAMES if self.sensor == "accelerometer" else ACC_NAMES + GYR_NAMES
        super().__init__(lower, upper, param_names=names)

    # -- the objective -------------------------------------------------------------------
    def _scaled_residuals(self, X: FloatArray) -> FloatArray:
        ev = self.evidence_
        acc = ev.acc_residuals(X[:, :12])
        if self.sensor == "accelerometer":
            return acc
        return np.concatenate([acc, ev.gyro_residuals(X[:, :12], X[:, 12:33])], axis=1)

    def _residuals(self, X: FloatArray) -> FloatArray:
        R = self._scaled_residuals(X)
        return R / np.sqrt(R.shape[1])  # the cost is the mean square of the scaled residuals

    def _evaluate(self, X: FloatArray) -> FloatArray:
        R = self._residuals(X)
        return np.einsum("ij,ij->i", R, R)

    def initial_guess(self) -> FloatArray:
        """The box's centre: nominal biases and scales, no misalignment, no g-dependency."""
        return 0.5 * (self.lower + self.upper)

    # -- judge -----------------------------------------------------------------------------
    @property
    def formulation(self) -> str:
        return f"ferraris, sensor={self.sensor}, face_weights={self.face_weights}"

    def verdicts(self, x: ArrayLike) -> tuple[Verdict, Verdict | None]:
        """The accelerometer's verdict and (sensor=both) the gyroscope's."""
        xx = np.asarray(x, dtype=float)
        optimum = self.at_optimum(xx)
        acc = judge.acc_verdict(self.evidence_, xx, self.formulation, optimum)
        if self.sensor == "accelerometer":
            return acc, None
        return acc, judge.gyro_verdict(self.evidence_, xx, self.formulation, optimum)

    def at_optimum(self, x: ArrayLike) -> bool:
        """Whether ``x`` is at the least-squares optimum: a Gauss-Newton step would remove almost nothing."""
        return (
            judge.gauss_newton_decrement(self._scaled_residuals, np.asarray(x, dtype=float)) < judge.OPTIMUM_DECREMENT
        )

    def verdict(self, x: ArrayLike) -> Verdict:
        """The gyroscope's verdict when it is fitted and the accelerometer is at the floor, else the accelerometer's."""
        acc, gyr = self.verdicts(x)
        return acc if gyr is None or acc.verdict != AT_FLOOR else gyr

    def uncertainty(self, x: ArrayLike, *, errors: str = "robust") -> Uncertainty:
        """sd and correlations of every parameter (module docstring of :mod:`problems.imu.ferraris.judge`)."""
        check_choice("errors", errors, ("robust", "white"))
        blocks = [(0, 6, 6), (6, 18, 6)] + ([] if self.sensor == "accelerometer" else [(18, 36, 12), (36, 45, 9)])
        cov, phi = judge.covariance(self._scaled_residuals, np.asarray(x, dtype=float), blocks)
        sd, corr = correlation(cov)
        labels = ("faces along their axes", "faces across", "gyroscope at rest", "turns")
        said = ", ".join(f"{lab} {np.sqrt(p):.3g}" for lab, p in zip(labels, phi, strict=False))
        method = (
            "(J^T W J)^-1 of the scaled Ferraris residuals, W per block from its own residuals (sd over the noise "
            f"scale: {said}); the faces along their axes and the turns have no degrees of freedom: their noise "
            "scales alone"
        )
        names = self.param_names or ()
        return Uncertainty("accelerometer", names, np.asarray(x, dtype=float), sd, corr, method)

    def solution_report(self, x: FloatArray) -> FerrarisSolution:
        xx = np.asarray(x, dtype=float)
        ev = self.evidence_
        face = ev.acc_errors(xx[None, :12])[0]
        verdict, unc = judgement(self, xx)
        acc, gyr = self.verdicts(xx)
        turns = None if self.sensor == "accelerometer" else judge.turn_errors_deg(ev, xx)
        return FerrarisSolution(
            sensor=self.sensor,
            gravity_m_s2=self.gravity,
            turn_angle_deg=self.turn_angle_deg,
            sections_found_by=self.session.found_by,
            static_norm_rms_m_s2=judge.static_norm_rms(ev, xx),
            static_norm_rms_raw_m_s2=acc.baseline,
            face_residual_rms_m_s2=float(np.sqrt(np.mean(face**2))),
            turn_error_deg=None if turns is None else turns.tolist(),
            turn_error_rms_deg=None if turns is None else float(np.sqrt(np.mean(turns**2))),
            accelerometer_verdict=acc,
            gyroscope_verdict=gyr,
            verdict=verdict,
            uncertainty=unc,
            note=None if self.sensor == "accelerometer" else TURN_SD_NOTE,
        )

    # -- output ----------------------------------------------------------------------------
    def calibration(self, record: RunRecord) -> Any:
        from problems.imu.ferraris.output import ferraris_calibration

        return ferraris_calibration(self, record)

    def save_artifacts(self, record: RunRecord, outdir: Path) -> list[Path]:
        """``calibration.yaml``, imucal's ``imucal_calibration.json`` (sensor=both) and the Allan plot."""
        from problems.imu.ferraris.output import save_ferraris_artifacts

        return save_ferraris_artifacts(self, record, Path(outdir))


def refuse_norm_method(ev: FerrarisEvidence) -> None:
    """One line: the norm model (tri9, 9 parameters) is not determined by a Ferraris session's six poses."""
    u = ev.face_acc / np.linalg.norm(ev.face_acc, axis=1, keepdims=True)
    try:
        check_pose_count(distinct_poses(u), 9, "accelerometer's norm model (tri9)", ev.session.source)
    except MetaoptError as exc:
        raise MetaoptError(
            f"{exc}. This Ferraris recording allows the Ferraris fit, which knows each face's orientation: "
            "problem.method=ferraris (12 accelerometer parameters from the 18 numbers of the six face means; with "
            "the three turns, 21 gyroscope parameters)"
        ) from None
    raise MetaoptError(f"{ev.session.source}: method=norm is not offered on a Ferraris session; use method=ferraris")


def _check_turn_sense(ev: FerrarisEvidence, turn_angle_deg: float) -> None:
    """One line when a turn reads against the sense of ``turn_angle_deg`` (imucal's sign convention)."""
    read = np.degrees(np.diag(ev.turn_gyr) * ev.dt)
    for axis, deg in enumerate(read):
        if np.sign(deg) != np.sign(turn_angle_deg):
            raise MetaoptError(
                f"{ev.session.source}: the turn about {'xyz'[axis]} reads {deg:+.0f} deg on the gyroscope but "
                f"turn_angle_deg = {turn_angle_deg:g}: pass problem.turn_angle_deg={-turn_angle_deg:g} (the turns' "
                "sense as the gyroscope reads it)"
            )


def _box(ev: FerrarisEvidence, sensor: str) -> tuple[FloatArray, FloatArray]:
    """A box around the session's nominal values (not its solution): biases about the faces' midpoint."""
    mid = ev.face_acc.mean(axis=0)
    pairs = ev.face_acc[0::2] - ev.face_acc[1::2]  # x_p - x_a, ...: 2 g M e_i
    k_acc = np.abs(np.diag(pairs)) / (2.0 * ev.gravity)
    acc_c = np.concatenate([mid, k_acc, np.zeros(6)])
    acc_h = np.concatenate([np.full(3, 0.05 * ev.gravity), SCALE_BAND * k_acc, np.full(6, MISALIGNMENT_HALF_WIDTH)])
    if sensor == "accelerometer":
        return acc_c - acc_h, acc_c + acc_h
    rest = np.average(ev.face_gyr, axis=0, weights=ev.face_n)
    k_gyr = np.abs(np.diag(ev.turn_gyr)) * ev.dt / abs(ev.turn_angle)
    gyr_c = np.concatenate([rest, k_gyr, np.zeros(6), np.zeros(9)])
    gyr_h = np.concatenate(
        [
            np.full(3, max(0.02, 10 * float(np.max(ev.gyr_sd)))),
            SCALE_BAND * k_gyr,
            np.full(6, MISALIGNMENT_HALF_WIDTH),
            np.full(9, G_HALF_WIDTH),
        ]
    )
    c, h = np.concatenate([acc_c, gyr_c]), np.concatenate([acc_h, gyr_h])
    return c - h, c + h


__all__ = ["FerrarisSolution", "ImuFerraris", "refuse_norm_method"]
