"""Typed solution reports of the IMU problems: what ``solution_report`` returns and ``result.json`` holds.

Fields that do not apply to a run (truth on recorded data, invariants of the identifiable
model) are None and left out of the file. The calibration file writer
(:mod:`problems.imu.output.artifacts`) and the paper tables (:mod:`problems.imu.tables`) read these
by attribute, so a renamed field is a type error, not a silently blank table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from metaopt.record import SolutionReport

AT_FLOOR = "at the noise floor"


class _Judged(SolutionReport):
    """A report carrying a quality verdict (:func:`problems.imu.judge.quality.verdict`, as a plain dict)."""

    verdict: dict[str, Any] | None

    def headline(self) -> str | None:
        v = self.verdict
        if not v:
            return None
        if "residual" not in v:
            return f"NO VERDICT: {v.get('reason', 'the quality could not be judged')}"
        unit = v.get("unit", "")
        floor = v.get("predicted_floor")
        against = "" if floor is None else f" against a noise floor of {floor:.4g} (ratio {v.get('ratio', 0):.2f})"
        return (
            f"{str(v['verdict']).upper()}: residual {v['residual']:.4g} {unit}{against}; "
            f"no calibration gives {v['baseline']:.4g}. Next: {v['next_step']}"
        )

    def acceptable(self) -> bool | None:
        if not self.verdict or "residual" not in self.verdict:
            return None  # nothing to judge by
        return self.verdict.get("verdict") == AT_FLOOR

    def printable(self) -> dict[str, Any]:
        """The report without the verdict (the headline says it) and with each parameter as value +- sd."""
        d = self.to_dict()
        d.pop("verdict", None)
        unc = d.pop("uncertainty", None)
        if unc:
            d["uncertainty (1 sd)"] = {n: f"{p['value']:.8g} +- {p['sd']:.2g}" for n, p in unc["parameters"].items()}
        return d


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
    verdict: dict[str, Any] | None = None  # the residual against the predicted noise floor, and what to do
    uncertainty: dict[str, Any] | None = None  # sd and correlations of the identifiable parameters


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
    verdict: dict[str, Any] | None = None
    uncertainty: dict[str, Any] | None = None


__all__ = ["AccelSolution", "GyroSolution"]
