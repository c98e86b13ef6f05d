"""What an ``imu_ferraris`` run writes: ``calibration.yaml`` (the project's format), imucal's JSON, the Allan plot.

The file sections are the project's (:mod:`problems.imu.output.calibration`, model ``ferraris``),
so ``python -m problems.imu.apply`` applies them; ``imucal_calibration.json`` is the same
calibration as imucal's ``FerrarisCalibrationInfo`` (:mod:`problems.imu.ferraris.interchange`).
The noise model comes from the longest face, the longest still part of a Ferraris session.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from metaopt.record import RunRecord
from problems.imu.data.recording import ImuRecording
from problems.imu.ferraris.interchange import save_imucal_json
from problems.imu.ferraris.model import ACC_NAMES, GYR_NAMES, calibration_matrix, g_matrix
from problems.imu.ferraris.session import FACES
from problems.imu.output.allan_plot import save_allan_plot
from problems.imu.output.artifacts import (
    ALLAN_PLOT_FILE,
    CALIBRATION_FILE,
    _best_x,
    _fit_section,
    optimizer_alone,
    with_noise_from,
)
from problems.imu.output.calibration import Calibration, SensorCalibration, parameter_units, save_calibration

if TYPE_CHECKING:
    from problems.imu.ferraris.problem import ImuFerraris

IMUCAL_FILE = "imucal_calibration.json"


def _section_parameters(
    prefix: str, names: tuple[str, ...], x: Any, sensor: str, units: str, sds: dict[str, float]
) -> dict[str, Any]:
    """One sensor's parameters by their short names: value, unit and, when the fit has one, the sd."""
    short = tuple(n[len(prefix) :] for n in names)
    unit = parameter_units(short, sensor, units)
    out: dict[str, Any] = {n: {"value": float(v), "unit": unit[n]} for n, v in zip(short, x, strict=True)}
    for n, p in out.items():
        if prefix + n in sds:
            p["sd"] = sds[prefix + n]
    return out


def _data(problem: ImuFerraris) -> dict[str, Any]:
    s = problem.session
    return {
        "source": s.source,
        "n_samples": s.n_samples,
        "rate_hz": s.rate,
        "duration_s": s.n_samples / s.rate,
        "gravity_m_s2": problem.gravity,
        "turn_angle_deg": problem.turn_angle_deg,
        "sections": {k: list(v) for k, v in s.sections.items()},
        "sections_found_by": s.found_by,
    }


def ferraris_calibration(problem: ImuFerraris, record: RunRecord) -> Calibration:
    """The accelerometer and (sensor=both) gyroscope sections of the record's solution."""
    x = _best_x(record)
    rep = problem.solution_report(x)
    unc = rep.uncertainty
    alone = optimizer_alone(record, "accelerometer") or optimizer_alone(record, "gyroscope")
    fit = _fit_section(record)
    data = _data(problem)
    Ka, ba = calibration_matrix(x[None, :12])
    sds = {} if unc is None else unc.sd_by_name()
    acc_par = _section_parameters("acc_", ACC_NAMES, x[:12], "accelerometer", "m/s^2", sds)
    acc_res: dict[str, Any] = {
        "metric": "RMS of ||a|| - g over the six faces' samples, m/s^2",
        "before": rep.static_norm_rms_raw_m_s2,
        "before_method": "before = the recorded values",
        "after": rep.static_norm_rms_m_s2,
        "face_residual_rms_m_s2": rep.face_residual_rms_m_s2,
    }
    if unc is not None:  # one fit of both sensors: their correlations in one matrix
        acc_res["parameter_correlation"] = {"names": list(sds), "matrix": unc.rounded_correlation()}
    notes = [
        f"Ferraris calibration from the faces {', '.join(FACES)} and three turns of {problem.turn_angle_deg:g} deg; "
        f"gravity {problem.gravity:g} m/s^2 (the scales are proportional to 1/g)",
    ]
    acc = SensorCalibration(
        sensor="accelerometer",
        model="ferraris",
        verdict=rep.accelerometer_verdict,
        K=Ka[0],
        b=ba[0],
        input_units="m/s^2",
        parameters=acc_par,
        data=data,
        residuals=acc_res,
        fit=fit,
        notes=tuple(notes),
        optimizer_alone=alone,
    )
    if problem.sensor == "accelerometer":
        return Calibration(accelerometer=acc)
    Kg, bg = calibration_matrix(x[None, 12:33])
    gyr_par = _section_parameters("gyr_", GYR_NAMES, x[12:33], "gyroscope", "rad/s", sds)
    gyr_res: dict[str, Any] = {
        "metric": "error angle of each turn, the calibrated rate integrated as a rotation, deg",
        "turn_error_deg": rep.turn_error_deg,
        "after": rep.turn_error_rms_deg,
        "before": None if rep.gyroscope_verdict is None else getattr(rep.gyroscope_verdict, "baseline", None),
        "before_method": "before = the recorded rates",
    }
    gyr = SensorCalibration(
        sensor="gyroscope",
        model="ferraris",
        verdict=rep.gyroscope_verdict,
        K=Kg[0],
        b=bg[0],
        G=g_matrix(x[None, 12:33])[0],
        input_units="rad/s",
        parameters=gyr_par,
        data=data,
        residuals=gyr_res,
        fit=fit,
        notes=(*notes, rep.note or ""),
    )
    return Calibration(accelerometer=acc, gyroscope=gyr)


def longest_face(problem: ImuFerraris) -> ImuRecording:
    """The longest face of the session as a recording: the still samples the noise model reads."""
    s = problem.session
    face = max(FACES, key=lambda f: s.sections[f][1] - s.sections[f][0])
    start, end = s.sections[face]
    return ImuRecording(
        s.t[start:end], s.acc[start:end], s.gyr[start:end], "m/s^2", "rad/s", f"{s.source} (face {face})"
    )


def save_ferraris_artifacts(problem: ImuFerraris, record: RunRecord, outdir: Path) -> list[Path]:
    """Write ``calibration.yaml``, ``imucal_calibration.json`` (both sensors) and ``allan.png``; return the paths."""
    cal, noise = with_noise_from(ferraris_calibration(problem, record), longest_face(problem), None)
    paths = [save_calibration(cal, outdir / CALIBRATION_FILE)]
    if cal.gyroscope is not None:
        paths.append(save_imucal_json(cal, outdir / IMUCAL_FILE, comment=f"metaopt imu_ferraris, {record.optimizer}"))
    if noise is not None:
        paths.append(save_allan_plot(noise, outdir / ALLAN_PLOT_FILE))
    return paths


__all__ = ["IMUCAL_FILE", "ferraris_calibration", "longest_face", "save_ferraris_artifacts"]
