"""``calibration.yaml`` for a solution of ``imu_accel`` or ``imu_gyro``: the file a user applies.

:func:`save_calibration_artifacts` is the body of the problems' ``save_artifacts`` hook
(:meth:`metaopt.problem.Problem.save_artifacts`, called by the command line after a run).
Each problem builds its own sections (``ImuAccel.calibration``, ``ImuGyro.calibration``) with
the functions here, which read the problem's public state through the protocols
:class:`AccelFit` and :class:`GyroFit` (``dataset``, ``model``/``method``,
``solution_report``, ``static_norm_rms``, ``direction_residuals_deg``, ``initial_guess``):
this module imports no problem class. The file is written with
:func:`~problems.imu.output.calibration.save_calibration`.

* ``imu_accel``: the accelerometer section. Residuals: RMS of ``||a|| - g`` over the static
  samples, before (no fit: :func:`~problems.imu.output.calibration.nominal_accelerometer`) and
  after. ``paper12`` adds the identifiability note and the invariants (biases, ``K^T K``,
  the equivalent identifiable tri9 parameters): docs/IMU.md section 2.
* ``imu_gyro``: the gyroscope section. Residuals: gravity-direction residual per transition
  between static intervals in degrees (Tedaldi et al. 2014), before (still-period bias,
  isotropic scale from a 1-D scan, no misalignment: ``ImuGyro.initial_guess``) and after.
  The paper's method (Eq. 11-15) carries the degeneracy warning (docs/IMU.md section 3).
  The gravity methods calibrate the accelerometer first and express the gyro in its frame,
  so the file also holds that accelerometer calibration: apply both together.

The optimiser, seed and evaluation count come from the job's :class:`~metaopt.record.RunRecord`
(built by the command line, or by :meth:`RunRecord.from_run <metaopt.record.RunRecord.from_run>`
from Python).
"""

from __future__ import annotations

import dataclasses
import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

import numpy as np

import metaopt
from metaopt.errors import MetaoptError
from metaopt.record import RunRecord
from metaopt.space import FloatArray
from problems.imu.data.dataset import Dataset
from problems.imu.data.recording import ImuRecording
from problems.imu.fit.methods import G_NAMES, GyroMethod
from problems.imu.fit.reports import AccelSolution, GyroSolution
from problems.imu.judge.verdict import Uncertainty
from problems.imu.model.noise import NoiseModel, noise_model
from problems.imu.model.triad import (
    NOMINAL_DESCRIPTION,
    PAPER12_NAMES,
    TriadModel,
    apply_calibration,
    nominal_accelerometer,
    norm_rms,
    params_to_Kb,
)
from problems.imu.output.allan_plot import save_allan_plot
from problems.imu.output.calibration import Calibration, SensorCalibration, parameter_units, save_calibration

CALIBRATION_FILE = "calibration.yaml"
ALLAN_PLOT_FILE = "allan.png"
GYRO_FRAME_NOTE = (
    "The gravity method expresses the gyroscope in the calibrated accelerometer frame (the accelerometer section "
    "of this file, tri9 gauge): apply both sections together."
)
ACC_STEP_DESCRIPTION = (
    "first step of imu_gyro: scipy least_squares (trf) on the 10 moment residuals of the squared norm cost"
)
GYRO_BEFORE_DESCRIPTION = (
    "before = no fit: bias = mean raw gyro over the initial still period, isotropic scale from a 1-D scan of the "
    "gravity-direction cost, no misalignment"
)


class AccelFit(Protocol):
    """What the accelerometer section reads of an ``imu_accel`` problem."""

    dataset: Dataset
    samples: str

    @property
    def triad_model(self) -> TriadModel: ...

    @property
    def cost(self) -> str: ...

    def static_norm_rms(self, x: FloatArray) -> float | None: ...

    def solution_report(self, x: FloatArray) -> AccelSolution: ...


