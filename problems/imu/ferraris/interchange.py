"""Calibrations both ways between the project and imucal (``FerrarisCalibrationInfo`` JSON, format 2.0).

imucal applies ``a = R_a^-1 K_a^-1 (y_a - b_a)`` and ``w = R_g^-1 K_g^-1 (y_g - b_g - K_ga a)``,
with its output units ``m/s^2`` and ``deg/s``; the project applies ``K (y - b)`` (and
``- G a``), output ``m/s^2`` and ``rad/s``. Any ``K`` of the project is imucal's form: ``M =
K^-1`` row by row, ``K_s`` the rows' norms and ``R`` the rows made unit (imucal's Eq. 23 and
12). Units: a recording in SI is ``from_*_unit`` ``m/s^2`` / ``deg/s`` for imucal (its gyro
data in deg/s, the project's in rad/s: ``b`` and ``K_ga`` are scaled by 180/pi), one in counts
is ``a.u.``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.result import write_atomic
from metaopt.space import FloatArray
from problems.imu.output.calibration import Calibration, SensorCalibration, load_calibration

IMUCAL_FORMAT_VERSION = "2.0"
DEG = 180.0 / np.pi
_FROM_UNITS = {"accelerometer": {"m/s^2": "m/s^2", "counts": "a.u."}, "gyroscope": {"rad/s": "deg/s", "counts": "a.u."}}
_KEYS = ("K_a", "R_a", "b_a", "K_g", "R_g", "K_ga", "b_g")


def _split(K: FloatArray) -> tuple[FloatArray, FloatArray]:
    """imucal's ``(K_s, R)`` of the project's ``K``: ``K_s R = K^-1``, ``K_s`` diagonal, ``R`` with unit rows."""
    M = np.linalg.inv(np.asarray(K, dtype=float))
    k = np.linalg.norm(M, axis=1)
    return np.diag(k), M / k[:, None]


def imucal_dict(cal: Calibration, comment: str | None = None) -> dict[str, Any]:
    """imucal's ``FerrarisCalibrationInfo`` of a calibration with both sections, as its JSON mapping."""
    acc, gyr = cal.accelerometer, cal.gyroscope
    if acc is None or gyr is None:
        raise MetaoptError("imucal's FerrarisCalibrationInfo needs both an accelerometer and a gyroscope section")
    K_a, R_a = _split(acc.K)
    # imucal's gyro output is deg/s: w_deg = DEG K (y - b - G a); for rad/s input y_deg = DEG y
    si = gyr.input_units == "rad/s"
    K_g, R_g = _split(gyr.K if si else DEG * gyr.K)
    c = DEG if si else 1.0
    G = np.zeros((3, 3)) if gyr.G is None else gyr.G
    return {
        "acc_unit": "m/s^2",
        "gyr_unit": "deg/s",
        "from_acc_unit": _FROM_UNITS["accelerometer"][acc.input_units],
        "from_gyr_unit": _FROM_UNITS["gyroscope"][gyr.input_units],
        "comment": comment,
        "K_a": K_a.tolist(),
        "R_a": R_a.tolist(),
        "b_a": acc.b.tolist(),
        "K_g": K_g.tolist(),
        "R_g": R_g.tolist(),
        "K_ga": (c * G).tolist(),
        "b_g": (c * gyr.b).tolist(),
        "cal_type": "Ferraris",
        "_format_version": IMUCAL_FORMAT_VERSION,
    }


def save_imucal_json(cal: Calibration, path: str | Path, comment: str | None = None) -> Path:
    """Write imucal's JSON (``imucal.CalibrationInfo.from_json_file`` reads it) atomically; return the path."""
    p = Path(path)
    write_atomic(p, json.dumps(imucal_dict(cal, comment), indent=4) + "\n")
    return p


def calibration_from_imucal(doc: Mapping[str, Any], where: str = "imucal calibration") -> Calibration:
    """The project's :class:`Calibration` of imucal's JSON mapping (a Ferraris or Turntable calibration)."""
    kind = doc.get("cal_type")
    if kind not in ("Ferraris", "Turntable"):
        raise MetaoptError(f"{where}: imucal cal_type {kind!r}; only Ferraris and Turntable calibrations are read")
    missing = [k for k in _KEYS if doc.get(k) is None]
    if missing:
        raise MetaoptError(f"{where}: imucal calibration without {', '.join(missing)}; re-export it from imucal")
    if doc.get("acc_unit", "m/s^2") != "m/s^2" or doc.get("gyr_unit", "deg/s") not in ("deg/s", "rad/s"):
        raise MetaoptError(
            f"{where}: output units {doc.get('acc_unit')!r} and {doc.get('gyr_unit')!r}; the project reads m/s^2 and "
            "deg/s or rad/s"
        )
    acc_in = {"m/s^2": "m/s^2", "a.u.": "counts"}.get(str(doc.get("from_acc_unit")))
    gyr_in = {"deg/s": "rad/s", "rad/s": "rad/s", "a.u.": "counts"}.get(str(doc.get("from_gyr_unit")))
    if acc_in is None or gyr_in is None:
        raise MetaoptError(
            f"{where}: input units {doc.get('from_acc_unit')!r} and {doc.get('from_gyr_unit')!r}; the project reads "
            "m/s^2 or a.u. (accelerometer) and deg/s, rad/s or a.u. (gyroscope)"
        )
    try:
        m = {k: np.asarray(doc[k], dtype=float) for k in _KEYS}
    except (TypeError, ValueError):
        raise MetaoptError(f"{where}: the calibration matrices must be numbers") from None
    for k in _KEYS:
        shape = (3,) if k.startswith("b_") else (3, 3)
        if m[k].shape != shape:
            raise MetaoptError(f"{where}: {k} must have shape {shape}, got {m[k].shape}")
    K_acc = np.linalg.inv(m["R_a"]) @ np.linalg.inv(m["K_a"])
    K_gyr = np.linalg.inv(m["R_g"]) @ np.linalg.inv(m["K_g"])  # in gyr_unit per from_gyr_unit
    out_scale = 1.0 / DEG if doc.get("gyr_unit", "deg/s") == "deg/s" else 1.0  # to rad/s
    in_scale = DEG if doc.get("from_gyr_unit") == "deg/s" else 1.0  # rad/s input to imucal's deg/s input
    notes = (f"read from imucal's {kind} calibration ({where}); comment: {doc.get('comment')}",)
    data = {"source": where, "imucal_cal_type": kind, "imucal_format_version": doc.get("_format_version")}
    acc = SensorCalibration("accelerometer", "ferraris", K_acc, m["b_a"], acc_in, data=data, notes=notes)
    gyr = SensorCalibration(
        "gyroscope",
        "ferraris",
        out_scale * in_scale * K_gyr,
        m["b_g"] / in_scale,
        gyr_in,
        data=data,
        notes=notes,
        G=m["K_ga"] / in_scale,
    )
    return Calibration(accelerometer=acc, gyroscope=gyr)


def read_calibration(path: str | Path) -> Calibration:
    """A calibration file of the project (:func:`~problems.imu.output.calibration.load_calibration`) or imucal's
    JSON (a ``cal_type`` key), as ``python -m problems.imu.apply`` reads its first argument."""
    p = Path(path)
    if p.suffix.lower() == ".json":
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError, UnicodeDecodeError):
            doc = None  # load_calibration says what is wrong with the file
        if isinstance(doc, Mapping) and "cal_type" in doc:
            return calibration_from_imucal(doc, str(p))
    return load_calibration(p)


__all__ = ["calibration_from_imucal", "imucal_dict", "read_calibration", "save_imucal_json"]
