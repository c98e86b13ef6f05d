"""The IMU calibration file: what a fit found, in a form a user can read, keep and apply.

A calibration maps raw triad samples ``y`` (N, 3) to calibrated ones with the model of
the seed paper (Sinha and Maurya, Eq. 1-5; ``docs/IMU.md`` section 1)::

    calibrated = K (y - b)

``K`` (3, 3) in output units per input unit ((m/s^2)/count, (rad/s)/count, or 1 when the
recording is already in SI units), ``b`` (3,) in the recording's units. ``K`` and ``b`` are
what :func:`apply_calibration` uses; the named parameters, their units, the data the fit
came from, residuals before and after, the optimiser and the notes are there for the reader.

File layout (YAML, written by :func:`save_calibration`; JSON is accepted on load)::

    format: metaopt-imu-calibration
    version: 1
    accelerometer:            # and/or gyroscope:
      sensor: accelerometer
      model: tri9             # paper12 | tri9 (accelerometer); paper12 | gravity | gravity_bias (gyroscope)
      equation: calibrated = K (raw - b)
      input_units: counts
      output_units: m/s^2
      K: [[...], [...], [...]]
      b: [...]
      parameters: {b_x: {value: ..., unit: counts}, ...}
      parameterisation: K = T S, ...
      data: {source: ..., n_samples: ..., units: ..., gravity_m_s2: ...}
      residuals: {...}
      fit: {optimizer: ..., seed: ..., evaluations: ..., metaopt_version: ..., date: ...}
      invariants: {...}       # paper12 only: what the non-identifiable model does determine
      notes: [...]

:func:`load_calibration` checks every section and raises :class:`MetaoptError` naming the
file and the key that is missing or malformed.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from metaopt.errors import MetaoptError
from metaopt.plain import to_plain
from metaopt.result import write_atomic
from metaopt.space import FloatArray
from problems.imu.judge.verdict import NoVerdict, Verdict
from problems.imu.model.triad import NOMINAL_DESCRIPTION, apply_calibration, nominal_accelerometer, norm_rms

FORMAT_NAME = "metaopt-imu-calibration"
FORMAT_VERSION = 1
SENSORS = ("accelerometer", "gyroscope")
MODELS = {
    "accelerometer": ("paper12", "tri9", "ferraris"),
    "gyroscope": ("paper12", "gravity", "gravity_bias", "gravity_gsens", "ferraris"),
}
G_MODELS = ("gravity_gsens", "ferraris")  # gyro models with a g-sensitivity matrix (required by gravity_gsens)
OUTPUT_UNITS = {"accelerometer": "m/s^2", "gyroscope": "rad/s"}
INPUT_UNITS = {"accelerometer": ("counts", "m/s^2"), "gyroscope": ("counts", "rad/s")}
EQUATION = "calibrated = K (raw - b)"
G_EQUATION = (
    "calibrated = K (raw - b - G a), a the specific force (m/s^2) calibrated by the accelerometer section of this file"
)
MAX_CONDITION = 1e6  # a real K is near a scaled rotation (condition number about 1)
PARAMETERISATION = {
    "paper12": "K = S M, S = diag(s_x, s_y, s_z), M = [[1, a_yz, a_zy], [a_xz, 1, a_zx], [a_xy, a_yx, 1]] "
    "(Sinha and Maurya, Eq. 1-5)",
    "tri9": "K = T S, S = diag(s_x, s_y, s_z), T = [[1, -alpha_yz, alpha_zy], [0, 1, -alpha_zx], [0, 0, 1]] "
    "(Tedaldi et al. ICRA 2014: the body frame is the accelerometer frame)",
    "gravity": "K = S M as paper12, in the calibrated accelerometer frame; b = mean raw gyro over the initial "
    "still period (Tedaldi et al. ICRA 2014)",
    "gravity_bias": "K = S M as paper12, in the calibrated accelerometer frame; b fitted (Tedaldi et al. ICRA 2014)",
    "ferraris": "K = R^-1 K_s^-1 (imucal's FerrarisCalibrationInfo: K_s = diag(k_x, k_y, k_z), R with unit rows, "
    "off-diagonal r_ij, R_ii = sqrt(1 - sum_j r_ij^2)); the gyroscope's bias is b + G a (Ferraris et al. 1995, "
    "docs/IMU.md section 15)",
    "gravity_gsens": "K = S M as paper12, in the calibrated accelerometer frame; bias b + G a, G (3x3, G_ij: gyro "
    "axis i per m/s^2 of specific force along j) fitted; b = b0 - G a0, b0 the mean raw gyro and a0 the mean "
    "calibrated specific force over the initial still period (docs/IMU.md section 14)",
}
_HEADER = (
    "# metaopt IMU calibration. Apply: calibrated = K (raw - b), per sensor;\n"
    "#   python -m problems.imu.apply <this file> <recording> --out calibrated.csv\n"
    "# K in output units per input unit, b in the recording's units (see input_units / output_units).\n"
)


def parameter_units(names: tuple[str, ...] | list[str], sensor: str, input_units: str) -> dict[str, str]:
    """Unit of each named parameter: biases in ``input_units``, scales output per input, misalignments 1."""
    out_u = OUTPUT_UNITS[sensor]
    scale_u = "1" if input_units == out_u else f"({out_u})/{input_units.rstrip('s')}"
    g_u = f"{input_units}/(m/s^2)"
    return {
        n: input_units if n.startswith("b_") else scale_u if n.startswith("s_") else g_u if n.startswith("G_") else "1"
        for n in names
    }


@dataclass(frozen=True, eq=False)
class SensorCalibration:
    """The calibration of one triad.

    Attributes
    ----------
    sensor : str
        ``"accelerometer"`` or ``"gyroscope"``.
    model : str
        ``"paper12"`` or ``"tri9"`` (accelerometer); ``"paper12"`` (the paper's Earth-rate
        fitness), ``"gravity"`` or ``"gravity_bias"`` (gyroscope).
    K : (3, 3) array
        Output units per input unit.
    b : (3,) array
        Bias in the recording's units (``input_units``).
    input_units : str
        ``"counts"`` or the SI unit the recording was in.
    parameters : dict
        ``{name: {"value": float, "unit": str}}`` in the model's own parameterisation.
    data, residuals, fit : dict
        Where the fit came from, how well it fits (before and after), how it was found.
    invariants : dict or None
        For the 12-parameter norm model: the quantities the data do determine.
    verdict : Verdict, NoVerdict or None
        How good the fit is: the residual against the noise floor predicted for the
        recording, the no-fit baseline, one word and the next step (:mod:`problems.imu.judge.verdict`).
    noise : dict or None
        The stochastic error model of the triad from the initial still period (Allan
        deviation figures, :mod:`problems.imu.model.noise`), or why it could not be made.
    notes : tuple of str
        Warnings a user must read (identifiability, degeneracy, frames).
    optimizer_alone : dict or None
        When the solution was polished: what the optimiser alone reached (``optimizer``,
        ``polish``, ``headline``, ``verdict``, ``residual``, ``ratio``, ``best_f``, ``evaluations``),
        written inside the ``verdict`` section.
    G : (3, 3) array or None
        The g-sensitivity matrix of the gyro model ``gravity_gsens`` (input units per m/s^2),
        required by it and by no other model.
    """

    sensor: str
    model: str
    K: FloatArray
    b: FloatArray
    input_units: str
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)
    residuals: dict[str, Any] = field(default_factory=dict)
    fit: dict[str, Any] = field(default_factory=dict)
    invariants: dict[str, Any] | None = None
    notes: tuple[str, ...] = ()
    noise: dict[str, Any] | None = None
    verdict: Verdict | NoVerdict | None = None
    optimizer_alone: dict[str, Any] | None = None
    G: FloatArray | None = None

    def __post_init__(self) -> None:
        where = f"{self.sensor} calibration"
        if self.sensor not in SENSORS:
            raise MetaoptError(f"sensor {self.sensor!r} is not one of {', '.join(SENSORS)}")
        if self.model not in MODELS[self.sensor]:
            raise MetaoptError(f"{where}: model {self.model!r} is not one of {', '.join(MODELS[self.sensor])}")
        if self.input_units not in INPUT_UNITS[self.sensor]:
            raise MetaoptError(
                f"{where}: input_units {self.input_units!r} is not one of {', '.join(INPUT_UNITS[self.sensor])}"
            )
        K = _finite_array(self.K, (3, 3), f"{where}: K")
        b = _finite_array(self.b, (3,), f"{where}: b")
        cond = float(np.linalg.cond(K))
        if not cond < MAX_CONDITION:  # also catches K = 0 (cond = inf)
            raise MetaoptError(
                f"{where}: K is singular (condition number {cond:.3g}): it would collapse the triad onto fewer "
                "than 3 axes; this calibration cannot be applied, refit it"
            )
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "b", b)
        if (self.G is None and self.model == "gravity_gsens") or (
            self.G is not None and (self.sensor != "gyroscope" or self.model not in G_MODELS)
        ):
            raise MetaoptError(
                f"{where}: a G matrix belongs to model gravity_gsens (which requires it) or ferraris (gyroscope)"
            )
        if self.G is not None:
            object.__setattr__(self, "G", _finite_array(self.G, (3, 3), f"{where}: G"))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))

    @property
    def output_units(self) -> str:
        return OUTPUT_UNITS[self.sensor]

    def apply(self, raw: FloatArray, specific_force: FloatArray | None = None) -> FloatArray:
        """Calibrated samples ``K (y - b)`` (N, 3) in ``output_units`` from raw ``y`` (N, 3) in ``input_units``.

        With a g-sensitivity matrix: ``K (y - b - G a)``, ``specific_force`` the calibrated ``a`` (N, 3), m/s^2.
        """
        if self.G is None:
            return apply_calibration(self.K, self.b, raw)
        if specific_force is None:
            raise MetaoptError(
                f"the {self.sensor} model {self.model} subtracts G a: it needs the calibrated accelerometer samples"
            )
        y = np.asarray(raw, dtype=float) - np.asarray(specific_force, dtype=float) @ self.G.T
        return apply_calibration(self.K, self.b, y)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python mapping in the file's key order."""
        d: dict[str, Any] = {"sensor": self.sensor, "model": self.model}
        if self.verdict is not None:  # what a reader must see first
            d["verdict"] = self.verdict.to_dict()
        if self.optimizer_alone is not None:
            d.setdefault("verdict", {})["optimizer_alone"] = to_plain(self.optimizer_alone)
        d |= {
            "equation": EQUATION if self.G is None else G_EQUATION,
            "input_units": self.input_units,
            "output_units": self.output_units,
            "K": self.K.tolist(),
            "b": self.b.tolist(),
            **({} if self.G is None else {"G": self.G.tolist()}),
            "parameters": {k: _FlowDict(to_plain(v)) for k, v in self.parameters.items()},
            "parameterisation": PARAMETERISATION[self.model],
            "data": to_plain(self.data),
            "residuals": to_plain(self.residuals),
            "fit": to_plain(self.fit),
        }
        if self.invariants is not None:
            d["invariants"] = to_plain(self.invariants)
        if self.noise is not None:
            d["noise"] = to_plain(self.noise)
        if self.notes:
            d["notes"] = list(self.notes)
        return d

    @classmethod
    def from_dict(cls, d: Any, where: str, section: str | None = None) -> SensorCalibration:
        """Validate one sensor section ``d`` (``where`` names the file and section in errors).

        ``section``: the key the section was found under; its ``sensor`` must match it.
        """
        if not isinstance(d, Mapping):
            raise MetaoptError(f"{where}: must be a mapping with keys sensor, model, input_units, K, b")
        missing = [k for k in ("sensor", "model", "input_units", "K", "b") if k not in d]
        if missing:
            raise MetaoptError(f"{where}: missing key(s) {', '.join(missing)}; re-save the calibration")
        if section is not None and d["sensor"] != section:
            raise MetaoptError(f"{where}: the {section} section holds a {d['sensor']} calibration")
        for key in ("parameters", "data", "residuals", "fit"):
            if not isinstance(d.get(key, {}), Mapping):
                raise MetaoptError(f"{where}: {key} must be a mapping")
        for key in ("invariants", "noise", "verdict"):
            if d.get(key) is not None and not isinstance(d[key], Mapping):
                raise MetaoptError(f"{where}: {key} must be a mapping")
        notes = d.get("notes") or []
        if not isinstance(notes, list):
            raise MetaoptError(f"{where}: notes must be a list of strings")
        try:
            return cls(
                sensor=str(d["sensor"]),
                model=str(d["model"]),
                K=d["K"],
                b=d["b"],
                G=d.get("G"),
                input_units=str(d["input_units"]),
                parameters=dict(d.get("parameters", {})),
                data=dict(d.get("data", {})),
                residuals=dict(d.get("residuals", {})),
                fit=dict(d.get("fit", {})),
                invariants=None if d.get("invariants") is None else dict(d["invariants"]),
                notes=tuple(notes),
                noise=None if d.get("noise") is None else dict(d["noise"]),
                verdict=None if d.get("verdict") is None else Verdict.from_dict(d["verdict"]),
                optimizer_alone=None if d.get("verdict") is None else d["verdict"].get("optimizer_alone"),
            )
        except MetaoptError as exc:
            raise MetaoptError(f"{where}: {exc}") from None