class GyroFit(Protocol):
    """What the gyroscope sections read of an ``imu_gyro`` problem."""

    dataset: Dataset
    acc_params: FloatArray
    acc_params_given: bool
    acc_model: TriadModel

    @property
    def gyro_method(self) -> GyroMethod: ...

    def initial_guess(self) -> FloatArray: ...

    def direction_residuals_deg(self, x: FloatArray) -> FloatArray: ...

    def g_matrix(self, x: FloatArray) -> FloatArray | None: ...

    def constant_bias(self, x: FloatArray) -> FloatArray: ...

    def solution_report(self, x: FloatArray) -> GyroSolution: ...


class Calibrated(Protocol):
    """A problem that writes its own calibration sections (``imu_accel``, ``imu_gyro``)."""

    dataset: Dataset

    def calibration(self, record: RunRecord) -> Calibration: ...


def _now() -> str:
    return datetime.now(UTC).replace(microsecond=0).isoformat()


def _fit_section(record: RunRecord) -> dict[str, Any]:
    res = record.result
    opt = record.config.get("optimizer") or {}
    fit = {
        "optimizer": record.optimizer,
        "optimizer_params": record.optimizer_params or ({k: v for k, v in opt.items() if k != "name"} or None),
        "polish": record.config.get("polish"),
        "seed": record.seed,
        "budget": record.budget,
        "evaluations": None if res is None else res.n_evals,
        "best_f": None if res is None else res.f,
        "metaopt_version": metaopt.__version__,
        "date": _now(),
    }
    return {k: v for k, v in fit.items() if v is not None or k in ("optimizer", "seed", "evaluations")}


def optimizer_alone(record: RunRecord, sensor: str) -> dict[str, Any] | None:
    """What the optimiser alone reached before the job's polish (``record.before_polish``), for the verdict
    section of ``sensor``; None when the job did not polish."""
    before = record.before_polish
    if not before:
        return None
    v = before.get("verdict") or {}
    if v.get("sensor") not in (None, sensor):
        return None
    out = {
        "optimizer": before.get("optimizer"),
        "polish": before.get("polish"),
        "headline": before.get("headline"),
        "verdict": v.get("verdict"),
        "residual": v.get("residual"),
        "ratio": v.get("ratio"),
        "best_f": before.get("f"),
        "evaluations": before.get("n_evals"),
        "parameters": before.get("params"),
    }
    return {k: val for k, val in out.items() if val is not None}


def _data_section(ds: Dataset, sensor: str) -> dict[str, Any]:
    rec = ds.recording
    st = ds.static
    units = rec.acc_units if sensor == "accelerometer" else rec.gyro_units
    d: dict[str, Any] = {"source": rec.source}
    m = re.fullmatch(r"synthetic\(seed=(\d+)\)", str(rec.source))
    if m:
        d["synthetic_seed"] = int(m.group(1))
    d.update(
        n_samples=rec.n_samples,
        duration_s=rec.duration,
        rate_hz=rec.rate,
        units=units,
        gravity_m_s2=float(ds.gravity),
        gravity_sd_m_s2=float(ds.gravity_sd),
        gravity_source=ds.gravity_source,
    )
    if st is not None:
        o = ds.options
        d["static_intervals"] = len(st)
        d["n_static_samples"] = int(st.lengths.sum())
        d["static_detection"] = {"k": float(st.k), "t_init": o.t_init, "window": o.window, "min_length": o.min_length}
    if ds.truth is not None:
        truth12 = ds.truth.acc_params12() if sensor == "accelerometer" else ds.truth.gyro_params12()
        d["truth_params12_sensor_frame"] = dict(zip(PAPER12_NAMES, np.asarray(truth12).tolist(), strict=True))
    return d


def gravity_note(ds: Dataset) -> str:
    """What the scales owe to the gravity: they are proportional to 1/g (docs/IMU.md section 11)."""
    g, sd = float(ds.gravity), float(ds.gravity_sd)
    head = f"The scales are proportional to 1/g: gravity {g:.6g} m/s^2, {ds.gravity_source}; "
    if sd > 0:
        return head + f"its sd {sd:g} m/s^2 ({sd / g:.2e} relative) is included in the scales' sd."
    return head + "no gravity sd enters the scales' sd."


