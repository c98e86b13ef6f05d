"""IMU recordings: the :class:`ImuRecording` container, its loader and its validation.

A recording is a time vector and one or two 3-axis triads (accelerometer, optional
gyroscope) sampled at the same instants, in raw counts or SI units. The calibration
model of the seed paper (Sinha and Maurya, Eq. 1-5; ``docs/IMU.md`` section 1) is
``a = K (y - b)`` applied to the raw triad ``y``; this module only reads and checks ``y``.

:func:`load_recording` reads the formats of :mod:`problems.imu.data.formats` and refuses, with a
message naming the file, the problem and the fix: missing files or columns, non-numeric
values, NaN rows, non-increasing or mismatched timestamps, too few samples, constant or
saturated axes, and values whose magnitude does not fit the stated units. Units not
stated are inferred: raw counts are integer-valued or in the hundreds and more; SI
accelerometer data have a median norm near gravity. Loading never writes anything.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray
from problems.imu.constants import STANDARD_GRAVITY
from problems.imu.data.formats import Columns, read_columns
from problems.imu.data.static import check_outliers

ACC_UNITS = ("counts", "m/s^2")  # stored units; "g" and "mg" are accepted on input and converted
GYRO_UNITS = ("counts", "rad/s")  # stored units; "deg/s" is accepted on input and converted
MIN_SAMPLES = 200  # the static detector needs a 101-sample window and 100-sample intervals
MAX_GYRO_RAD_S = 35.0  # about 2000 deg/s, the largest common MEMS gyro range
_COUNTS_MIN_NORM = 100.0  # a median triad norm above this is raw counts, never SI
_SATURATION_MIN_SAMPLES = 10
_SATURATION_FRACTION = 1e-3


@dataclass(frozen=True, eq=False)
class ImuRecording:
    """Samples of one IMU: time, accelerometer and (optionally) gyroscope triads.

    Attributes
    ----------
    t : (N,) float array
        Sample times in seconds, strictly increasing.
    acc : (N, 3) float array
        Accelerometer triad, raw counts or m/s^2 (``acc_units``).
    gyro : (N, 3) float array or None
        Gyroscope triad at the same instants, raw counts or rad/s (``gyro_units``).
    acc_units, gyro_units : str
        ``"counts"`` or ``"m/s^2"``; ``"counts"`` or ``"rad/s"`` (None without a gyroscope).
    source : str
        Where the samples came from: file path(s), ``"arrays"`` or ``"synthetic(seed=...)"``.

    Build one with :func:`load_recording`, :meth:`from_arrays` (validated) or, for data known
    to be well formed, the constructor (which only checks shapes and unit names).
    """

    t: FloatArray
    acc: FloatArray
    gyro: FloatArray | None
    acc_units: str
    gyro_units: str | None
    source: str

    def __post_init__(self) -> None:
        t, acc = np.asarray(self.t, dtype=float), np.asarray(self.acc, dtype=float)
        if t.ndim != 1 or acc.shape != (t.size, 3):
            raise MetaoptError(f"{self.source}: t must be (N,) and acc (N, 3); got {t.shape} and {acc.shape}")
        if self.acc_units not in ACC_UNITS:
            raise MetaoptError(f"{self.source}: acc_units={self.acc_units!r}; use one of {list(ACC_UNITS)}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "acc", acc)
        if self.gyro is None:
            if self.gyro_units is not None:
                raise MetaoptError(f"{self.source}: gyro_units={self.gyro_units!r} given without gyro samples")
            return
        gyro = np.asarray(self.gyro, dtype=float)
        if gyro.shape != acc.shape:
            raise MetaoptError(f"{self.source}: gyro has shape {gyro.shape}, acc {acc.shape}; they must match")
        if self.gyro_units not in GYRO_UNITS:
            raise MetaoptError(f"{self.source}: gyro_units={self.gyro_units!r}; use one of {list(GYRO_UNITS)}")
        object.__setattr__(self, "gyro", gyro)

    # -- derived quantities ------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        return int(self.t.size)

    def __len__(self) -> int:
        return self.n_samples

    @property
    def has_gyro(self) -> bool:
        return self.gyro is not None

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0]) if self.n_samples else 0.0

    @property
    def dt(self) -> float:
        """Median sample interval, s (the timestamps themselves are used for integration)."""
        return float(np.median(np.diff(self.t))) if self.n_samples > 1 else float("nan")

    @property
    def rate(self) -> float:
        """Median sampling rate, Hz."""
        return 1.0 / self.dt

    def slice(self, start: int | None = None, stop: int | None = None) -> ImuRecording:
        """The samples ``start:stop`` (sample indices, Python slice rules) as a new recording."""
        sl = slice(start, stop)
        return ImuRecording(
            t=self.t[sl],
            acc=self.acc[sl],
            gyro=None if self.gyro is None else self.gyro[sl],
            acc_units=self.acc_units,
            gyro_units=self.gyro_units,
            source=f"{self.source}[{'' if start is None else start}:{'' if stop is None else stop}]",
        )

    def between(self, t0: float, t1: float) -> ImuRecording:
        """The samples with ``t0 <= t < t1`` (seconds, same clock as :attr:`t`)."""
        i0, i1 = np.searchsorted(self.t, [t0, t1], side="left")
        return self.slice(int(i0), int(i1))

    def __repr__(self) -> str:
        gyro = f", gyro [{self.gyro_units}]" if self.has_gyro else ""
        return (
            f"ImuRecording({self.n_samples} samples, {self.duration:.1f} s at {self.rate:.1f} Hz, "
            f"acc [{self.acc_units}]{gyro}, source={self.source!r})"
        )

    @classmethod
    def from_arrays(
        cls,
        t: ArrayLike,
        acc: ArrayLike,
        gyro: ArrayLike | None = None,
        *,
        acc_units: str | None = None,
        gyro_units: str | None = None,
        gravity: float = STANDARD_GRAVITY,
        source: str = "arrays",
        check_saturation: bool = True,
        min_samples: int = MIN_SAMPLES,
    ) -> ImuRecording:
        """A validated recording from arrays; the checks and unit rules of :func:`load_recording`."""
        t_arr = np.asarray(t, dtype=float)
        acc_arr = np.asarray(acc, dtype=float)
        if t_arr.ndim != 1 or acc_arr.ndim != 2 or acc_arr.shape != (t_arr.size, 3):
            raise MetaoptError(f"{source}: t must be (N,) and acc (N, 3); got {t_arr.shape} and {acc_arr.shape}")
        gyro_arr = None if gyro is None else np.asarray(gyro, dtype=float)
        if gyro_arr is not None and gyro_arr.shape != acc_arr.shape:
            raise MetaoptError(f"{source}: gyro has shape {gyro_arr.shape}, acc {acc_arr.shape}; they must match")
        return _validated(
            t_arr,
            acc_arr,
            gyro_arr,
            acc_units=acc_units,
            gyro_units=gyro_units,
            gravity=gravity,
            source=source,
            check_saturation=check_saturation,
            min_samples=min_samples,
        )


# -- validation kernels (pure functions on arrays) -----------------------------------------
def first_nan_rows(*arrays: FloatArray) -> tuple[int, int]:
    """(number of rows with a non-finite value in any array, first such 0-based row or -1)."""
    bad = np.zeros(arrays[0].shape[0], dtype=bool)
    for a in arrays:
        bad |= ~np.isfinite(a).reshape(a.shape[0], -1).all(axis=1)
    idx = np.flatnonzero(bad)
    return int(idx.size), int(idx[0]) if idx.size else -1


def first_non_increasing(t: FloatArray) -> int:
    """0-based index of the first sample whose time is not after its predecessor's, or -1."""
    idx = np.flatnonzero(np.diff(t) <= 0)
    return int(idx[0]) + 1 if idx.size else -1