@dataclass(frozen=True, eq=False)
class Calibration:
    """A calibration file: one or both sensors."""

    accelerometer: SensorCalibration | None = None
    gyroscope: SensorCalibration | None = None

    def __post_init__(self) -> None:
        if self.accelerometer is None and self.gyroscope is None:
            raise MetaoptError("a calibration needs an accelerometer or a gyroscope section")
        for name in SENSORS:
            sec = getattr(self, name)
            if sec is not None and sec.sensor != name:
                raise MetaoptError(f"the {name} section holds a {sec.sensor} calibration")

    @property
    def sensors(self) -> tuple[SensorCalibration, ...]:
        return tuple(s for s in (self.accelerometer, self.gyroscope) if s is not None)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"format": FORMAT_NAME, "version": FORMAT_VERSION}
        for s in self.sensors:
            d[s.sensor] = s.to_dict()
        return d


class _FlowDict(dict[str, Any]):
    """A mapping written on one line (a parameter's value and unit)."""


class _Dumper(yaml.SafeDumper):
    """Block style, except lists of numbers (K's rows, b) and :class:`_FlowDict` entries, kept on one line."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flow = all(isinstance(v, int | float) and not isinstance(v, bool) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_flow_dict(dumper: yaml.SafeDumper, data: _FlowDict) -> yaml.Node:
    return dumper.represent_mapping("tag:yaml.org,2002:map", data, flow_style=True)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(_FlowDict, _represent_flow_dict)


def save_calibration(calibration: Calibration, path: str | PathLike[str]) -> Path:
    """Write ``calibration`` as YAML to ``path`` atomically (floats at full precision); return the path."""
    p = Path(path)
    text = yaml.dump(calibration.to_dict(), Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=110)
    write_atomic(p, _HEADER + text)
    return p


def load_calibration(path: str | PathLike[str]) -> Calibration:
    """Read and validate a calibration file (YAML, or JSON by the ``.json`` suffix)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MetaoptError(f"{p}: calibration file not found; check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MetaoptError(f"{p}: cannot read the calibration file ({exc})") from None
    try:
        doc = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    except (ValueError, yaml.YAMLError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MetaoptError(f"{p}: not valid {'JSON' if p.suffix.lower() == '.json' else 'YAML'} ({first})") from None
    if not isinstance(doc, Mapping):
        raise MetaoptError(f"{p}: a calibration file is a mapping with an accelerometer and/or gyroscope section")
    if doc.get("format", FORMAT_NAME) != FORMAT_NAME:
        raise MetaoptError(f"{p}: format is {doc.get('format')!r}, expected {FORMAT_NAME!r}")
    if doc.get("version", FORMAT_VERSION) != FORMAT_VERSION:
        raise MetaoptError(f"{p}: calibration file version {doc.get('version')!r}; this metaopt reads version 1")
    present = [s for s in SENSORS if doc.get(s) is not None]
    if not present:
        raise MetaoptError(f"{p}: no accelerometer or gyroscope section; is this a calibration file?")
    sections = {s: SensorCalibration.from_dict(doc[s], f"{p}: {s}", s) for s in present}
    try:
        return Calibration(**sections)
    except MetaoptError as exc:
        raise MetaoptError(f"{p}: {exc}") from None


# -- helpers ---------------------------------------------------------------------------------
def _finite_array(value: Any, shape: tuple[int, ...], what: str) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise MetaoptError(f"{what} must be numbers of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise MetaoptError(f"{what} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise MetaoptError(f"{what} has non-finite entries")
    return arr


__all__ = [
    "FORMAT_NAME",
    "MODELS",
    "NOMINAL_DESCRIPTION",
    "OUTPUT_UNITS",
    "SENSORS",
    "Calibration",
    "SensorCalibration",
    "apply_calibration",
    "load_calibration",
    "nominal_accelerometer",
    "norm_rms",
    "parameter_units",
    "save_calibration",
]
