"""Checks that a recording and a gravity value are what the calibration assumes, before anything is fitted.

A calibration fitted to the wrong input looks like any other calibration, so these checks
refuse such input with one line naming the file and what is wrong:

* :func:`check_gravity`: local gravity is a value found on Earth, 9.76-9.84 m/s^2 (the
  range of normal gravity from the equator to the poles, widened for height and
  anomalies); ``problem.gravity=98.1`` or a value in g is refused. :func:`normal_gravity`
  gives local gravity from latitude and height (WGS84 Somigliana formula with the
  second-order height correction).
* :func:`check_static_poses`: between static poses an accelerometer's mean reading turns
  with the sensor (axis means spread over about 2 g), a gyroscope's stays at its bias.
  The spread of the interval means against the noise inside the intervals tells them
  apart by two orders of magnitude, so a gyro file given as the accelerometer (or the
  reverse) is refused. For the accelerometer, the static norms must also cluster around
  one value: a file that mixes units (counts and m/s^2) does not.
"""

from __future__ import annotations

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray
from problems.imu.data.static import StaticIntervals

EARTH_GRAVITY_RANGE = (9.76, 9.84)  # m/s^2
# WGS84 (NIMA TR8350.2): normal gravity at the equator and pole, eccentricity, axes, m = w^2 a^2 b / GM
_GE, _GP = 9.7803253359, 9.8321849378
_E2 = 6.69437999014e-3
_A, _F, _M = 6378137.0, 1 / 298.257223563, 0.00344978650684
POSE_SPREAD_MIN = 20.0  # accelerometer: spread of interval means / noise inside intervals, at least this
POSE_SPREAD_MAX_GYRO = 20.0  # gyroscope: at most this (its static means sit at the bias)
NORM_CLUSTER_FACTOR = 1.5  # accelerometer: every static norm within this factor of the median norm


def normal_gravity(latitude_deg: float, height_m: float = 0.0) -> float:
    """Normal gravity (m/s^2) at geodetic latitude (degrees) and height above the ellipsoid (m), WGS84."""
    lat = float(latitude_deg)
    if not -90.0 <= lat <= 90.0:
        raise MetaoptError(f"latitude={latitude_deg!r} must be in degrees between -90 and 90")
    h = float(height_m)
    if not -500.0 <= h <= 10000.0:
        raise MetaoptError(f"height={height_m!r} must be a height above the ellipsoid in metres (-500 to 10000)")
    s2 = np.sin(np.radians(lat)) ** 2
    k = (_A * (1 - _F) * _GP - _A * _GE) / (_A * _GE)
    g0 = _GE * (1 + k * s2) / np.sqrt(1 - _E2 * s2)  # Somigliana
    return float(g0 * (1 - 2 / _A * (1 + _F + _M - 2 * _F * s2) * h + 3 * h * h / (_A * _A)))


def check_gravity(gravity: float) -> float:
    """``gravity`` if it is a value found on Earth (m/s^2), else a :class:`MetaoptError` saying what to do."""
    lo, hi = EARTH_GRAVITY_RANGE
    if not lo <= gravity <= hi:
        raise MetaoptError(
            f"gravity={gravity:g} m/s^2 is not a value found on Earth ({lo}-{hi} m/s^2); give local gravity in m/s^2, "
            "or latitude= (and height=) to compute it, or check_gravity=false if you mean it"
        )
    return gravity


def _spread_and_noise(x: FloatArray, static: StaticIntervals) -> tuple[float, float]:
    """Largest per-axis range of the interval means, and the median per-axis sd inside intervals."""
    means = static.means(x)
    sds = np.array([x[a:b].std(axis=0) for a, b in zip(static.starts, static.stops, strict=True)])
    noise = float(np.median(sds))
    return float(np.max(means.max(axis=0) - means.min(axis=0))), max(noise, 1e-12 * float(np.abs(means).max()) + 1e-300)


def check_static_poses(x: FloatArray, static: StaticIntervals, sensor: str, source: str) -> None:
    """Refuse a triad whose static intervals do not look like ``sensor`` ("accelerometer" or "gyroscope")."""
    x = np.asarray(x, dtype=float)
    if len(static) < 2:
        return
    spread, noise = _spread_and_noise(x, static)
    ratio = spread / noise
    if sensor == "accelerometer":
        if ratio < POSE_SPREAD_MIN:
            raise MetaoptError(
                f"{source}: the accelerometer's mean reading hardly changes between the {len(static)} static poses "
                f"(spread {ratio:.3g} x the noise; an accelerometer turned between poses gives hundreds): this looks "
                "like a gyroscope recording; check which file is data and which is gyro_data"
            )
        norms = np.linalg.norm(static.means(x), axis=1)
        med = float(np.median(norms))
        worst = float(np.max(np.maximum(norms / med, med / np.maximum(norms, 1e-300))))
        if worst > NORM_CLUSTER_FACTOR:
            raise MetaoptError(
                f"{source}: the static accelerometer norms do not cluster around one value (from {norms.min():.4g} to "
                f"{norms.max():.4g}, median {med:.4g}): the file mixes units or sensors; give one unit for all rows"
            )
    elif ratio > POSE_SPREAD_MAX_GYRO:
        raise MetaoptError(
            f"{source}: the gyroscope's mean reading changes with the static pose (spread {ratio:.3g} x the noise; a "
            "gyroscope at rest reads its bias in every pose): this looks like an accelerometer recording; check which "
            "file is data and which is gyro_data"
        )


__all__ = ["EARTH_GRAVITY_RANGE", "check_gravity", "check_static_poses", "normal_gravity"]