def saturated_axes(x: FloatArray, *, counts: bool) -> list[tuple[int, float, int]]:
    """Axes of ``x`` (N, 3) that look clipped: ``(axis, value, n_samples_at_value)`` per finding.

    An axis is clipped at an end of its observed range when many samples (at least
    ``max(10, 0.1 % of N)``) sit exactly at the extreme value and more than four times as many
    as at the next value inwards: noise thins out towards the ends of a range, clipping piles
    samples up there. For raw counts, three or more samples at a 16-bit rail (0/65535, or
    -32768/32767 for signed data) also count.
    """
    n = x.shape[0]
    found: list[tuple[int, float, int]] = []
    for j in range(x.shape[1]):
        values, counts_at = np.unique(x[:, j], return_counts=True)
        rails = ((0.0, 65535.0) if values[0] >= 0 else (-32768.0, 32767.0)) if counts else ()
        for end, inner in ((0, 1), (-1, -2)):
            v, c = float(values[end]), int(counts_at[end])
            c_inner = int(counts_at[inner]) if values.size > 1 else 0
            pile_up = c >= max(_SATURATION_MIN_SAMPLES, _SATURATION_FRACTION * n) and c > 4 * c_inner
            if pile_up or (v in rails and c >= 3):
                found.append((j, v, c))
    return found