def _parameters(names: tuple[str, ...], values: FloatArray, sensor: str, units: str) -> dict[str, dict[str, Any]]:
    unit = parameter_units(names, sensor, units)
    return {n: {"value": float(v), "unit": unit[n]} for n, v in zip(names, values, strict=True)}


def _solution(record: RunRecord, problem: AccelFit | GyroFit, cls: type[Any]) -> Any:
    """The record's typed report, or the problem's report on the record's best point."""
    rep = record.solution_as(cls)
    if rep is None:
        assert record.result is not None
        rep = problem.solution_report(record.result.x)
    return rep


def _best_x(record: RunRecord) -> FloatArray:
    if record.result is None:
        raise MetaoptError("a failed run has no solution to write a calibration for")
    return np.asarray(record.result.x, dtype=float)


def _attach_sds(parameters: dict[str, dict[str, Any]], residuals: dict[str, Any], uncertainty: Uncertainty) -> None:
    """Each parameter's sd beside its value (a fixed one too: the still-period bias, not fitted and not in
    the correlations), and the fitted parameters' correlations under ``residuals``."""
    sds = uncertainty.sd_by_name()
    for n, sd in sds.items():
        parameters[n]["sd"] = sd
    for n, sd in zip(uncertainty.fixed_names, uncertainty.fixed_sd, strict=True):
        parameters[n]["sd"] = float(sd)
    residuals["parameter_correlation"] = {"names": list(sds), "matrix": uncertainty.rounded_correlation()}


def accelerometer_calibration(problem: AccelFit, record: RunRecord) -> SensorCalibration:
    """The accelerometer section for the solution of an ``imu_accel`` run."""
    x = _best_x(record)
    triad = problem.triad_model
    K, b = triad.Kb(x[None, :])
    rec, ds = problem.dataset.recording, problem.dataset
    rep: AccelSolution = _solution(record, problem, AccelSolution)
    residuals: dict[str, Any] = {"metric": "RMS of ||a|| - g over the static samples, m/s^2"}
    if ds.static is not None:
        Y = ds.static.samples(rec.acc)
        K0, b0 = nominal_accelerometer(Y, ds.gravity)
        residuals.update(
            before=norm_rms(apply_calibration(K0, b0, Y), ds.gravity),
            before_method=NOMINAL_DESCRIPTION,
            after=problem.static_norm_rms(x),
            mean_abs_sq_residual_after=rep.static_mean_abs_sq_residual,
        )
    else:
        residuals["static_detection_failed"] = ds.static_error
    if rep.truth_static_norm_rms_m_s2 is not None:
        residuals["truth"] = rep.truth_static_norm_rms_m_s2
    invariants, notes = None, [gravity_note(ds)]
    notes += list(rep.warnings())  # the verdict's note: too few poses, a direction poorly covered ...
    if not triad.identifiable:  # paper12: only its invariants are identifiable
        invariants = {"biases": rep.biases, "KtK": rep.KtK, "tri9_equivalent": rep.tri9_equivalent}
        if rep.note:
            notes.append(rep.note)
    parameters = _parameters(triad.names, x, "accelerometer", rec.acc_units)
    if rep.uncertainty is not None:
        sds = rep.uncertainty.sd_by_name()
        if invariants is not None:
            invariants["tri9_equivalent_sd"] = sds
            invariants["tri9_equivalent_correlation"] = rep.uncertainty.rounded_correlation()
        else:
            _attach_sds(parameters, residuals, rep.uncertainty)
    return SensorCalibration(
        sensor="accelerometer",
        model=triad.name,
        verdict=rep.verdict,
        K=K[0],
        b=b[0],
        input_units=rec.acc_units,
        parameters=parameters,
        data={**_data_section(problem.dataset, "accelerometer"), "cost": problem.cost, "samples": problem.samples},
        residuals=residuals,
        fit=_fit_section(record),
        invariants=invariants,
        notes=tuple(notes),
        optimizer_alone=optimizer_alone(record, "accelerometer"),
    )


