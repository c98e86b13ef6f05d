"""The stochastic error model of an IMU from the initial still period: Allan deviation and its noise figures.

The seed paper (Sinha and Maurya) leaves the stochastic model as future work; this module
supplies it the way IEEE Std 952-1997 (Annex C, fibre-optic gyros) and IEEE Std 1554-2005
(inertial sensor test practice) do, from the samples a calibration recording already has:
the still period at its start (``t_init`` seconds, the same period the static detector and
the gyro bias use).

Method, per axis of each sensor:

1. **Units.** The still samples ``y`` (N, 3) are converted to SI with the sensor's
   calibration matrix ``K`` (3, 3): ``a = K y`` (the bias only shifts the series, and the
   Allan deviation ignores a constant). Without ``K`` the samples must already be in SI
   (``m/s^2``, ``rad/s``) and are used as they are. The mean of each axis is removed before
   the deviation is computed, for numerical hygiene only.
2. **Allan deviation.** The overlapping Allan deviation of each SI axis (rate data, the
   estimator of ``allantools.oadev(..., data_type="freq")``, :func:`~problems.imu.model.allan.overlapping_adev`) at
   octave-spaced averaging times
   ``tau = 2^k / rate``, ``k = 0, 1, ...``, up to a ninth of the still period's length
   ``T = N / rate``: beyond ``T/9`` fewer than nine independent averages remain and the
   estimate scatters by more than about 25 %.
3. **White noise** (velocity random walk of the accelerometer, angle random walk of the
   gyroscope). A white rate noise of density ``N`` has ``sigma(tau) = N / sqrt(tau)``: a line
   of slope -1/2 on the log-log plot, equal to ``N`` at ``tau = 1 s``. The *short-tau part*
   is the first run of consecutive octave segments whose log-log slope lies within
   ``-1/2 +- 1/4`` (so a steeper quantization-noise start is skipped), ending at the
   Allan-deviation minimum at the latest. A line of fixed slope -1/2 is fitted to those points
   by least squares in ``log10 sigma`` (equal weights, one point per octave) and read at
   ``tau = 1 s``: ``N = 10^mean(log10 sigma_i + log10(tau_i) / 2)``. Units: m/s/sqrt(s)
   (= m/s^2/sqrt(Hz)) and rad/sqrt(s) (= rad/s/sqrt(Hz)).
4. **Bias instability** ``B = min sigma / 0.664`` (the flicker floor of IEEE Std 952,
   ``sigma = B sqrt(2 ln 2 / pi) ~ 0.664 B``), with the ``tau`` of the minimum. When the
   minimum is the longest tau the curve is still falling, the floor was not reached and ``B``
   is only an upper bound (said in ``bias_instability_note``).
5. **Rate random walk** ``K``: ``sigma(tau) = K sqrt(tau / 3)``, a +1/2 slope equal to ``K``
   at ``tau = 3 s``. It is reported only where the record shows that slope: at least
   ``MIN_RRW_POINTS`` octave taus past the minimum whose free least-squares log-log slope lies
   within ``+1/2 +- 1/4``. A line of fixed slope +1/2 is then fitted to those points (as in 3)
   and read at ``tau = 3 s``. Otherwise ``rate_random_walk`` is None and
   ``rate_random_walk_note`` says why (curve still falling, too few taus past the minimum, or
   a rise of another slope). Units: m/s^2/sqrt(s) and rad/s/sqrt(s).
6. **Periodic components** (:func:`periodic_components`). A sinusoid in the still period (a
   vibrating table, a fan, a mains-locked disturbance) makes a bump in the Allan deviation
   near ``tau = 0.371 / f`` followed by a ``1/tau`` fall, which steps 4-5 would read as a
   flicker floor. They are found in the Hann-windowed periodogram of each axis: a local
   maximum whose power exceeds :data:`problems.imu.model.periodic.PERIODIC_THRESHOLD` times the median of its
   neighbourhood (bins within a factor 2 of its frequency, at least 12 either side), with at
   least :data:`PERIODIC_MIN_CYCLES` cycles in the still period. Measured when the threshold
   was chosen (5000 samples at 100 Hz): no false alarm in 300 white-noise series, a 0.08 Hz
   sinusoid of amplitude 1/4 of the noise sd found in 47 of 50 (25 times: 3 false alarms);
   ``tests/test_imu_coverage.py`` checks one case each way.
   Each is named with its frequency, period and amplitude, and when one lies
   near the minimum's tau the bias-instability note says that the minimum is that periodic
   component, not a flicker floor.

:func:`noise_model` returns a :class:`NoiseModel` (frozen dataclasses down to each axis,
holding the tau and deviation arrays); :meth:`NoiseModel.to_dict` gives plain values for a
YAML file and :func:`problems.imu.output.allan_plot.save_allan_plot` writes the log-log Allan plot. The
estimator itself (step 2) is :mod:`problems.imu.model.allan`.
The samples must be evenly spaced (a gap of 1.5 sample intervals or more is refused) and
finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.plain import to_plain
from metaopt.space import FloatArray
from problems.imu.constants import STANDARD_GRAVITY
from problems.imu.data.recording import ImuRecording
from problems.imu.model.allan import allan_deviation
from problems.imu.model.periodic import Periodic, periodic_components

SENSORS = ("accelerometer", "gyroscope")
AXES = ("x", "y", "z")
SLOPE_TOLERANCE = 0.25  # a segment "follows" a -1/2 or +1/2 slope within this
MIN_RRW_POINTS = 2  # octave taus past the minimum needed to call a +1/2 slope
BIAS_INSTABILITY_FACTOR = 0.664  # sqrt(2 ln 2 / pi): sigma of the flicker floor / B (IEEE Std 952)
WHITE_READ_TAU = 1.0  # s, where the -1/2 line is read
RRW_READ_TAU = 3.0  # s, where the +1/2 line is read
MAX_GAP = 1.5  # largest sample interval accepted, in median intervals
DEG_PER_RAD = 180.0 / math.pi
METHOD = (
    "overlapping Allan deviation (the estimator of allantools.oadev, rate data) of the SI still-period samples at "
    "octave taus "
    "1/rate .. T/9; white noise: fixed -1/2 slope line fitted (least squares in log10) to the first run of "
    "octave segments of slope -1/2 +- 1/4 before the minimum, read at tau = 1 s; bias instability: minimum / "
    "0.664 (IEEE Std 952); rate random walk: fixed +1/2 slope line fitted to the taus past the minimum when "
    "their slope is +1/2 +- 1/4, read at tau = 3 s (IEEE Std 952 / 1554)"
)

# per sensor: (series unit, white-noise name, its unit, rate-random-walk unit, datasheet conversions)
UNITS: dict[str, dict[str, str]] = {
    "accelerometer": {
        "adev": "m/s^2",
        "white_name": "velocity random walk",
        "white": "m/s/sqrt(s)",
        "bias": "m/s^2",
        "rrw_name": "acceleration random walk",
        "rrw": "m/s^2/sqrt(s)",
        "white_datasheet": "ug/sqrt(Hz)",
        "bias_datasheet": "ug",
    },
    "gyroscope": {
        "adev": "rad/s",
        "white_name": "angle random walk",
        "white": "rad/sqrt(s)",
        "bias": "rad/s",
        "rrw_name": "rate random walk",
        "rrw": "rad/s/sqrt(s)",
        "white_datasheet": "deg/sqrt(h)",
        "bias_datasheet": "deg/h",
    },
}
_SI_UNITS = {"accelerometer": "m/s^2", "gyroscope": "rad/s"}


# -- results -------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class AxisNoise:
    """The Allan deviation of one SI axis and the noise figures read from it (module docstring).

    Attributes
    ----------
    axis : str
        ``"x"``, ``"y"`` or ``"z"`` (rows of ``K y``).
    tau : (M,) array
        Averaging times, s (octaves from 1/rate).
    adev : (M,) array
        Overlapping Allan deviation at ``tau``, in the sensor's SI unit (m/s^2 or rad/s).
    white_density : float or None
        White-noise density ``N`` (m/s/sqrt(s) or rad/sqrt(s)); None when no part of the
        curve follows the -1/2 slope (``white_note`` says so).
    white_fit_tau : (float, float) or None
        First and last tau of the points the -1/2 line was fitted to.
    bias_instability : float
        ``min adev / 0.664`` (m/s^2 or rad/s).
    bias_instability_tau : float
        The tau of the minimum, s.
    rate_random_walk : float or None
        Rate random walk ``K`` (m/s^2/sqrt(s) or rad/s/sqrt(s)), when the +1/2 slope is seen.
    rrw_fit_tau : (float, float) or None
        First and last tau of the points the +1/2 line was fitted to.
    white_note, bias_instability_note, rate_random_walk_note : str or None
        Why a figure is missing or only a bound.
    periodic : tuple of Periodic
        Periodic components found in the still period (step 6), strongest first.
    """

    axis: str
    tau: FloatArray
    adev: FloatArray
    white_density: float | None
    white_fit_tau: tuple[float, float] | None
    bias_instability: float
    bias_instability_tau: float
    rate_random_walk: float | None
    rrw_fit_tau: tuple[float, float] | None
    white_note: str | None = None
    bias_instability_note: str | None = None
    rate_random_walk_note: str | None = None
    periodic: tuple[Periodic, ...] = ()

    @property
    def bias_instability_is_bound(self) -> bool:
        """True when the deviation still falls at the longest tau: ``bias_instability`` is an upper bound."""
        return self.bias_instability_tau == float(self.tau[-1]) and self.tau.size > 1


@dataclass(frozen=True, eq=False)
class SensorNoise:
    """The noise figures of the three axes of one sensor.

    Attributes
    ----------
    sensor : str
        ``"accelerometer"`` or ``"gyroscope"``.
    units : str
        SI unit of the series and of ``adev`` (``"m/s^2"`` or ``"rad/s"``).
    input_units : str
        Units of the recording's samples (``"counts"`` or the SI unit).
    converted_with_K : bool
        Whether a calibration matrix converted the samples (``K y``).
    rate : float
        Sampling rate, Hz.
    n_samples : int
        Samples in the still period.
    axes : tuple of AxisNoise
        x, y, z.
    """

    sensor: str
    units: str
    input_units: str
    converted_with_K: bool
    rate: float
    n_samples: int
    axes: tuple[AxisNoise, ...]

    @property
    def duration(self) -> float:
        """Length of the still period, s (``n_samples / rate``)."""
        return self.n_samples / self.rate

    @property
    def tau(self) -> FloatArray:
        """(M,) averaging times, s (the same for every axis)."""
        return self.axes[0].tau

    @property
    def adev(self) -> FloatArray:
        """(M, 3) Allan deviation, one column per axis."""
        return np.column_stack([a.adev for a in self.axes])

    @property
    def white_density(self) -> list[float | None]:
        return [a.white_density for a in self.axes]

    @property
    def bias_instability(self) -> list[float]:
        return [a.bias_instability for a in self.axes]

    @property
    def rate_random_walk(self) -> list[float | None]:
        return [a.rate_random_walk for a in self.axes]

    def to_dict(self, curve: bool = True) -> dict[str, Any]:
        """Plain values (floats, strings, lists, None) for a YAML/JSON file; ``curve`` adds the tau/adev arrays."""
        u = UNITS[self.sensor]
        white_key = u["white_name"].replace(" ", "_")
        rrw_key = u["rrw_name"].replace(" ", "_")
        d: dict[str, Any] = {
            "units": self.units,
            "input_units": self.input_units,
            "converted_with_K": self.converted_with_K,
            "rate_hz": float(self.rate),
            "n_samples": int(self.n_samples),
            "duration_s": float(self.duration),
        }
        for a in self.axes:
            white: dict[str, Any] = {"value": to_plain(a.white_density), "unit": u["white"]}
            if a.white_density is not None:
                white["datasheet"] = {
                    "value": _white_datasheet(self.sensor, a.white_density),
                    "unit": u["white_datasheet"],
                }
                white["fit_tau_s"] = [float(v) for v in a.white_fit_tau or ()]
            if a.white_note:
                white["note"] = a.white_note
            bias: dict[str, Any] = {
                "value": float(a.bias_instability),
                "unit": u["bias"],
                "tau_s": float(a.bias_instability_tau),
                "upper_bound": a.bias_instability_is_bound,
                "datasheet": {"value": _bias_datasheet(self.sensor, a.bias_instability), "unit": u["bias_datasheet"]},
            }
            if a.bias_instability_note:
                bias["note"] = a.bias_instability_note
            rrw: dict[str, Any] = {"value": to_plain(a.rate_random_walk), "unit": u["rrw"]}
            if a.rate_random_walk is not None:
                rrw["fit_tau_s"] = [float(v) for v in a.rrw_fit_tau or ()]
            if a.rate_random_walk_note:
                rrw["note" if a.rate_random_walk is not None else "reason"] = a.rate_random_walk_note
            d[a.axis] = {white_key: white, "bias_instability": bias, rrw_key: rrw}
            if a.periodic:
                d[a.axis]["periodic"] = [
                    {**c.to_dict(), "unit": self.units, "note": c.describe(self.units)} for c in a.periodic
                ]
        if curve:
            d["allan_deviation"] = {
                "unit": self.units,
                "tau_s": self.tau.tolist(),
                **{a.axis: a.adev.tolist() for a in self.axes},
            }
        return d


@dataclass(frozen=True, eq=False)
class NoiseModel:
    """The stochastic error model of a recording's still period: one :class:`SensorNoise` per sensor.

    Attributes
    ----------
    accelerometer, gyroscope : SensorNoise or None
        None for a sensor not analysed (absent, or not asked for).
    source : str
        The recording's source.
    t_start : float
        Time of the first still sample, s (the recording's clock).
    t_init : float or None
        The still period asked for, s (None: the whole recording).
    """

    accelerometer: SensorNoise | None
    gyroscope: SensorNoise | None
    source: str
    t_start: float
    t_init: float | None

    def __post_init__(self) -> None:
        if self.accelerometer is None and self.gyroscope is None:
            raise MetaoptError("a noise model needs an accelerometer or a gyroscope")

    @property
    def sensors(self) -> tuple[SensorNoise, ...]:
        return tuple(s for s in (self.accelerometer, self.gyroscope) if s is not None)

    def to_dict(self, curve: bool = True) -> dict[str, Any]:
        """Plain values for a YAML file: the method, the still period and one section per sensor."""
        first = self.sensors[0]
        d: dict[str, Any] = {
            "method": METHOD,
            "still_period": {
                "source": self.source,
                "t_start_s": float(self.t_start),
                "t_init_s": to_plain(self.t_init),
                "duration_s": float(first.duration),
                "n_samples": int(first.n_samples),
                "rate_hz": float(first.rate),
            },
        }
        for s in self.sensors:
            d[s.sensor] = s.to_dict(curve=curve)
        return d


# -- computation ---------------------------------------------------------------------------
def _line_at(tau: FloatArray, adev: FloatArray, slope: float, at: float) -> float:
    """The fixed-slope line through ``(tau, adev)`` (least squares in log10), evaluated at ``at``."""
    c = np.mean(np.log10(adev) - slope * np.log10(tau))
    return float(10.0 ** (c + slope * math.log10(at)))


def _slopes(tau: FloatArray, adev: FloatArray) -> FloatArray:
    return np.diff(np.log10(adev)) / np.diff(np.log10(tau))


def axis_noise(series: ArrayLike, rate: float, axis: str = "x") -> AxisNoise:
    """The Allan deviation of one SI rate series (N,) sampled at ``rate`` Hz and the figures read from it.

    See the module docstring for the method (IEEE Std 952 / 1554 slope lines).
    """
    tau, adev = allan_deviation(series, rate)
    slopes = _slopes(tau, adev)
    i_min = int(np.argmin(adev))
    t_max = float(tau[-1])

    # white noise: the first run of segments of slope -1/2 +- 1/4, not past the minimum
    white, white_tau, white_note = None, None, None
    ok = np.abs(slopes[:i_min] + 0.5) <= SLOPE_TOLERANCE
    if ok.any():
        i0 = int(np.argmax(ok))
        i1 = i0
        while i1 < ok.size and ok[i1]:
            i1 += 1  # segments i0 .. i1-1 cover points i0 .. i1
        sel = slice(i0, i1 + 1)
        white = _line_at(tau[sel], adev[sel], -0.5, WHITE_READ_TAU)
        white_tau = (float(tau[i0]), float(tau[i1]))
    else:
        shown = ", ".join(f"{s:+.2f}" for s in slopes[: max(i_min, 1)])
        white_note = (
            f"no -1/2 slope before the minimum (tau = {tau[i_min]:.3g} s; short-tau slopes {shown}): "
            "the white noise is not the dominant short-term error"
        )

    # bias instability: the minimum
    bias = float(adev[i_min] / BIAS_INSTABILITY_FACTOR)
    bias_note = None
    if i_min == tau.size - 1:
        bias_note = (
            f"the Allan deviation still falls at the longest tau ({t_max:.3g} s, a ninth of the still period): "
            "the flicker floor is not reached, so this is an upper bound; a longer still period would show it"
        )
    elif i_min == 0:
        bias_note = "the minimum is at the shortest tau: no white-noise region precedes it, so this is not a floor"
    periodic = periodic_components(series, rate)
    near_min = [c for c in periodic if 0.25 * tau[i_min] <= c.allan_tau_s <= max(4.0 * tau[i_min], 2.0 * t_max)]
    if near_min:
        c = near_min[0]
        said = (
            f"the curve near its minimum (tau = {tau[i_min]:.3g} s) is shaped by a {c.describe('(SI)')}, whose "
            f"Allan bump sits at tau = {c.allan_tau_s:.3g} s: this is that periodic disturbance, not a flicker floor, "
            "and B is only an upper bound on the bias instability"
        )
        bias_note = said if bias_note is None else f"{bias_note}; {said}"

    # rate random walk: a +1/2 slope past the minimum
    rrw, rrw_tau, rrw_note = None, None, None
    past = np.arange(i_min + 1, tau.size)
    if past.size == 0:
        rrw_note = (
            f"not seen: the Allan deviation still falls at the longest tau ({t_max:.3g} s = T/9); a +1/2 slope "
            "would need a longer still period"
        )
    elif past.size < MIN_RRW_POINTS:
        rrw_note = (
            f"not seen: only {past.size} tau past the minimum ({tau[i_min]:.3g} s) before the longest tau "
            f"({t_max:.3g} s = T/9); {MIN_RRW_POINTS} are needed to see a +1/2 slope, i.e. a still period of "
            f"about {9 * tau[i_min] * 2**MIN_RRW_POINTS:.3g} s or more"
        )
    else:
        lt, la = np.log10(tau[past]), np.log10(adev[past])
        free = float(np.polyfit(lt, la, 1)[0])
        if abs(free - 0.5) <= SLOPE_TOLERANCE:
            rrw = _line_at(tau[past], adev[past], 0.5, RRW_READ_TAU)
            rrw_tau = (float(tau[past[0]]), float(tau[past[-1]]))
            rrw_note = None if free >= 0.5 - SLOPE_TOLERANCE / 2 else f"the rising part's slope is only {free:+.2f}"
        else:
            kind = "a flatter rise (flicker floor)" if free < 0.5 else "a steeper rise (rate ramp or drift)"
            if near_min:
                kind = f"the {near_min[0].describe('(SI)')}, not a noise process"
            rrw_note = (
                f"not seen: past the minimum ({tau[i_min]:.3g} s) up to {t_max:.3g} s the slope is {free:+.2f}, "
                f"not +1/2 +- {SLOPE_TOLERANCE}: {kind}"
            )
    return AxisNoise(
        axis=axis,
        tau=tau,
        adev=adev,
        white_density=white,
        white_fit_tau=white_tau,
        bias_instability=bias,
        bias_instability_tau=float(tau[i_min]),
        rate_random_walk=rrw,
        rrw_fit_tau=rrw_tau,
        white_note=white_note,
        bias_instability_note=bias_note,
        rate_random_walk_note=rrw_note,
        periodic=periodic,
    )


def sensor_noise(
    samples: ArrayLike,
    rate: float,
    *,
    sensor: str,
    units: str,
    K: ArrayLike | None = None,
) -> SensorNoise:
    """The three-axis noise figures of one sensor's still samples (N, 3) in ``units``.

    ``K`` (3, 3) converts them to SI (``K y``); without it ``units`` must be the SI unit
    (``"m/s^2"`` for the accelerometer, ``"rad/s"`` for the gyroscope).
    """
    if sensor not in SENSORS:
        raise MetaoptError(f"sensor {sensor!r} is not one of {', '.join(SENSORS)}")
    y = np.asarray(samples, dtype=float)
    if y.ndim != 2 or y.shape[1] != 3:
        raise MetaoptError(f"{sensor} samples must have shape (N, 3), got {y.shape}")
    bad = np.flatnonzero(~np.isfinite(y).all(axis=1))
    if bad.size:
        raise MetaoptError(
            f"the {sensor} still period has {bad.size} row(s) with NaN or infinite samples, the first at row "
            f"{int(bad[0])}; the Allan deviation needs finite samples: remove or fill them"
        )
    si = _SI_UNITS[sensor]
    if K is None:
        if units != si:
            raise MetaoptError(
                f"the {sensor} samples are in {units}; its noise figures are given in SI units, so pass its "
                f"calibration matrix K (3, 3, {si} per {units.rstrip('s')}), e.g. the K of calibration.yaml"
            )
        x = y
    else:
        Km = np.asarray(K, dtype=float)
        if Km.shape != (3, 3) or not np.all(np.isfinite(Km)):
            raise MetaoptError(f"the {sensor} K must be a finite (3, 3) matrix, got shape {Km.shape}")
        x = y @ Km.T
    axes = tuple(axis_noise(x[:, j], rate, AXES[j]) for j in range(3))
    return SensorNoise(
        sensor=sensor,
        units=si,
        input_units=units,
        converted_with_K=K is not None,
        rate=float(rate),
        n_samples=int(y.shape[0]),
        axes=axes,
    )


def still_period(recording: ImuRecording, t_init: float | None) -> ImuRecording:
    """The samples of the initial still period: ``t < t[0] + t_init`` (the whole recording for None)."""
    if t_init is None:
        still = recording
    else:
        try:
            t_init = float(t_init)
        except (TypeError, ValueError):
            raise MetaoptError(f"t_init must be a positive number of seconds, got {t_init!r}") from None
        if not (math.isfinite(t_init) and t_init > 0):
            raise MetaoptError(f"t_init must be a positive number of seconds, got {t_init!r}")
        if t_init > recording.duration + 2 * recording.dt:
            raise MetaoptError(
                f"t_init = {t_init:g} s is longer than the recording ({recording.duration:.4g} s); pass the length "
                "of its initial still period, or t_init=None for a recording that is all still"
            )
        t0 = float(recording.t[0])
        still = recording.between(t0, t0 + t_init)
    if still.n_samples > 1:
        dt = np.diff(still.t)
        med = float(np.median(dt))
        i = int(np.argmax(dt))
        if dt[i] >= MAX_GAP * med:
            raise MetaoptError(
                f"{recording.source}: the still period has a gap of {dt[i]:.4g} s ({dt[i] / med:.1f} sample "
                f"intervals) after t = {still.t[i]:.6g} s; the Allan deviation needs evenly spaced samples: "
                "use a still period without dropped samples"
            )
    return still


def noise_model(
    recording: ImuRecording,
    t_init: float | None,
    *,
    acc_K: ArrayLike | None = None,
    gyro_K: ArrayLike | None = None,
    sensors: tuple[str, ...] | None = None,
) -> NoiseModel:
    """The stochastic error model of the initial still period of ``recording`` (module docstring).

    Parameters
    ----------
    recording : ImuRecording
        Raw counts or SI samples.
    t_init : float or None
        Length of the initial still period, s (``DataOptions.t_init``); None: all of the recording is still.
    acc_K, gyro_K : (3, 3) array, optional
        Calibration matrices (SI per input unit, the ``K`` of calibration.yaml) converting the
        samples to SI; required for a sensor recorded in counts.
    sensors : tuple of str, optional
        ``"accelerometer"`` and/or ``"gyroscope"``; default both (the accelerometer only
        when the recording has no gyroscope).

    Returns
    -------
    NoiseModel
    """
    wanted = sensors if sensors is not None else (SENSORS if recording.has_gyro else ("accelerometer",))
    for s in wanted:
        if s not in SENSORS:
            raise MetaoptError(f"sensors: {s!r} is not one of {', '.join(SENSORS)}")
    if not wanted:
        raise MetaoptError("sensors: name at least one of accelerometer, gyroscope")
    if "gyroscope" in wanted and not recording.has_gyro:
        raise MetaoptError(f"{recording.source}: no gyroscope samples, so no gyroscope noise model")
    still = still_period(recording, t_init)
    if still.n_samples < 2:
        raise MetaoptError(
            f"{recording.source}: the still period (t_init = {t_init} s) holds {still.n_samples} sample(s); "
            "too short for an Allan deviation"
        )
    rate = still.rate
    acc = gyro = None
    if "accelerometer" in wanted:
        acc = sensor_noise(still.acc, rate, sensor="accelerometer", units=still.acc_units, K=acc_K)
    if "gyroscope" in wanted and still.gyro is not None and still.gyro_units is not None:
        gyro = sensor_noise(still.gyro, rate, sensor="gyroscope", units=still.gyro_units, K=gyro_K)
    return NoiseModel(
        accelerometer=acc,
        gyroscope=gyro,
        source=recording.source,
        t_start=float(still.t[0]),
        t_init=None if t_init is None else float(t_init),
    )


# -- helpers -------------------------------------------------------------------------------
def _white_datasheet(sensor: str, n: float) -> float:
    """ug/sqrt(Hz) (accelerometer, the unit g) or deg/sqrt(h) (gyroscope) from the SI density."""
    return n / STANDARD_GRAVITY * 1e6 if sensor == "accelerometer" else n * DEG_PER_RAD * 60.0


def _bias_datasheet(sensor: str, b: float) -> float:
    """ug (accelerometer) or deg/h (gyroscope) from the SI bias instability."""
    return b / STANDARD_GRAVITY * 1e6 if sensor == "accelerometer" else b * DEG_PER_RAD * 3600.0


__all__ = [
    "METHOD",
    "AxisNoise",
    "NoiseModel",
    "Periodic",
    "SensorNoise",
    "axis_noise",
    "noise_model",
    "periodic_components",
    "sensor_noise",
    "still_period",
]
