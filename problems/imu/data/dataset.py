"""The data pipeline shared by the IMU problems: recording, local gravity, static intervals.

:class:`DataOptions` names every option of that pipeline once (file, format, gravity,
static-interval detection); the problems take them as keyword arguments through
:func:`with_data_options`, so the command line sees them as ``problem.<option>=`` and the
generated configs list them, without each problem repeating them. :func:`load_dataset`
turns options into a :class:`Dataset`.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.text import shown
from problems.imu.constants import STANDARD_GRAVITY
from problems.imu.data.plausibility import check_gravity, check_static_poses, normal_gravity
from problems.imu.data.recording import ImuRecording, load_recording
from problems.imu.data.static import StaticIntervals, detect_static, detect_static_sweep
from problems.imu.data.synthetic import ImuTruth, make_synthetic
from problems.imu.fit.moments import calibrate_accelerometer

SWEEP_KS = tuple(range(2, 11))  # static_k="sweep": the thresholds of Tedaldi et al.


@dataclass(frozen=True)
class DataOptions:
    """Where the samples come from and how static intervals are found.

    Attributes
    ----------
    data : str
        ``"synthetic"`` (a generated recording with known truth, seed ``data_seed``) or the
        path of a recording.
    data_seed : int
        Seed of the synthetic recording.
    gyro_data : str or None
        A separate gyroscope file with the same timestamps.
    format : str
        File format (``auto``, ``txt``, ``csv``, ``xsens``, ``xlsx``).
    gravity : float or None
        Local gravity in m/s^2; None: the synthetic truth's value, else the standard 9.80665.
    t_init : float
        Initial still period in s (static detection, gyro bias; the synthetic still period).
    static_k : float or str
        Static threshold factor k, or ``"sweep"`` (the best of 2..10, see :func:`load_dataset`).
    window, min_length, min_intervals : int
        Variance window in samples, shortest interval in samples, fewest intervals accepted.
    acc_units, gyro_units : str or None
        Units of the file's samples: ``counts``, ``m/s^2``, ``g`` or ``mg`` (g and mg are units
        of standard gravity, 9.80665 m/s^2); ``counts``, ``rad/s`` or ``deg/s``. None: from
        the header, else inferred.
    columns : dict or None
        Column mapping ``{t: ..., ax: ..., ay: ..., az: ..., gx: ..., gy: ..., gz: ...}`` by
        header name or 0-based position; unmapped keys are guessed from the header.
    rate : float or None
        Sampling rate in Hz, for Xsens exports timed by PacketCounter alone.
    check_saturation : bool
        Refuse axes that look clipped at the ends of their range.
    latitude, height : float or None, float
        Where the recording was made (degrees, metres above the WGS84 ellipsoid): with
        ``gravity`` None, local gravity is the normal gravity there.
    check_gravity : bool
        Refuse a gravity outside 9.76-9.84 m/s^2 (not a value found on Earth).
    gravity_sd : float or None
        Standard deviation of a given ``gravity`` (m/s^2); None: the given value is taken as exact.
        Scales are proportional to 1/g, so it enters their sd (:func:`gravity_uncertainty`).
    """

    data: str = "synthetic"
    data_seed: int = 0
    gyro_data: str | None = None
    format: str = "auto"
    gravity: float | None = None
    t_init: float = 50.0
    static_k: float | str = 6.0
    window: int = 101
    min_length: int = 100
    min_intervals: int = 12
    acc_units: str | None = None
    gyro_units: str | None = None
    columns: dict[str, str | int] | None = None
    rate: float | None = None
    check_saturation: bool = True
    latitude: float | None = None
    height: float = 0.0
    check_gravity: bool = True
    gravity_sd: float | None = None

    def __post_init__(self) -> None:
        t_init = self.t_init
        if isinstance(t_init, bool) or not isinstance(t_init, int | float) or not (0 < float(t_init) < float("inf")):
            raise MetaoptError(
                f"t_init={t_init!r} must be the length in seconds (> 0) of the recording's initial still period"
            )

    @classmethod
    def from_kwargs(cls, kwargs: dict[str, Any], problem: str) -> DataOptions:
        """Options from a problem's keyword arguments; an unknown name is one clear error with the closest match."""
        names = [f.name for f in dataclasses.fields(cls)]
        for key in kwargs:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1)
                hint = f" Did you mean {close[0]}?" if close else ""
                raise MetaoptError(
                    f"problem {problem!r} has no parameter {key!r}.{hint} Data options: {', '.join(names)}"
                )
        return cls(**kwargs)


