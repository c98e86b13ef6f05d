"""The overlapping Allan deviation of a rate series at octave averaging times (IEEE Std 1139, allantools' oadev).

:mod:`problems.imu.model.noise` reads the noise figures off it; the estimator is written here
rather than imported (allantools' import costs more than a whole calibration, see
:func:`overlapping_adev`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray

TAU_MAX_FRACTION = 1.0 / 9.0  # longest tau: a ninth of the still period
MIN_TAUS = 3  # fewest octave taus for any slope fit (a still period of 4 * 9 = 36 samples)


def octave_taus(n_samples: int, rate: float) -> FloatArray:
    """Octave averaging times ``2^k / rate`` (s) from ``1/rate`` up to ``n_samples / rate / 9``."""
    m_max = n_samples * TAU_MAX_FRACTION
    k = np.arange(int(np.floor(np.log2(m_max))) + 1) if m_max >= 1 else np.arange(0)
    return np.asarray((2.0**k) / rate, dtype=float)


def allan_deviation(series: ArrayLike, rate: float) -> tuple[FloatArray, FloatArray]:
    """``(tau, adev)``: overlapping Allan deviation of a rate series (N,) at :func:`octave_taus`.

    :func:`overlapping_adev` (allantools' ``oadev`` estimator) of the mean-removed series.
    Raises :class:`MetaoptError` for non-finite samples or a series too short for ``MIN_TAUS`` taus.
    """
    x = np.asarray(series, dtype=float)
    if x.ndim != 1:
        raise MetaoptError(f"allan_deviation: the series must be 1-D, got shape {x.shape}")
    if not (np.isfinite(rate) and rate > 0):
        raise MetaoptError(f"allan_deviation: rate must be a positive number of Hz, got {rate!r}")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise MetaoptError(
            f"the still-period series has {bad.size} NaN or infinite sample(s), the first at sample {int(bad[0])}; "
            "the Allan deviation needs finite samples: remove or fill them"
        )
    if x.size and np.ptp(x) == 0:
        raise MetaoptError(
            f"the still-period series is constant ({x[0]:.9g} in all {x.size} samples): a dead channel, or noise "
            "below one count; its Allan deviation is zero and no noise figure can be read"
        )
    taus = octave_taus(x.size, rate)
    if taus.size < MIN_TAUS:
        need = int(2 ** (MIN_TAUS - 1) / TAU_MAX_FRACTION)
        raise MetaoptError(
            f"the still period has {x.size} samples ({x.size / rate:.3g} s at {rate:.4g} Hz): too short for an "
            f"Allan deviation, whose octave taus run from 1/rate up to a ninth of the period ({x.size / rate / 9:.3g} "
            f"s) and must number at least {MIN_TAUS}; record a still period of at least {need} samples "
            f"({need / rate:.3g} s), preferably tens of seconds, or pass a longer t_init"
        )
    adev = overlapping_adev(x - x.mean(), rate, np.rint(taus * rate).astype(np.int64))
    return taus, adev


def overlapping_adev(y: FloatArray, rate: float, m: np.ndarray) -> FloatArray:
    """Overlapping Allan deviation of rate samples ``y`` (N,) at averaging factors ``m`` (tau = m / rate).

    The estimator of IEEE Std 1139 / allantools' ``oadev`` for frequency data: with the phase
    ``x = [0, cumsum(y)] / rate`` (N + 1 points), ``sigma^2(tau) = sum_i (x_{i+2m} - 2 x_{i+m} +
    x_i)^2 / (2 tau^2 (N + 1 - 2m))``. Written here rather than imported: allantools pulls in
    scipy.stats and scipy.interpolate, about 0.7 s of import for a calibration whose whole fit
    takes 0.2 s; tests/test_imu_noise.py checks it against allantools to rounding.
    """
    x = np.concatenate([[0.0], np.cumsum(np.asarray(y, dtype=float))]) / float(rate)
    out = np.empty(m.size)
    for j, mj in enumerate(m.tolist()):
        d = x[2 * mj :] - 2.0 * x[mj:-mj] + x[: -2 * mj]
        out[j] = np.sqrt(np.dot(d, d) / (2.0 * (mj / rate) ** 2 * d.size))
    return out


__all__ = ["MIN_TAUS", "TAU_MAX_FRACTION", "allan_deviation", "octave_taus", "overlapping_adev"]
