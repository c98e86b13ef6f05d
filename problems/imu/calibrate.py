"""Calibrate an IMU from Python in a few lines: fit, judge, save by sensor and date, find again, apply.

::

    from problems.imu.calibrate import apply_to, calibrate, find_calibration

    fit = calibrate("acc.txt", gyro_data="gyro.txt", gravity=9.81744)
    print(fit.verdicts)                      # {'accelerometer': 'at the noise floor', 'gyroscope': ...}
    fit.save_to_folder("calibrations", sensor_id="imu-17")
    cal = find_calibration("calibrations", sensor_id="imu-17")        # the newest, or the one before a date
    calibrated = apply_to(cal, load_recording("walk.txt", "walk_gyro.txt"))  # {"acc": m/s^2, "gyro": rad/s}

The fits are the ones that reach the noise floor: the accelerometer with the identifiable
tri9 model by Levenberg-Marquardt on the moments cost, the gyroscope (when the recording has
one) by gravity directions between static poses, in the calibrated accelerometer frame. Any
optimizer name and any data option of :class:`problems.imu.data.dataset.DataOptions` can be passed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import UTC, datetime
from os import PathLike
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits

from metaopt.errors import MetaoptError
from metaopt.minimize import minimize
from metaopt.record import RunRecord
from metaopt.registry import get_problem
from metaopt.space import FloatArray
from problems.imu.data.recording import ImuRecording, load_recording
from problems.imu.judge.verdict import NO_VERDICT
from problems.imu.output.artifacts import calibration_of, with_noise_model
from problems.imu.output.calibration import Calibration, load_calibration, save_calibration

_STAMP = "%Y%m%dT%H%M%SZ"
_NAME = re.compile(r"^(?P<sensor>.+)_(?P<stamp>\d{8}T\d{6}Z)\.yaml$")


@dataclass(frozen=True)
class CalibrationResult:
    """A fitted calibration with the run behind it.

    Attributes
    ----------
    calibration : Calibration
        The sections (``accelerometer``, ``gyroscope``), each with its verdict, parameters
        (value, unit, sd) and noise model.
    record : RunRecord
        The optimisation run (result, config, solution report).
    """

    calibration: Calibration
    record: RunRecord

    @property
    def sensors(self) -> tuple[Any, ...]:
        return self.calibration.sensors

    @property
    def verdicts(self) -> dict[str, str]:
        """``{sensor: verdict word}``."""
        return {s.sensor: NO_VERDICT if s.verdict is None else s.verdict.verdict for s in self.sensors}

    def save(self, path: str | PathLike[str]) -> Path:
        """Write the calibration file (YAML; ``.json`` for JSON)."""
        return save_calibration(self.calibration, Path(path))

    def save_to_folder(self, folder: str | PathLike[str], *, sensor_id: str, when: datetime | None = None) -> Path:
        """Write ``<folder>/<sensor_id>_<UTC time>.yaml`` (found again by :func:`find_calibration`)."""
        return save_to_folder(self.calibration, folder, sensor_id=sensor_id, when=when)

    def apply_to(self, recording: ImuRecording) -> dict[str, FloatArray]:
        return apply_to(self.calibration, recording)


def calibrate(
    data: str | PathLike[str],
    *,
    gyro_data: str | PathLike[str] | None = None,
    optimizer: str = "lm",
    budget: int = 2000,
    seed: int = 0,
    blas_threads: int | None = 1,
    **options: Any,
) -> CalibrationResult:
    """Calibrate the accelerometer and, when the recording has one, the gyroscope of ``data``.

    ``options`` are data options (``gravity``, ``latitude``, ``acc_units``, ``columns``,
    ``t_init``, ...). Bad input raises :class:`MetaoptError` with a message naming the file.
    ``blas_threads``: BLAS threads for the whole calibration (default 1, as a job on the command
    line: its products are (N, 3) by (3, 3), which more threads only slow down, several times in
    CPU on a busy machine); None leaves the libraries' own setting.
    """
    if blas_threads is not None and (
        isinstance(blas_threads, bool) or not isinstance(blas_threads, int) or blas_threads < 1
    ):
        raise MetaoptError(f"blas_threads must be a positive integer or None, got {blas_threads!r}")
    options = {"data": str(data), **options}
    if gyro_data is not None:
        options["gyro_data"] = str(gyro_data)
    with threadpool_limits(limits=blas_threads):
        problem = get_problem("imu_gyro_gravity" if _has_gyro(options) else "imu_accel_tri9", **options)
        result = minimize(problem, optimizer, budget=budget, seed=seed, blas_threads=blas_threads)
        record = RunRecord.from_run(problem, result)
        calibration, _ = with_noise_model(problem, calibration_of(problem, record))
    return CalibrationResult(calibration, record)


def _has_gyro(options: dict[str, Any]) -> bool:
    if options.get("gyro_data") is not None:
        return True
    if options["data"] == "synthetic":
        return True
    # one file may hold both triads
    keys = ("format", "columns", "acc_units", "gyro_units", "rate", "check_saturation")
    rec = load_recording(options["data"], **{k: options[k] for k in keys if k in options})
    return rec.gyro is not None


def save_to_folder(
    calibration: Calibration, folder: str | PathLike[str], *, sensor_id: str, when: datetime | None = None
) -> Path:
    """Write ``calibration`` as ``<folder>/<sensor_id>_<YYYYmmddTHHMMSSZ>.yaml`` (UTC, now by default)."""
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9.-]*", sensor_id):
        raise MetaoptError(f"sensor_id={sensor_id!r}: use letters, digits, '.' and '-' (it is part of a file name)")
    stamp = (when or datetime.now(UTC)).astimezone(UTC).strftime(_STAMP)
    return save_calibration(calibration, Path(folder) / f"{sensor_id}_{stamp}.yaml")


def find_calibration(folder: str | PathLike[str], *, sensor_id: str, before: datetime | None = None) -> Calibration:
    """The newest calibration of ``sensor_id`` in ``folder`` made at or before ``before`` (default: any)."""
    found = []
    root = Path(folder)
    for path in sorted(root.glob(f"{sensor_id}_*.yaml")):
        m = _NAME.match(path.name)
        if m and m["sensor"] == sensor_id:
            when = datetime.strptime(m["stamp"], _STAMP).replace(tzinfo=UTC)
            if before is None or when <= before.astimezone(UTC):
                found.append((when, path))
    if not found:
        limit = "" if before is None else f" made at or before {before.isoformat()}"
        raise MetaoptError(f"no calibration of sensor {sensor_id!r}{limit} in {root}")
    return load_calibration(max(found)[1])


def apply_to(calibration: Calibration, recording: ImuRecording) -> dict[str, FloatArray]:
    """Calibrated triads of ``recording``: ``{"acc": (N, 3) m/s^2, "gyro": (N, 3) rad/s}`` for the sections held."""
    out: dict[str, FloatArray] = {}
    for section, key, raw, units in (
        (calibration.accelerometer, "acc", recording.acc, recording.acc_units),
        (calibration.gyroscope, "gyro", recording.gyro, recording.gyro_units),
    ):
        if section is None or raw is None:
            continue
        if units != section.input_units:
            raise MetaoptError(
                f"{recording.source}: {section.sensor} samples are in {units} but the calibration expects "
                f"{section.input_units}"
            )
        out[key] = section.apply(raw, out.get("acc"))  # a gyro with G subtracts G a: the acc comes first
    return out


__all__ = ["CalibrationResult", "apply_to", "calibrate", "find_calibration", "save_to_folder"]