@dataclass(frozen=True, eq=False)
class Dataset:
    """A loaded recording with its local gravity and static intervals."""

    recording: ImuRecording
    truth: ImuTruth | None  # known truth of a synthetic recording
    gravity: float  # local gravity used by the fit, m/s^2
    static: StaticIntervals | None
    static_error: str | None  # why detection failed, when it did
    options: DataOptions
    gravity_sd: float = 0.0  # standard deviation of ``gravity``, m/s^2 (gravity_uncertainty)
    gravity_source: str = ""  # how ``gravity`` was found, and why its sd is what it is


_Init = TypeVar("_Init", bound=Callable[..., None])


def with_data_options(init: _Init) -> _Init:
    """Give ``__init__(self, *, own..., **data)`` the signature ``(self, *, <DataOptions fields>, own...)``.

    Signature-driven tools (the command line's generated configs and parameter checks)
    then see every data option by name and default, defined only in :class:`DataOptions`.
    """
    sig = inspect.signature(init)
    own = [p for p in sig.parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    data = [
        inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default, annotation=f.type)
        for f in dataclasses.fields(DataOptions)
    ]
    init.__signature__ = sig.replace(parameters=[own[0], *data, *own[1:]])  # type: ignore[attr-defined]
    return init


def resolve_gravity(options: DataOptions, truth: ImuTruth | None) -> float:
    """The local gravity to fit against: the given value, else normal gravity at the given latitude and
    height, else the synthetic truth's, else standard gravity; checked to be a value found on Earth."""
    gravity = options.gravity
    if gravity is not None and options.latitude is not None:
        raise MetaoptError("give gravity or latitude (and height), not both: latitude only computes gravity")
    if gravity is None:
        if options.latitude is not None:
            return normal_gravity(_number(options.latitude, "latitude"), _number(options.height, "height"))
        return float(truth.gravity) if truth is not None else STANDARD_GRAVITY
    g = _number(gravity, "gravity")
    if not (np.isfinite(g) and g > 0):
        raise MetaoptError(f"gravity must be a positive number of m/s^2, got {shown(gravity)}")
    return check_gravity(g) if options.check_gravity else g


# sd of the gravity found by each route, m/s^2 (docs/IMU.md section 9)
STANDARD_GRAVITY_SD = 0.018  # RMS of sea-level normal gravity over the Earth's surface about 9.80665 (9.78-9.83)
WGS84_SD = 5e-4  # the normal-gravity formula ignores local anomalies: tens of mGal, 5e-4 m/s^2 taken as one sd


def gravity_uncertainty(options: DataOptions, truth: ImuTruth | None) -> tuple[float, str]:
    """The standard deviation (m/s^2) of the gravity :func:`resolve_gravity` finds, and how it was found."""
    if options.gravity is not None:
        sd = options.gravity_sd
        if sd is None:
            return 0.0, "given (gravity=); no gravity_sd given: taken as exact"
        value = _number(sd, "gravity_sd")
        if not (np.isfinite(value) and value >= 0):
            raise MetaoptError(f"gravity_sd must be a non-negative number of m/s^2, got {shown(sd)}")
        return value, f"given (gravity=, gravity_sd={value:g})"
    if options.gravity_sd is not None:
        raise MetaoptError("gravity_sd is the standard deviation of a given gravity: give gravity= with it")
    if options.latitude is not None:
        return WGS84_SD, f"WGS84 normal gravity at latitude {options.latitude} deg, height {options.height} m " + (
            f"(local anomalies ignored: sd {WGS84_SD:g} m/s^2)"
        )
    if truth is not None:
        return 0.0, "the synthetic truth's (exact)"
    return STANDARD_GRAVITY_SD, (
        f"standard gravity {STANDARD_GRAVITY} m/s^2, no local value given (sd {STANDARD_GRAVITY_SD:g} m/s^2: the "
        "spread of gravity over the Earth's surface); give gravity= or latitude= for better scales"
    )


