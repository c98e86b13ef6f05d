"""A recording made of some of another recording's poses: what a user who held fewer poses would have.

:func:`keep_poses` keeps the initial still period and the chosen static intervals (with a margin
of static samples either side), joined end to end at the recording's rate. The joins are steps
in the signal, so the static-interval detector (docs/IMU.md section 4) finds each kept pose again
and nothing between them. Used to measure what pose coverage costs (``benchmarks/bench_imu_coverage.py``,
``tests/test_imu_coverage.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from metaopt.errors import MetaoptError
from problems.imu.data.recording import ImuRecording
from problems.imu.data.static import StaticIntervals

MARGIN = 40  # static samples kept either side of a detected interval (the detector trims window // 2 = 50)


def keep_poses(rec: ImuRecording, static: StaticIntervals, keep: Sequence[int], t_init: float = 50.0) -> ImuRecording:
    """The still period (the first ``t_init`` seconds, or the first interval if longer) and the static
    intervals ``keep`` (indices >= 1) of ``rec``: the noise of ``t < t0 + t_init`` is the full recording's."""
    return kept_poses(rec, static, keep, t_init)[0]


def kept_poses(
    rec: ImuRecording, static: StaticIntervals, keep: Sequence[int], t_init: float = 50.0
) -> tuple[ImuRecording, StaticIntervals]:
    """:func:`keep_poses` and where the kept intervals lie in it (the original detection, not a new one)."""
    idx = sorted({int(k) for k in keep if int(k) != 0})
    if any(k < 1 or k >= len(static) for k in idx):
        raise MetaoptError(f"keep_poses: interval indices must lie in 1..{len(static) - 1}")
    n = rec.n_samples
    n_init = int(np.searchsorted(rec.t, rec.t[0] + float(t_init), side="left"))
    first = max(int(static.stops[0]), n_init)
    pieces = [np.arange(0, first)]
    starts, stops = [int(static.starts[0])], [int(static.stops[0])]
    offset = first
    for k in idx:
        lo = max(int(static.starts[k]) - MARGIN, int(static.stops[k - 1]), first if k == idx[0] else 0)
        hi = min(int(static.stops[k]) + MARGIN, int(static.starts[k + 1]) if k + 1 < len(static) else n)
        pieces.append(np.arange(lo, hi))
        starts.append(offset + int(static.starts[k]) - lo)
        stops.append(offset + int(static.stops[k]) - lo)
        offset += hi - lo
    rows = np.concatenate(pieces)
    t = rec.t[0] + np.arange(rows.size) / rec.rate
    t[first:] += 0.5 / rec.rate  # past t0 + t_init for sure: the still period is the original's, not one sample more
    gyro = None if rec.gyro is None else np.asarray(rec.gyro)[rows]
    sub = ImuRecording(
        t=t,
        acc=np.asarray(rec.acc)[rows],
        gyro=gyro,
        acc_units=rec.acc_units,
        gyro_units=rec.gyro_units,
        source=f"{rec.source} (poses {','.join(map(str, idx))})",
    )
    intervals = StaticIntervals(np.array(starts), np.array(stops), static.k, static.s_init)
    return sub, intervals


__all__ = ["MARGIN", "keep_poses", "kept_poses"]