def _median_norm(x: FloatArray) -> float:
    return float(np.median(np.linalg.norm(x, axis=1)))


def _integer_valued(x: FloatArray) -> bool:
    return bool(np.all(x == np.round(x)))


def resolve_acc_units(acc: FloatArray, stated: str | None, gravity: float, where: str) -> tuple[FloatArray, str]:
    """Accelerometer samples in stored units (``"counts"`` or ``"m/s^2"``) and those units.

    ``stated`` None infers the units; ``"g"`` and ``"mg"`` are converted to m/s^2 with the unit g (9.80665). A
    magnitude that does not fit the (stated or inferred) units raises.
    """
    med = _median_norm(acc)
    looks = f"the median norm of the accelerometer samples is {med:.6g}"
    if stated is None:
        if med >= _COUNTS_MIN_NORM or (_integer_valued(acc) and med > 3 * gravity):
            return acc, "counts"
        if 0.5 * gravity <= med <= 2 * gravity:
            return acc, "m/s^2"
        if 0.5 <= med <= 2:
            raise MetaoptError(f"{where}: {looks}, which looks like units of g; pass acc_units='g'")
        raise MetaoptError(
            f"{where}: cannot infer the accelerometer units ({looks}; neither raw counts nor near gravity "
            f"{gravity} m/s^2); pass acc_units='counts', 'm/s^2' or 'g'"
        )
    if stated == "counts":
        if med < 3 * gravity and not _integer_valued(acc):
            raise MetaoptError(
                f"{where}: acc_units='counts' but {looks}, which looks like m/s^2; pass acc_units='m/s^2' or omit it"
            )
        return acc, "counts"
    if stated in ("m/s^2", "g", "mg"):
        g = {"m/s^2": gravity, "g": 1.0, "mg": 1000.0}[stated]
        if not 0.5 * g <= med <= 2 * g:
            hint = "raw counts; pass acc_units='counts'" if med >= _COUNTS_MIN_NORM else "other units"
            raise MetaoptError(
                f"{where}: acc_units={stated!r} but {looks}, far from {g:g} (gravity); these look like {hint} "
                "or omit acc_units to infer them"
            )
        to_si = {"m/s^2": 1.0, "g": STANDARD_GRAVITY, "mg": STANDARD_GRAVITY / 1000.0}[stated]
        return (acc * to_si if to_si != 1.0 else acc), "m/s^2"  # units of standard gravity, not the local value
    raise MetaoptError(f"acc_units={stated!r} is not known; use 'counts', 'm/s^2', 'g' or 'mg' (or None to infer)")


