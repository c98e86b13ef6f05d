"""Static-interval detection by windowed accelerometer variance (Tedaldi et al., ICRA 2014).

Tedaldi, Pretto, Menegatti, "A robust and easy to implement method for IMU calibration
without external equipments", ICRA 2014, Sec. IV-A; ``docs/IMU.md`` section 4:

1. ``s_init = ||v_init||``, with ``v_init`` the per-axis accelerometer variance over the
   initial still period ``t < t_0 + T_init``.
2. ``s(t)`` = norm of the per-axis variance over a centred window of ``window`` (101)
   samples. A sample is static when ``s(t) < k * s_init``; the ``window // 2`` samples at
   each end of the recording, which have no full window, are not (as in IMU-TK).
3. Runs of static samples shorter than ``min_length`` (100) samples are dropped; fewer than
   ``min_intervals`` (12) intervals is an error.
4. The threshold multiplier is chosen by the caller: :func:`detect_static_sweep` returns the
   intervals for every ``k`` in 2..10 that gives enough of them, for the calibration to keep
   the best fit (normalising its cost by the number of residuals).

The rolling variance is computed with cumulative sums in O(N), on data centred by their
mean so that raw counts near 32768 lose no precision.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray

IntArray = NDArray[np.intp]


EDGE_Z = 4.0  # StaticIntervals.trimmed_for_gyro: significance of the rotation left at an interval's edge, in sds


@dataclass(frozen=True, eq=False)
class StaticIntervals:
    """Static intervals of a recording, as half-open sample ranges ``[starts[i], stops[i])``.

    Attributes
    ----------
    starts, stops : (K,) int arrays
        First sample of each interval and one past its last, increasing, non-overlapping.
    k : float
        Threshold multiplier used (static where ``s(t) < k * s_init``).
    s_init : float
        Norm of the per-axis accelerometer variance over the initial still period, in
        squared accelerometer units.
    """

    starts: IntArray
    stops: IntArray
    k: float
    s_init: float

    def __post_init__(self) -> None:
        starts = np.asarray(self.starts, dtype=np.intp)
        stops = np.asarray(self.stops, dtype=np.intp)
        if starts.shape != stops.shape or starts.ndim != 1 or np.any(stops <= starts):
            raise MetaoptError("StaticIntervals: starts and stops must be (K,) with stops > starts")
        if starts.size > 1 and np.any(starts[1:] < stops[:-1]):
            raise MetaoptError("StaticIntervals: intervals must be sorted and must not overlap")
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "stops", stops)

    def __len__(self) -> int:
        return int(self.starts.size)

    @property
    def threshold(self) -> float:
        """``k * s_init``, the variance-norm threshold."""
        return self.k * self.s_init

    @property
    def lengths(self) -> IntArray:
        """(K,) number of samples in each interval."""
        return self.stops - self.starts

    def mask(self, n: int) -> NDArray[np.bool_]:
        """(n,) bool array, True on the samples inside an interval."""
        if len(self) and self.stops[-1] > n:
            raise MetaoptError(f"StaticIntervals reach sample {self.stops[-1]} but the recording has {n}")
        edges = np.zeros(n + 1, dtype=np.int64)
        np.add.at(edges, self.starts, 1)
        np.add.at(edges, self.stops, -1)
        return np.cumsum(edges[:-1]) > 0

    def labels(self, n: int) -> IntArray:
        """(n,) interval index of each sample, -1 outside the intervals."""
        out = np.full(n, -1, dtype=np.intp)
        m = self.mask(n)
        out[m] = np.repeat(np.arange(len(self)), self.lengths)
        return out

    def means(self, x: ArrayLike) -> FloatArray:
        """(K, 3) mean of ``x`` ((N, 3), e.g. the raw accelerometer) over each interval."""
        arr = np.asarray(x, dtype=float)
        c = np.concatenate((np.zeros((1, arr.shape[1])), np.cumsum(arr, axis=0)))
        return (c[self.stops] - c[self.starts]) / self.lengths[:, None]

    def samples(self, x: ArrayLike) -> FloatArray:
        """The rows of ``x`` ((N, ...)) inside the intervals, concatenated in time order."""
        arr = np.asarray(x)
        return arr[self.mask(arr.shape[0])]

    def trimmed_for_gyro(self, gyro: ArrayLike, sd: ArrayLike, most: int) -> StaticIntervals:
        """The intervals less the samples at their inner edges over which the gyro still turns.

        The detector's centred variance window lets the slow start and end of a motion into an
        interval; a gyro fit that takes them as static misses their rotation (docs/IMU.md
        section 14). The rotation, not the rate, is what matters, so each inner edge is moved
        by the largest ``j`` (at most ``most`` samples, the detector's window, and a quarter of the
        interval: slow drift over a long pose is no motion) for which the sum of the first
        ``j`` standardised deviations ``(y - m) / sd`` from the edge (``m`` the median of the
        interval's middle half, ``sd`` (3,) the still period's per-axis noise) exceeds
        :data:`EDGE_Z` ``sqrt(j)`` on some axis: the rotation left in the interval is then
        within a few noise sds of what integrating those samples would add. Noise alone moves an
        edge rarely, and then by little. The first interval keeps its start (the recording's
        start, not the end of a motion).
        """
        y = np.asarray(gyro, dtype=float)
        sd_ = np.maximum(np.asarray(sd, dtype=float), 1e-300)
        starts, stops = self.starts.copy(), self.stops.copy()
        for k in range(len(self)):
            a, b = int(self.starts[k]), int(self.stops[k])
            cap = min((b - a) // 4, int(most))
            if cap < 1:
                continue
            m = np.median(y[a + (b - a) // 4 : b - (b - a) // 4], axis=0)
            for at_start, seg in ((True, y[a : a + cap]), (False, y[b - cap : b][::-1])):
                if at_start and k == 0:
                    continue
                D = np.abs(np.cumsum((seg - m) / sd_, axis=0)).max(axis=1)  # |sum of the first j|, worst axis
                hit = np.flatnonzero(D > EDGE_Z * np.sqrt(np.arange(1, cap + 1)))
                j = int(hit[-1]) + 1 if hit.size else 0
                if at_start:
                    starts[k] = a + j
                else:
                    stops[k] = b - j
        return StaticIntervals(starts=starts, stops=stops, k=self.k, s_init=self.s_init)

    def motions(self) -> IntArray:
        """(K-1, 2) sample ranges ``[stops[i], starts[i+1])`` of the motion between intervals ``i``, ``i+1``."""
        return np.column_stack((self.stops[:-1], self.starts[1:]))


# -- kernels -------------------------------------------------------------------------------
def rolling_variance_norm(acc: ArrayLike, window: int = 101) -> FloatArray:
    """(N,) norm of the per-axis variance over a centred window of ``window`` samples.

    ``acc`` is (N, 3). The first and last ``window // 2`` entries, which have no full window,
    are NaN. Population variance (divided by ``window``), as ``s_init``.
    """
    x = np.asarray(acc, dtype=float)
    n = x.shape[0]
    out = np.full(n, np.nan)
    if n < window:
        return out
    x = x - x.mean(axis=0)
    zero = np.zeros((1, x.shape[1]))
    c1 = np.concatenate((zero, np.cumsum(x, axis=0)))
    c2 = np.concatenate((zero, np.cumsum(x * x, axis=0)))
    s1 = c1[window:] - c1[:-window]
    s2 = c2[window:] - c2[:-window]
    var = np.maximum(s2 / window - (s1 / window) ** 2, 0.0)
    h = window // 2
    out[h : n - h] = np.linalg.norm(var, axis=1)
    return out


def runs(mask: ArrayLike, min_length: int = 1) -> tuple[IntArray, IntArray]:
    """Half-open ``(starts, stops)`` of the runs of True in ``mask`` with at least ``min_length`` samples."""
    m = np.asarray(mask, dtype=bool).astype(np.int8)
    d = np.diff(np.concatenate(([0], m, [0])))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    keep = (stops - starts) >= min_length
    return starts[keep].astype(np.intp), stops[keep].astype(np.intp)


def initial_variance_norm(t: ArrayLike, acc: ArrayLike, t_init: float) -> float:
    """``s_init``: norm of the per-axis variance of ``acc`` over ``t < t[0] + t_init``."""
    tt = np.asarray(t, dtype=float)
    x = np.asarray(acc, dtype=float)
    n_init = int(np.searchsorted(tt, tt[0] + t_init, side="left"))
    if n_init < 2:
        raise MetaoptError(f"t_init={t_init} s covers {n_init} sample(s); it must span the initial still period")
    return float(np.linalg.norm(x[:n_init].var(axis=0)))


def _check_inputs(t: ArrayLike, acc: ArrayLike, t_init: float, window: int) -> tuple[FloatArray, FloatArray]:
    tt = np.asarray(t, dtype=float)
    x = np.asarray(acc, dtype=float)
    if tt.ndim != 1 or x.ndim != 2 or x.shape != (tt.size, 3):
        raise MetaoptError(f"t must be (N,) and acc (N, 3); got {tt.shape} and {x.shape}")
    if not (isinstance(window, int | np.integer) and window >= 3 and window % 2 == 1):
        raise MetaoptError(f"window={window} must be an odd number of samples >= 3 (Tedaldi et al. use 101)")
    if tt.size < window:
        raise MetaoptError(f"only {tt.size} samples, fewer than the window of {window}: load a longer recording")
    duration = float(tt[-1] - tt[0])
    if not (np.isfinite(t_init) and 0 < t_init < duration):
        raise MetaoptError(
            f"t_init={t_init} s must be positive and shorter than the recording ({duration:.1f} s): "
            "set it to the length of the initial still period (about 30-50 s)"
        )
    check_outliers(tt, x)
    return tt, x


OUTLIER_SPREADS = 1e3  # a sample this many times the central range away from it is no measurement


def check_outliers(t: FloatArray, x: FloatArray) -> None:
    """Refuse an accelerometer sample far outside the range of all others (a corrupt row, ``1e300``):
    its variance would swamp every window around it and the detector would report no static interval
    instead. (Gravity spans the range of an accelerometer's samples in every pose, so no real sample
    lies a thousand ranges away.)"""
    lo, hi = np.nanpercentile(x, [0.1, 99.9], axis=0)
    spread = np.maximum(hi - lo, np.finfo(float).tiny)
    with np.errstate(over="ignore", invalid="ignore"):
        far = (x < lo - OUTLIER_SPREADS * spread) | (x > hi + OUTLIER_SPREADS * spread)
    rows = np.flatnonzero(far.any(axis=1))
    if rows.size:
        i = int(rows[0])
        j = int(np.flatnonzero(far[i])[0])
        raise MetaoptError(
            f"{rows.size} outlier sample(s), the first at data row {i + 1} (t = {float(t[i]):.9g} s): axis "
            f"{'xyz'[j]} = {float(x[i, j]):.6g}, while 99.8 % of the samples lie in [{float(lo[j]):.6g}, "
            f"{float(hi[j]):.6g}]; remove or fix those rows (a corrupt export or a transmission error)"
        )


def _intervals(s: FloatArray, s_init: float, k: float, min_length: int) -> StaticIntervals:
    with np.errstate(invalid="ignore"):
        static = s < k * s_init  # NaN edges compare False
    starts, stops = runs(static, min_length)
    return StaticIntervals(starts=starts, stops=stops, k=float(k), s_init=s_init)


def _too_few(found: str, s_init: float, t_init: float, min_intervals: int, min_length: int) -> MetaoptError:
    return MetaoptError(
        f"static-interval detection found {found} of at least {min_length} samples, but {min_intervals} are "
        f"needed (s_init = {s_init:.4g} from the first t_init = {t_init:g} s). Try a larger k (up to 10) if "
        "the poses are short or noisy, a smaller t_init if the initial still period is shorter than that, "
        "or record more static poses"
    )


def detect_static(
    t: ArrayLike,
    acc: ArrayLike,
    *,
    t_init: float = 50.0,
    window: int = 101,
    k: float = 6.0,
    min_length: int = 100,
    min_intervals: int = 12,
) -> StaticIntervals:
    """Static intervals of an accelerometer recording (Tedaldi et al. 2014, Sec. IV-A).

    Parameters
    ----------
    t : (N,) array
        Sample times, s.
    acc : (N, 3) array
        Accelerometer samples (raw counts or SI; only variances are compared).
    t_init : float
        Length of the initial still period, s.
    window : int
        Odd length of the centred variance window, samples.
    k : float
        Threshold multiplier: static where ``s(t) < k * s_init``.
    min_length, min_intervals : int
        Shortest interval kept (samples) and fewest intervals accepted.

    Raises
    ------
    MetaoptError
        Fewer than ``min_intervals`` intervals, naming how many were found, ``k`` and ``s_init``.
    """
    tt, x = _check_inputs(t, acc, t_init, window)
    s_init = initial_variance_norm(tt, x, t_init)
    if s_init == 0:
        raise MetaoptError("the accelerometer does not vary over the initial still period (noise-free data?)")
    found = _intervals(rolling_variance_norm(x, window), s_init, k, min_length)
    if len(found) < min_intervals:
        raise _too_few(f"{len(found)} static interval(s) with k = {k:g}", s_init, t_init, min_intervals, min_length)
    return found


def detect_static_sweep(
    t: ArrayLike, acc: ArrayLike, ks: Iterable[float] = range(2, 11), **kw: Any
) -> list[StaticIntervals]:
    """:func:`detect_static` for every ``k`` in ``ks`` that gives at least ``min_intervals`` intervals.

    The variance is computed once. Which ``k`` is best is the calibration's decision: fit each
    and compare costs normalised by the number of residuals (``docs/IMU.md`` section 4).
    Raises when no ``k`` gives enough intervals, listing the count for each.
    """
    t_init = float(kw.pop("t_init", 50.0))
    window = int(kw.pop("window", 101))
    min_length = int(kw.pop("min_length", 100))
    min_intervals = int(kw.pop("min_intervals", 12))
    if kw:
        raise TypeError(f"detect_static_sweep() got unexpected keyword argument(s) {sorted(kw)}")
    tt, x = _check_inputs(t, acc, t_init, window)
    s_init = initial_variance_norm(tt, x, t_init)
    if s_init == 0:
        raise MetaoptError("the accelerometer does not vary over the initial still period (noise-free data?)")
    s = rolling_variance_norm(x, window)
    all_found = [_intervals(s, s_init, float(k), min_length) for k in ks]
    if not all_found:
        raise MetaoptError("ks is empty: give the threshold multipliers to try, e.g. range(2, 11)")
    good = [f for f in all_found if len(f) >= min_intervals]
    if not good:
        counts = ", ".join(f"k={f.k:g}: {len(f)}" for f in all_found)
        raise _too_few(f"too few static intervals for every k ({counts})", s_init, t_init, min_intervals, min_length)
    return good
