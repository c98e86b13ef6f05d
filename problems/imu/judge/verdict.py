"""What a judge says of a calibration, typed from the judge to the report, the console and the file.

:class:`Verdict` (the residual against the noise floor of the recording, one word, the next
step), :class:`NoVerdict` (why there is none) and :class:`Uncertainty` (sd and correlations
of the identifiable parameters) are the only forms these facts take: the solution reports and
``calibration.yaml`` hold the objects themselves, :meth:`Verdict.headline` is the one place
they are put into words, and each class's ``to_dict`` / ``from_dict`` pair is the one place
they become plain values (JSON, YAML) and come back. The words, the threshold of "at the noise
floor" and the still-period noise are shared by the accelerometer and gyroscope judges
(:mod:`problems.imu.judge.accel`, :mod:`problems.imu.judge.gyro`; the method is described in
docs/IMU.md section 11).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.plain import to_plain
from metaopt.space import FloatArray
from problems.imu.data.recording import ImuRecording

_Fit = TypeVar("_Fit")


def fit_once(fits: dict[bytes, _Fit], x: ArrayLike, build: Callable[[], _Fit]) -> _Fit:
    """The fit at ``x`` from ``fits`` (keyed by the solution's bytes), built once by ``build``: a judge's
    verdict, uncertainty and coverage all read the same fit of the same solution."""
    key = np.asarray(x, dtype=float).tobytes()
    fit = fits.get(key)
    if fit is None:
        fit = fits[key] = build()
    return fit


AT_FLOOR = "at the noise floor"
CLOSE = "close"
NOT_CONVERGED = "not converged"
WORSE = "worse than no calibration"
DEGENERATE = "degenerate fitness"
UNDETERMINED = "poorly determined by the poses"  # at the floor of its own poses, which leave a direction uncovered
REFLECTED = "reflected axes"  # det K < 0: the residual of a mirror image of the sensor, not a calibration
NO_VERDICT = "no verdict"
VERDICTS = (AT_FLOOR, CLOSE, NOT_CONVERGED, WORSE, DEGENERATE, UNDETERMINED, REFLECTED)

FLOOR_RATIO = 1.05  # smallest "at the noise floor" threshold: room for a floor predicted a few per cent low
CLOSE_RATIO = 2.0
FLOOR_QUANTILE = 0.999  # a perfect calibration exceeds the statistical threshold once in 1000 recordings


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
    fixed_names : tuple of str
        Quantities the fit takes as given but measures from the recording (the gyroscope's
        still-period bias of ``method=gravity``); empty for the others.
    fixed_values, fixed_sd : (f,) arrays
        Their values and standard deviations (not in ``correlation``).
    """

    sensor: str
    names: tuple[str, ...]
    values: FloatArray
    sd: FloatArray
    correlation: FloatArray
    method: str
    fixed_names: tuple[str, ...] = ()
    fixed_values: FloatArray = field(default_factory=lambda: np.zeros(0))
    fixed_sd: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def cov(self) -> FloatArray:
        """The covariance matrix (d, d)."""
        return np.asarray(self.correlation * np.outer(self.sd, self.sd))

    def z_scores(self, truth: ArrayLike) -> FloatArray:
        """``(value - truth) / sd`` (d,) per parameter."""
        return np.asarray((self.values - np.asarray(truth, dtype=float)) / self.sd)

    def sd_by_name(self) -> dict[str, float]:
        """``{name: sd}`` in parameter order."""
        return {n: float(s) for n, s in zip(self.names, self.sd, strict=True)}

    def rounded_correlation(self) -> list[list[float]]:
        """The correlation matrix to 6 decimals, as files hold it."""
        return list(to_plain(np.round(self.correlation, 6)))

    def to_dict(self) -> dict[str, Any]:
        """Plain values: ``{"sensor", "method", "parameters": {name: {value, sd}}, "names", "correlation"}``."""
        return {
            "sensor": self.sensor,
            "method": self.method,
            "parameters": {
                n: {"value": float(v), "sd": float(s)} for n, v, s in zip(self.names, self.values, self.sd, strict=True)
            },
            "names": list(self.names),
            "correlation": self.rounded_correlation(),
            **(
                {
                    "fixed": {
                        n: {"value": float(v), "sd": float(s)}
                        for n, v, s in zip(self.fixed_names, self.fixed_values, self.fixed_sd, strict=True)
                    }
                }
                if self.fixed_names
                else {}
            ),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Uncertainty:
        """The inverse of :meth:`to_dict` (the correlations as rounded in the file)."""
        try:
            params = d["parameters"]
            names = tuple(d.get("names") or params)
            fixed = d.get("fixed") or {}
            return cls(
                sensor=str(d["sensor"]),
                names=names,
                values=np.array([float(params[n]["value"]) for n in names]),
                sd=np.array([float(params[n]["sd"]) for n in names]),
                correlation=np.asarray(d["correlation"], dtype=float),
                method=str(d["method"]),
                fixed_names=tuple(fixed),
                fixed_values=np.array([float(fixed[n]["value"]) for n in fixed]),
                fixed_sd=np.array([float(fixed[n]["sd"]) for n in fixed]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise MetaoptError(f"not an uncertainty: {type(exc).__name__} {exc}") from None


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
    caveat : str or None
        What the verdict cannot vouch for, said in the headline (a gravity taken on trust).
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
    caveat: str | None = None

    @property
    def acceptable(self) -> bool:
        """At the noise floor: nothing left to fit."""
        return self.verdict == AT_FLOOR

    def headline(self, stage: str | None = None) -> str:
        """The verdict in one line: the console's first line and the strict check's message.

        ``stage`` names an intermediate stage (``"hod alone"``, before the polish): the line then
        starts with it and has no next step (the job went on)."""
        floor = self.predicted_floor
        against = "" if floor is None else f" against a noise floor of {floor:.4g} (ratio {self.ratio or 0:.2f})"
        caveat = f" ({self.caveat})" if self.caveat else ""
        line = f"{self.verdict.upper()}{caveat}: residual {self.residual:.4g} {self.unit}{against}; "
        line += f"no calibration gives {self.baseline:.4g}"
        return f"{stage}: {line}" if stage else f"{line}. Next: {self.next_step}"

    def to_dict(self) -> dict[str, Any]:
        """Plain values; fields that do not apply (None) are left out."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        return {k: to_plain(v) for k, v in d.items() if v is not None}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Verdict | NoVerdict:
        """The inverse of :meth:`to_dict`, and of :meth:`NoVerdict.to_dict` (no ``residual``: no verdict)."""
        if "residual" not in d:
            return NoVerdict(str(d.get("reason", "the quality could not be judged")))
        # to_dict leaves out the fields that are None: they come back as None
        values: dict[str, Any] = {f.name: d.get(f.name) for f in fields(cls) if f.name in d or "None" in str(f.type)}
        values["noise_sd"] = tuple(float(v) for v in values.get("noise_sd") or ())
        try:
            return cls(**values)
        except TypeError as exc:
            raise MetaoptError(f"not a verdict: {exc}") from None


@dataclass(frozen=True, eq=False)
class NoVerdict:
    """Why a solution could not be judged (no static intervals, a too short still period, ...)."""

    reason: str
    verdict: str = NO_VERDICT

    @property
    def acceptable(self) -> None:
        """Nothing to judge by."""
        return None

    def headline(self) -> str:
        return f"NO VERDICT: {self.reason}"

    def to_dict(self) -> dict[str, Any]:
        return {"verdict": self.verdict, "reason": self.reason}


class Judge(Protocol):
    """What can judge its own solutions: the IMU problems (``imu_accel``, ``imu_gyro``)."""

    def uncertainty(self, x: ArrayLike, *, errors: str = "robust") -> Uncertainty: ...

    def verdict(self, x: ArrayLike) -> Verdict: ...


def judgement(judge: Judge, x: ArrayLike) -> tuple[Verdict | NoVerdict, Uncertainty | None]:
    """The verdict (or why there is none) and the uncertainty (None where none applies) for a report."""
    try:
        unc: Uncertainty | None = judge.uncertainty(x)
    except MetaoptError:  # degenerate fitness or a non-positive K^T K: no uncertainty to state
        unc = None
    try:
        judged: Verdict | NoVerdict = judge.verdict(x)
    except MetaoptError as exc:  # no static intervals (samples=all): no floor to compare with
        judged = NoVerdict(str(exc))
    return judged, unc


# -- shared by the two judges ---------------------------------------------------------------------
def still_noise(recording: ImuRecording, t_init: float) -> tuple[FloatArray, FloatArray | None, int]:
    """Per-axis sd of the raw accelerometer and gyro samples over ``t < t0 + t_init``, and their count."""
    t = np.asarray(recording.t, dtype=float)
    n = int(np.searchsorted(t, t[0] + float(t_init), side="left"))
    if n < 10:
        raise MetaoptError(
            f"the initial still period (t_init={t_init} s) holds {n} samples; "
            "the noise floor needs at least 10: raise problem.t_init"
        )
    acc = np.asarray(recording.acc, dtype=float)[:n].std(axis=0)
    gyro = None if recording.gyro is None else np.asarray(recording.gyro, dtype=float)[:n].std(axis=0)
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


def word(residual: float, floor: float, baseline: float, threshold: float) -> str:
    """The verdict word of a residual against its floor, its no-fit baseline and the floor threshold."""
    if residual >= baseline:
        return WORSE
    ratio = residual / floor
    if ratio <= threshold:
        return AT_FLOOR
    if ratio <= max(CLOSE_RATIO, threshold):
        return CLOSE
    return NOT_CONVERGED


def low_note(ratio: float, threshold: float) -> str | None:
    """The warning for a residual well below its floor (a still period noisier than the poses), else None."""
    if ratio < 1.0 / threshold:
        return (
            "the residual is below the predicted floor: the initial still period is noisier than the poses "
            "(movement during t < t0 + t_init?); check problem.t_init"
        )
    return None


def correlation(cov: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Standard deviations and the correlation matrix (unit diagonal) of a covariance."""
    sd = np.sqrt(np.diag(cov))
    corr = cov / np.outer(sd, sd)
    np.fill_diagonal(corr, 1.0)
    return sd, np.asarray(corr)


__all__ = [
    "AT_FLOOR",
    "CLOSE",
    "DEGENERATE",
    "NOT_CONVERGED",
    "NO_VERDICT",
    "REFLECTED",
    "UNDETERMINED",
    "VERDICTS",
    "WORSE",
    "Judge",
    "NoVerdict",
    "Uncertainty",
    "Verdict",
    "correlation",
    "floor_threshold",
    "judgement",
    "low_note",
    "still_noise",
    "word",
]