def _number(value: object, name: str) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise MetaoptError(f"{name} must be a number, got {shown(value)}") from None


def load_dataset(options: DataOptions, *, require_static: bool) -> Dataset:
    """Load ``options.data`` ("synthetic" or a file path), resolve gravity, detect static intervals.

    Synthetic data are generated with an initial still period of ``t_init`` seconds. The
    local gravity is also what the loader's SI plausibility check compares with.

    ``static_k="sweep"`` tries k = 2..10 (:func:`problems.imu.data.static.detect_static_sweep`),
    fits the tri9 accelerometer model on each set of static samples and keeps the k with
    the smallest mean squared cost (a mean over samples, so sets of different sizes compare),
    as Tedaldi et al. and IMU-TK do (docs/IMU.md section 4). Without ``require_static`` a
    failed detection is kept in ``static_error`` instead of raised.
    """
    o = options
    truth = None
    if o.data == "synthetic":
        for key in ("gyro_data", "columns", "acc_units", "gyro_units", "rate"):
            if getattr(o, key) is not None:  # a file option without a file: it would be silently ignored
                raise MetaoptError(
                    f"{key}={shown(getattr(o, key))} is for a recording file, but data='synthetic': give data=<file>"
                )
        # the synthetic initial still period lasts t_init, the period the detector assumes
        rec, truth = make_synthetic(seed=int(o.data_seed), t_init=float(o.t_init))
        g = resolve_gravity(o, truth)
    else:
        g = resolve_gravity(o, None)
        rec = load_recording(
            str(o.data),
            o.gyro_data,
            format=o.format,
            gravity=g,
            columns=None if o.columns is None else dict(o.columns),
            acc_units=o.acc_units,
            gyro_units=o.gyro_units,
            rate=o.rate,
            check_saturation=bool(o.check_saturation),
        )
    static, err = None, None
    detect: dict[str, Any] = {
        "t_init": o.t_init,
        "window": o.window,
        "min_length": o.min_length,
        "min_intervals": o.min_intervals,
    }
    try:
        if isinstance(o.static_k, str):
            if o.static_k != "sweep":
                raise MetaoptError(f"static_k={o.static_k!r} must be a number (Tedaldi et al. use 2..10) or 'sweep'")
            acc = np.asarray(rec.acc, dtype=float)
            found = detect_static_sweep(rec.t, acc, ks=SWEEP_KS, **detect)
            costs = [calibrate_accelerometer(acc[f.mask(acc.shape[0])], g)[1] for f in found]
            static = found[int(np.argmin(costs))]
        else:
            static = detect_static(rec.t, rec.acc, k=float(o.static_k), **detect)
    except MetaoptError as exc:  # named by its data source: which of several files has no static poses
        message = f"{rec.source}: {exc}" if not str(exc).startswith(str(rec.source)) else str(exc)
        if require_static:
            raise MetaoptError(message) from None
        err = message
    if static is not None:  # the wrong file in the wrong place is refused before any fit
        check_static_poses(rec.acc, static, "accelerometer", str(o.data))
        if rec.gyro is not None:
            check_static_poses(rec.gyro, static, "gyroscope", str(o.gyro_data or o.data))
    g_sd, g_source = gravity_uncertainty(o, truth)
    return Dataset(rec, truth, g, static, err, o, gravity_sd=g_sd, gravity_source=g_source)


__all__ = [
    "STANDARD_GRAVITY_SD",
    "SWEEP_KS",
    "WGS84_SD",
    "DataOptions",
    "Dataset",
    "gravity_uncertainty",
    "load_dataset",
    "resolve_gravity",
    "with_data_options",
]
