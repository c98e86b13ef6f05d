"""Periodic components of a still series: a disturbance at one frequency (a fan, a pump, a
vehicle's engine) that an Allan deviation shows as a bump, named as such rather than read as a
flicker floor (:mod:`problems.imu.model.noise`, its section 6).

A Hann-windowed periodogram of the detrended series; a local peak of at least
``PERIODIC_THRESHOLD`` times the median of its neighbourhood (twice its frequency either side,
at least 12 bins) and at least ``PERIODIC_MIN_CYCLES`` cycles within the series is a component;
its amplitude is that of the sinusoid with the energy of the window's main lobe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from metaopt.space import FloatArray

PERIODIC_THRESHOLD = 40.0  # periodogram peak over its neighbourhood's median: a periodic component
PERIODIC_MIN_CYCLES = 3.0  # cycles within the still period for a component to count
PERIODIC_MAX = 3  # components named per axis, strongest first
ALLAN_PEAK_FACTOR = 0.371  # a sinusoid of frequency f has its Allan-deviation bump at tau = 0.371 / f


@dataclass(frozen=True)
class Periodic:
    """A periodic component of a still series: ``frequency_hz``, ``amplitude`` (SI, of the sinusoid) and the
    ``power_ratio`` of its periodogram peak over its neighbourhood's median."""

    frequency_hz: float
    amplitude: float
    power_ratio: float

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    @property
    def allan_tau_s(self) -> float:
        """Where its bump sits in the Allan deviation."""
        return ALLAN_PEAK_FACTOR / self.frequency_hz

    def describe(self, unit: str) -> str:
        return (
            f"periodic component at {self.frequency_hz:.3g} Hz (period {self.period_s:.3g} s, amplitude "
            f"{self.amplitude:.3g} {unit}, {self.power_ratio:.0f} times the noise around it)"
        )

    def to_dict(self) -> dict[str, float]:
        return {
            "frequency_hz": float(self.frequency_hz),
            "period_s": float(self.period_s),
            "amplitude": float(self.amplitude),
            "allan_tau_s": float(self.allan_tau_s),
            "power_ratio": float(self.power_ratio),
        }


def periodic_components(series: ArrayLike, rate: float) -> tuple[Periodic, ...]:
    """The periodic components of a still series (N,) sampled at ``rate`` Hz, strongest first (module docstring, 6)."""
    y = np.asarray(series, dtype=float)
    n = y.size
    if n < 64:
        return ()
    t = np.arange(n)
    y = y - np.polyval(np.polyfit(t, y, 1), t)  # a drift is not periodic
    w = np.hanning(n)
    X = np.fft.rfft(y * w)
    P = np.abs(X) ** 2
    f = np.fft.rfftfreq(n, 1.0 / rate)
    k_min = max(2, int(np.ceil(PERIODIC_MIN_CYCLES)))  # bin k holds k cycles of the still period
    found: list[Periodic] = []
    for k in _candidates(P, k_min):
        lo, hi = _neighbourhood(k, P.size)
        near = np.r_[P[lo : max(lo, k - 3)], P[min(hi, k + 4) : hi]]
        ratio = float(P[k] / np.median(near))
        if ratio < PERIODIC_THRESHOLD:
            continue
        energy = float(np.sum(P[k - 2 : k + 3]))  # the Hann main lobe: a sinusoid's energy, whatever its bin offset
        amplitude = 2.0 * math.sqrt(energy / (n * float(np.sum(w**2))))
        found.append(Periodic(float(f[k]), amplitude, ratio))
    found.sort(key=lambda c: -c.amplitude)
    return tuple(found[:PERIODIC_MAX])


def _neighbourhood(k: int, size: int) -> tuple[int, int]:
    """The bins ``[lo, hi)`` around bin ``k`` whose median is its noise level: 2x either side, or 12+ bins."""
    return max(1, min(k // 2, k - 12)), min(size, max(2 * k + 1, k + 16))


def _candidates(P: FloatArray, k_min: int) -> list[int]:
    """The local peaks of ``P`` (from bin ``k_min``) that may stand ``PERIODIC_THRESHOLD`` times above the
    median of their neighbourhood (at least 8 bins), in increasing order.

    A median at most ``P[k] / threshold`` needs at least half of the neighbourhood at or below that
    level: counted for 64 peaks at a time, so that the median, a sort per peak that
    made this a quarter of a calibration's time, is taken only for the few peaks that pass.
    """
    k = np.arange(k_min, P.size - 2)
    k = k[(P[k] >= P[k - 1]) & (P[k] > P[k + 1])]
    lo = np.maximum(1, np.minimum(k // 2, k - 12))
    hi = np.minimum(P.size, np.maximum(2 * k + 1, k + 16))
    a, b = np.maximum(lo, k - 3), np.minimum(hi, k + 4)  # near = P[lo:a] and P[b:hi]
    size = (a - lo) + (hi - b)
    keep = size >= 8
    k, lo, hi, a, b, size = k[keep], lo[keep], hi[keep], a[keep], b[keep], size[keep]
    out: list[int] = []
    for s in range(0, k.size, 64):  # 64 peaks at a time, over the bins their neighbourhoods span
        sl = slice(s, s + 64)
        c0, c1 = int(lo[sl].min()), int(hi[sl].max())
        j = np.arange(c0, c1)
        level = P[k[sl]] / PERIODIC_THRESHOLD * (1.0 + 1e-9)  # a superset: rounding never drops a peak
        inside = ((j >= lo[sl, None]) & (j < a[sl, None])) | ((j >= b[sl, None]) & (j < hi[sl, None]))
        below = np.count_nonzero(inside & (P[None, c0:c1] <= level[:, None]), axis=1)
        out += k[sl][below >= size[sl] // 2].tolist()  # fewer cannot have a median at or below the level
    return out


__all__ = ["ALLAN_PEAK_FACTOR", "PERIODIC_THRESHOLD", "Periodic", "periodic_components"]