def gyro_accelerometer_calibration(problem: GyroFit, acc_rep: AccelSolution) -> SensorCalibration:
    """The accelerometer calibration an ``imu_gyro`` gravity method used (its own first step, or ``acc_params``).

    ``acc_rep``: that calibration judged as an ``imu_accel`` problem on the same data.
    """
    p = np.asarray(problem.acc_params, dtype=float)
    model = problem.acc_model
    K, b = model.Kb(p[None, :])
    rec, ds = problem.dataset.recording, problem.dataset
    assert ds.static is not None  # imu_gyro requires static intervals
    Y = ds.static.samples(rec.acc)
    K0, b0 = nominal_accelerometer(Y, ds.gravity)
    given = problem.acc_params_given
    parameters = _parameters(model.names, p, "accelerometer", rec.acc_units)
    if acc_rep.uncertainty is not None and model.identifiable:  # paper12's sd are of its tri9 equivalent
        for n, sd in acc_rep.uncertainty.sd_by_name().items():
            parameters[n]["sd"] = sd
    return SensorCalibration(
        sensor="accelerometer",
        model=model.name,
        verdict=acc_rep.verdict,
        K=K[0],
        b=b[0],
        input_units=rec.acc_units,
        parameters=parameters,
        data={**_data_section(ds, "accelerometer"), "cost": "squared", "samples": "static"},
        residuals={
            "metric": "RMS of ||a|| - g over the static samples, m/s^2",
            "before": norm_rms(apply_calibration(K0, b0, Y), ds.gravity),
            "before_method": NOMINAL_DESCRIPTION,
            "after": norm_rms(apply_calibration(K[0], b[0], Y), ds.gravity),
        },
        fit={
            "optimizer": "given (acc_params)" if given else "lm",
            "method": "given by the user" if given else ACC_STEP_DESCRIPTION,
            "metaopt_version": metaopt.__version__,
            "date": _now(),
        },
        notes=("Written with the gyroscope calibration that was fitted in this accelerometer frame.",),
    )


def gyroscope_calibration(problem: GyroFit, record: RunRecord) -> SensorCalibration:
    """The gyroscope section for the solution of an ``imu_gyro`` run."""
    x = _best_x(record)
    rep: GyroSolution = _solution(record, problem, GyroSolution)
    P12 = np.array([rep.gyro_params12[n] for n in PAPER12_NAMES])
    K, b = params_to_Kb(P12[None, :], "paper12")
    rec = problem.dataset.recording
    assert rec.gyro_units is not None  # imu_gyro requires gyroscope samples
    before = np.asarray(problem.direction_residuals_deg(problem.initial_guess()), dtype=float)
    after = np.asarray(problem.direction_residuals_deg(x), dtype=float)
    residuals: dict[str, Any] = {
        "metric": "angle between predicted and measured gravity direction per transition between static "
        "intervals, degrees",
        "transitions": int(after.size),
        "before_rms_deg": float(np.sqrt(np.mean(before**2))),
        "before_max_deg": float(before.max()),
        "before_method": GYRO_BEFORE_DESCRIPTION,
        "after_rms_deg": float(np.sqrt(np.mean(after**2))),
        "after_max_deg": float(after.max()),
    }
    if rep.truth_direction_residual_rms_deg is not None:
        residuals["truth_rms_deg"] = rep.truth_direction_residual_rms_deg
    notes: list[str] = []
    method = problem.gyro_method
    if method.earth_rate:
        if rep.note:
            notes.append(rep.note)
        residuals.update(
            mean_static_rate_norm_rad_s=rep.mean_static_rate_norm_rad_s,
            earth_rate_rad_s=rep.earth_rate_rad_s,
            scale_over_nominal=rep.scale_over_nominal,
        )
    else:
        notes.append(GYRO_FRAME_NOTE)
    parameters = _parameters(PAPER12_NAMES, P12, "gyroscope", rec.gyro_units)
    if not method.fits_bias:  # the bias is the still-period mean, not a parameter of the fit
        for n in PAPER12_NAMES[:3]:
            parameters[n]["fitted"] = False
    G = problem.g_matrix(x) if method.g_sensitivity else None
    if G is not None:  # the file's b is b0 - G a0 (the parameters keep b0, the still-period mean)
        b = problem.constant_bias(x)[None, :]
        parameters |= _parameters(G_NAMES, G.ravel(), "gyroscope", rec.gyro_units)
    if rep.uncertainty is not None:
        _attach_sds(parameters, residuals, rep.uncertainty)
    return SensorCalibration(
        sensor="gyroscope",
        verdict=rep.verdict,
        model=method.calibration_model,
        K=K[0],
        b=b[0],
        input_units=rec.gyro_units,
        parameters=parameters,
        data={**_data_section(problem.dataset, "gyroscope"), "method": method.name},
        residuals=residuals,
        fit=_fit_section(record),
        notes=tuple(notes),
        optimizer_alone=optimizer_alone(record, "gyroscope"),
        G=G,
    )