def resolve_gyro_units(gyro: FloatArray, stated: str | None, where: str) -> tuple[FloatArray, str]:
    """Gyroscope samples in stored units (``"counts"`` or ``"rad/s"``) and those units.

    ``stated`` None infers: integer-valued data reaching 100 or more, or a median norm of 100
    or more, are raw counts; otherwise rad/s, which must stay below 35 rad/s (2000 deg/s).
    ``"deg/s"`` is converted to rad/s.
    """
    peak = float(np.max(np.abs(gyro)))
    med = _median_norm(gyro)
    is_counts = med >= _COUNTS_MIN_NORM or (_integer_valued(gyro) and peak >= _COUNTS_MIN_NORM)
    if stated is None:
        if is_counts:
            return gyro, "counts"
        if peak <= MAX_GYRO_RAD_S:
            return gyro, "rad/s"
        raise MetaoptError(
            f"{where}: the largest gyroscope value is {peak:.4g}, above {MAX_GYRO_RAD_S:g} rad/s (2000 deg/s); "
            "if the data are in deg/s pass gyro_units='deg/s', if raw counts gyro_units='counts'"
        )
    if stated == "counts":
        if not is_counts:
            raise MetaoptError(
                f"{where}: gyro_units='counts' but the values are not integers and never reach "
                f"{_COUNTS_MIN_NORM:g} (largest {peak:.4g}): they look like rad/s or deg/s; state those units"
            )
        return gyro, "counts"
    if stated in ("rad/s", "deg/s"):
        limit = MAX_GYRO_RAD_S if stated == "rad/s" else np.degrees(MAX_GYRO_RAD_S)
        if peak > limit:
            hint = "raw counts; pass gyro_units='counts'" if is_counts else "other units"
            raise MetaoptError(
                f"{where}: gyro_units={stated!r} but the largest value is {peak:.4g}, above {limit:.4g} {stated}; "
                f"these look like {hint} or omit gyro_units to infer them"
            )
        return (np.radians(gyro) if stated == "deg/s" else gyro), "rad/s"
    raise MetaoptError(f"gyro_units={stated!r} is not known; use 'counts', 'rad/s' or 'deg/s' (or None to infer)")


def _bad_values(*arrays: FloatArray) -> str:
    """What the non-finite values of ``arrays`` are: NaN (or missing), infinite, or both."""
    nan = any(bool(np.isnan(a).any()) for a in arrays)
    inf = any(bool(np.isinf(a).any()) for a in arrays)
    if nan and inf:
        return "NaN, missing or infinite values"
    return "infinite values (inf)" if inf else "NaN or missing values"


def _check_finite_and_time(t: FloatArray, triads: list[FloatArray], where: str) -> None:
    if t.shape[0] == 0:
        raise MetaoptError(
            f"{where}: no data rows (a header only, or an empty recording); load a recording with samples"
        )
    n_bad, first = first_nan_rows(t, *triads)
    if n_bad:
        raise MetaoptError(
            f"{where}: {n_bad} row(s) contain {_bad_values(t, *triads)}, the first at data row {first + 1}; "
            "remove or fill these rows before loading"
        )
    i = first_non_increasing(t)
    if i >= 0:
        raise MetaoptError(
            f"{where}: timestamps are not strictly increasing at data row {i + 1} "
            f"(t = {t[i]:.9g} s after t = {t[i - 1]:.9g} s); sort the rows or remove duplicated samples"
        )


MIN_RATE_HZ = 1.0  # a recording sampled slower than this is timed in another unit than seconds


def _check_rate(t: FloatArray, rate: float | None, where: str) -> None:
    """Refuse timestamps that are not in seconds (a median step of 1 s or more: milliseconds, microseconds),
    and a ``rate`` that the file's own timestamps contradict."""
    if t.shape[0] < 2:
        return
    step = float(np.median(np.diff(t)))
    if not step > 0:
        return
    if 1.0 / step < MIN_RATE_HZ:
        raise MetaoptError(
            f"{where}: the timestamps step by a median of {step:.6g}, i.e. {1 / step:.3g} Hz if they were seconds: "
            "they look like milliseconds or microseconds; convert the time column to seconds, or name its unit "
            "in the header (t [ms])"
        )
    if rate is not None and abs(1.0 / step - rate) > 0.02 * rate:
        raise MetaoptError(
            f"{where}: rate={rate:g} Hz contradicts the file's timestamps ({1 / step:.6g} Hz); rate is only for "
            "Xsens files timed by PacketCounter: drop it, or correct it"
        )


