"""Typed solution reports of the IMU problems: what ``solution_report`` returns and ``result.json`` holds.

Fields that do not apply to a run (truth on recorded data, invariants of the identifiable
model) are None and left out of the file. The calibration file writer
(:mod:`problems.imu.output.artifacts`) and the paper tables (:mod:`problems.imu.tables`) read these
by attribute, and the verdict and uncertainty travel as their types (:mod:`problems.imu.judge.verdict`),
so a renamed field is a type error, not a silently blank table.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from metaopt.record import SolutionReport
from problems.imu.judge.verdict import NoVerdict, Uncertainty, Verdict

_J = TypeVar("_J", bound="_Judged")


class _Judged(SolutionReport):
    """A report carrying a quality verdict and an uncertainty (:mod:`problems.imu.judge`), typed."""

    verdict: Verdict | NoVerdict | None
    uncertainty: Uncertainty | None

    def headline(self) -> str | None:
        return None if self.verdict is None else self.verdict.headline()

    def acceptable(self) -> bool | None:
        return None if self.verdict is None else self.verdict.acceptable

    def warnings(self) -> tuple[str, ...]:
        """What the console prints under the verdict: the verdict's note (too few poses, a poorly covered
        direction ...)."""
        note = getattr(self.verdict, "note", None)
        return () if not note else (str(note),)

    def printable(self) -> dict[str, Any]:
        """The report without the verdict (the headline says it) and with each parameter as value +- sd."""
        d = self.to_dict()
        d.pop("verdict", None)
        d.pop("uncertainty", None)
        d.pop("accelerometer_verdict", None)  # a headline of its own (more_headlines)
        unc = self.uncertainty
        if unc is not None:
            d["uncertainty (1 sd)"] = {
                n: f"{v:.8g} +- {s:.2g}" for n, v, s in zip(unc.names, unc.values, unc.sd, strict=True)
            } | {
                f"{n} (not fitted)": f"{v:.8g} +- {s:.2g}"
                for n, v, s in zip(unc.fixed_names, unc.fixed_values, unc.fixed_sd, strict=True)
            }
        return d

    @classmethod
    def from_dict(cls: type[_J], d: Mapping[str, Any]) -> _J:
        """The report of a ``result.json``: the verdict and uncertainty back as their types."""
        typed = dict(d)
        if typed.get("verdict") is not None:
            typed["verdict"] = Verdict.from_dict(typed["verdict"])
        if typed.get("uncertainty") is not None:
            typed["uncertainty"] = Uncertainty.from_dict(typed["uncertainty"])
        if typed.get("accelerometer_verdict") is not None:
            typed["accelerometer_verdict"] = Verdict.from_dict(typed["accelerometer_verdict"])
        return super().from_dict(typed)


@dataclass(frozen=True)
class AccelSolution(_Judged):
    """``imu_accel``: invariants, static residual and, on synthetic data, the truth beside the estimate.

    Units: biases in the recording's raw unit, ``KtK`` in (m/s^2 per raw unit)^2, residuals
    in m/s^2 (``static_mean_abs_sq_residual`` in (m/s^2)^2).
    """

    model: str
    cost: str
    samples: str
    gravity_m_s2: float
    n_samples_used: int
    static_intervals: int | None
    static_k: float | None
    static_norm_rms_m_s2: float | None
    biases: list[float]
    KtK: list[list[float]]
    static_mean_abs_sq_residual: float | None = None
    static_detection: str | None = None  # why static detection failed, when it did
    note: str | None = None  # paper12: the identifiability warning
    tri9_equivalent: dict[str, float] | None = None  # paper12: the identifiable parameters it implies
    truth_bias: list[float] | None = None
    bias_error: list[float] | None = None
    KtK_relative_error: float | None = None
    truth_tri9: dict[str, float] | None = None
    tri9_error: dict[str, float] | None = None
    truth_paper12: dict[str, float] | None = None
    truth_static_norm_rms_m_s2: float | None = None
    coverage: dict[str, Any] | None = None  # the poses' directions and what one more would give (judge/coverage.py)
    verdict: Verdict | NoVerdict | None = None  # the residual against the predicted noise floor, and what to do
    uncertainty: Uncertainty | None = None  # sd and correlations of the identifiable parameters


@dataclass(frozen=True)
class GyroSolution(_Judged):
    """``imu_gyro``: gravity-direction residuals, the fitted parameters in the paper's layout, warnings, truth.

    ``gyro_params12`` is always the 12-parameter paper layout (the ``gravity`` method's bias
    is the still-period mean). Angles in degrees, rates in rad/s, scales in rad/s per raw unit.
    """

    method: str
    static_intervals: int
    static_k: float
    transitions: int
    direction_residual_rms_deg: float
    direction_residual_max_deg: float
    direction_residual_deg: list[float]
    gyro_params12: dict[str, float]
    gyro_bias_still_period: list[float]
    nominal_scale: float
    acc_params: list[float]
    note: str | None = None  # method=paper: the degeneracy warning
    mean_static_rate_norm_rad_s: float | None = None
    earth_rate_rad_s: float | None = None
    scale_over_nominal: list[float] | None = None
    truth_params12_sensor_frame: dict[str, float] | None = None
    truth_params12: dict[str, float] | None = None
    params12_error: dict[str, float] | None = None
    truth_direction_residual_rms_deg: float | None = None
    verdict: Verdict | NoVerdict | None = None
    uncertainty: Uncertainty | None = None
    # the gravity methods: the verdict on the accelerometer step the gyroscope's directions come from
    accelerometer_verdict: Verdict | NoVerdict | None = None

    def headline(self) -> str | None:
        head = super().headline()
        return f"gyroscope: {head}" if head is not None and self.accelerometer_verdict is not None else head

    def more_headlines(self) -> tuple[str, ...]:
        v = self.accelerometer_verdict
        return () if v is None else (f"accelerometer: {v.headline()}",)


__all__ = ["AccelSolution", "GyroSolution"]