def calibration_of(problem: Any, record: RunRecord) -> Calibration:
    """The :class:`Calibration` of the solution of an ``imu_accel`` or ``imu_gyro`` run (each builds its own)."""
    build = getattr(problem, "calibration", None)
    if callable(build):
        cal = build(record)
        if isinstance(cal, Calibration):
            return cal
    kind = getattr(problem, "name", "") or type(problem).__name__
    raise MetaoptError(f"problem {kind!r} is not an IMU calibration problem (imu_accel or imu_gyro)")


def with_noise_model(problem: Calibrated, cal: Calibration) -> tuple[Calibration, NoiseModel | None]:
    """``cal`` with each sensor's stochastic error model from the initial still period (or why there is none)."""
    return with_noise_from(cal, problem.dataset.recording, problem.dataset.options.t_init)


def with_noise_from(
    cal: Calibration, recording: ImuRecording, t_init: float | None
) -> tuple[Calibration, NoiseModel | None]:
    """``cal`` with each sensor's stochastic error model from the still samples ``t < t0 + t_init`` of
    ``recording`` (all of it for None), or why there is none."""
    try:
        noise = noise_model(
            recording,
            t_init,
            acc_K=None if cal.accelerometer is None else cal.accelerometer.K,
            gyro_K=None if cal.gyroscope is None else cal.gyroscope.K,
            sensors=tuple(s.sensor for s in cal.sensors),
        )
    except MetaoptError as exc:  # a short or disturbed still period must not cost the calibration
        failed = {"error": str(exc)}
        sections = {s.sensor: dataclasses.replace(s, noise=failed) for s in cal.sensors}
        return Calibration(**sections), None
    common = {k: v for k, v in noise.to_dict(curve=False).items() if k not in ("accelerometer", "gyroscope")}
    sections = {}
    for sec in cal.sensors:
        part = getattr(noise, sec.sensor)
        sections[sec.sensor] = (
            sec if part is None else dataclasses.replace(sec, noise={**common, **part.to_dict(False)})
        )
    return Calibration(**sections), noise


def save_calibration_artifacts(problem: Any, record: RunRecord, outdir: Path) -> list[Path]:
    """Write ``outdir/calibration.yaml`` and ``allan.png`` (the noise model's plot) for ``record``; return the paths."""
    outdir = Path(outdir)
    cal, noise = with_noise_model(problem, calibration_of(problem, record))
    paths = [save_calibration(cal, outdir / CALIBRATION_FILE)]
    if noise is not None:
        paths.append(save_allan_plot(noise, outdir / ALLAN_PLOT_FILE))
    return paths


__all__ = [
    "ALLAN_PLOT_FILE",
    "CALIBRATION_FILE",
    "accelerometer_calibration",
    "calibration_of",
    "gyro_accelerometer_calibration",
    "gyroscope_calibration",
    "save_calibration_artifacts",
    "with_noise_from",
    "with_noise_model",
]