def _check_axes(x: FloatArray, name: str, where: str, units: str, check_saturation: bool) -> None:
    for j in np.flatnonzero(np.ptp(x, axis=0) == 0):
        raise MetaoptError(
            f"{where}: {name} axis {'xyz'[j]} is constant ({x[0, j]:.9g} in all {x.shape[0]} samples): "
            "a dead channel or a wrong column; check the sensor and the column mapping"
        )
    if not check_saturation:
        return
    found = saturated_axes(x, counts=units == "counts")
    if found:
        n = x.shape[0]
        what = "; ".join(f"axis {'xyz'[j]}: {c} samples ({100 * c / n:.2g} %) at {v:.9g}" for j, v, c in found)
        raise MetaoptError(
            f"{where}: the {name} looks saturated ({what}); the sensor range was exceeded: re-record with "
            "gentler motion or cut out the saturated part (check_saturation=False loads it anyway)"
        )


def _validated(
    t: FloatArray,
    acc: FloatArray,
    gyro: FloatArray | None,
    *,
    acc_units: str | None,
    gyro_units: str | None,
    gravity: float,
    source: str,
    check_saturation: bool,
    min_samples: int,
) -> ImuRecording:
    """All value checks, then the recording in stored units."""
    if not (np.isfinite(gravity) and gravity > 0):
        raise MetaoptError(f"gravity={gravity} must be a positive acceleration in m/s^2")
    triads = [acc] if gyro is None else [acc, gyro]
    _check_finite_and_time(t, triads, source)
    if t.size < min_samples:
        raise MetaoptError(
            f"{source}: only {t.size} samples; at least {min_samples} are needed (static detection uses a "
            "101-sample window and intervals of 100 samples): load a longer recording"
        )
    try:
        check_outliers(t, acc)  # before any statistic of the samples overflows on it
    except MetaoptError as exc:
        raise MetaoptError(f"{source}: {exc}") from None
    acc, acc_u = resolve_acc_units(acc, acc_units, gravity, source)
    _check_axes(acc, "accelerometer", source, acc_u, check_saturation)
    gyro_u = None
    if gyro is not None:
        gyro, gyro_u = resolve_gyro_units(gyro, gyro_units, source)
        _check_axes(gyro, "gyroscope", source, gyro_u, check_saturation)
    elif gyro_units is not None:
        raise MetaoptError(f"{source}: gyro_units={gyro_units!r} given but the recording has no gyroscope columns")
    return ImuRecording(t=t, acc=acc, gyro=gyro, acc_units=acc_u, gyro_units=gyro_u, source=source)


def _match_times(acc_file: Columns, gyro_file: Columns) -> None:
    """The two files of a two-file recording must share their timestamps."""
    na, ng = acc_file.t.size, gyro_file.t.size
    if na != ng:
        raise MetaoptError(
            f"{acc_file.path} has {na} rows but {gyro_file.path} has {ng}: the accelerometer and gyroscope "
            "files must cover the same samples; load files from the same recording or trim them to match"
        )
    dt = np.diff(acc_file.t)
    tol = 1e-3 * float(np.median(np.abs(dt))) if dt.size else 0.0
    differ = np.flatnonzero(~(np.abs(acc_file.t - gyro_file.t) <= tol))
    if differ.size:
        i = int(differ[0])
        raise MetaoptError(
            f"{acc_file.path} and {gyro_file.path}: timestamps differ from data row {i + 1} on "
            f"({acc_file.t[i]:.9g} s vs {gyro_file.t[i]:.9g} s, {differ.size} rows differ); the files must "
            "share timestamps: resample one onto the other's times or load matching files"
        )


