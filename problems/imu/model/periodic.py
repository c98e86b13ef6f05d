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
    for k in range(k_min, P.size - 2):
        if not (P[k] >= P[k - 1] and P[k] > P[k + 1]):
            continue
        lo, hi = max(1, min(k // 2, k - 12)), min(P.size, max(2 * k + 1, k + 16))  # 2x either side, or 12+ bins
        near = np.r_[P[lo : max(lo, k - 3)], P[min(hi, k + 4) : hi]]
        if near.size < 8:
            continue
        ratio = float(P[k] / np.median(near))
        if ratio < PERIODIC_THRESHOLD:
            continue
        energy = float(np.sum(P[k - 2 : k + 3]))  # the Hann main lobe: a sinusoid's energy, whatever its bin offset
        amplitude = 2.0 * math.sqrt(energy / (n * float(np.sum(w**2))))
        found.append(Periodic(float(f[k]), amplitude, ratio))
    found.sort(key=lambda c: -c.amplitude)
    return tuple(found[:PERIODIC_MAX])


__all__ = ["ALLAN_PEAK_FACTOR", "PERIODIC_THRESHOLD", "Periodic", "periodic_components"]