def load_recording(
    path: str | PathLike[str],
    gyro_path: str | PathLike[str] | None = None,
    *,
    format: str = "auto",
    columns: Mapping[str, object] | None = None,
    acc_units: str | None = None,
    gyro_units: str | None = None,
    gravity: float = STANDARD_GRAVITY,
    rate: float | None = None,
    sheet: int | str = 0,
    check_saturation: bool = True,
    min_samples: int = MIN_SAMPLES,
) -> ImuRecording:
    """Read and validate an IMU recording from one file (acc, optionally gyro) or two (acc, gyro).

    Parameters
    ----------
    path : path
        The accelerometer file, or one file with both triads.
    gyro_path : path, optional
        A separate gyroscope file with the same timestamps (as the IMU-TK sample recording).
    format : {"auto", "txt", "csv", "xsens", "xlsx"}
        File format (:mod:`problems.imu.data.formats`); "auto" decides by extension and content.
        Both files are read in this format (each is detected separately with "auto").
    columns : mapping, optional
        ``{"t": ..., "ax": ..., "ay": ..., "az": ..., "gx": ..., "gy": ..., "gz": ...}``: column
        names or 0-based positions; unmapped keys are guessed from the header. With two
        files, ``g*`` keys refer to the gyroscope file and ``t`` to both.
    acc_units, gyro_units : str, optional
        ``"counts"``, ``"m/s^2"``, ``"g"`` or ``"mg"``; ``"counts"``, ``"rad/s"`` or ``"deg/s"``. Taken
        from the header when it names them, else inferred. ``g``, ``mg`` and ``deg/s`` are converted.
    gravity : float
        Local gravity in m/s^2, for the SI plausibility check (``g`` data are converted with the unit g, 9.80665).
    rate : float, optional
        Sampling rate in Hz, used only for Xsens files timed by PacketCounter alone.
    sheet : int or str
        Excel worksheet.
    check_saturation : bool
        Refuse axes that look clipped (see :func:`saturated_axes`).
    min_samples : int
        Fewest samples accepted.

    Returns
    -------
    ImuRecording
        ``source`` is the file path, or ``"<acc path> + <gyro path>"``.
    """
    if rate is not None and not (isinstance(rate, int | float) and np.isfinite(rate) and rate > 0):
        raise MetaoptError(f"rate={rate!r} must be a positive sampling rate in Hz (or null)")
    main_path = Path(path)
    acc_cols = None if columns is None else {k: v for k, v in columns.items() if not (gyro_path and k[0] == "g")}
    main = read_columns(main_path, format, columns=acc_cols, role="main", rate=rate, sheet=sheet)
    source = str(main_path)
    if main.acc is None:  # pragma: no cover - the readers require the accelerometer columns
        raise MetaoptError(f"{main_path}: no accelerometer columns")
    _check_finite_and_time(main.t, [main.acc] if main.gyro is None else [main.acc, main.gyro], source)
    _check_rate(main.t, rate, source)
    gyro, gyro_unit = main.gyro, main.gyro_unit
    if gyro_path is not None:
        if main.gyro is not None:
            raise MetaoptError(
                f"{main_path} already holds gyroscope columns; drop gyro_path={str(gyro_path)!r} or map "
                "only the accelerometer columns of the first file"
            )
        gyro_cols = None if columns is None else {k: v for k, v in columns.items() if k == "t" or k[0] == "g"}
        other = read_columns(Path(gyro_path), format, columns=gyro_cols, role="gyro", rate=rate, sheet=sheet)
        _check_finite_and_time(other.t, [other.gyro] if other.gyro is not None else [], str(other.path))
        _match_times(main, other)
        gyro, gyro_unit = other.gyro, other.gyro_unit
        source = f"{main_path} + {other.path}"
    return _validated(
        main.t,
        main.acc,
        gyro,
        acc_units=acc_units if acc_units is not None else main.acc_unit,
        gyro_units=gyro_units if gyro_units is not None else (gyro_unit if gyro is not None else None),
        gravity=gravity,
        source=source,
        check_saturation=check_saturation,
        min_samples=min_samples,
    )
