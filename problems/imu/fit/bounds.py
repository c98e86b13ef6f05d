"""Search boxes of the IMU problems: from the data, or the paper's magnitudes.

The seed paper prints no search box. ``"data"`` boxes are derived from the recording
(any sensor, raw counts or SI); ``"paper"`` boxes surround the magnitudes of the paper's
Tables 2 and 3 (biases about 31400-33700 counts, accelerometer scale about 0.006, gyro
scale about 0.0002).
"""

from __future__ import annotations

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray

MISALIGNMENT_HALF_WIDTH = 0.05  # "data" bounds: accelerometer misalignments in [-0.05, 0.05]
SCALE_FACTOR_RANGE = (0.5, 1.5)  # "data" bounds: scales in this multiple of the nominal value
# The gravity methods' misalignments also absorb the gyro-to-accelerometer rotation: on the
# shared Xsens recording one of them is -0.053 (about 3 degrees), outside the accelerometer's +-0.05.
GYRO_MISALIGNMENT_HALF_WIDTH = 0.1

PAPER_BIAS = (30000.0, 35000.0)
PAPER_ACC_SCALE = (0.001, 0.01)
PAPER_GYRO_SCALE = (2e-5, 2e-3)
PAPER_MISALIGNMENT = 0.1


def data_bounds(Y: FloatArray, gravity: float, d: int) -> tuple[FloatArray, FloatArray]:
    """The "data" box for ``d`` (9 or 12) accelerometer parameters from samples ``Y`` (N, 3) in raw units.

    Bias of each axis inside the observed range of that axis; scale in
    ``SCALE_FACTOR_RANGE`` times the nominal ``2 G / (max - min)`` (an axis pointing up and
    down spans ``2 G``, ``G`` the local ``gravity``); misalignments in
    ``+-MISALIGNMENT_HALF_WIDTH``. Works on raw counts of any sensor and on SI data alike.
    """
    lo, hi = Y.min(axis=0), Y.max(axis=0)
    span = hi - lo
    if np.any(span <= 0):
        raise MetaoptError("an accelerometer axis is constant over the samples used; the data cannot calibrate it")
    s0 = 2.0 * gravity / span
    m = d - 6
    lower = np.concatenate([lo, SCALE_FACTOR_RANGE[0] * s0, np.full(m, -MISALIGNMENT_HALF_WIDTH)])
    upper = np.concatenate([hi, SCALE_FACTOR_RANGE[1] * s0, np.full(m, MISALIGNMENT_HALF_WIDTH)])
    return lower, upper


def paper_bounds(d: int, scale: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    """The "paper" preset box for ``d`` parameters (see the module constants)."""
    m = d - 6
    lower = np.concatenate([np.full(3, PAPER_BIAS[0]), np.full(3, scale[0]), np.full(m, -PAPER_MISALIGNMENT)])
    upper = np.concatenate([np.full(3, PAPER_BIAS[1]), np.full(3, scale[1]), np.full(m, PAPER_MISALIGNMENT)])
    return lower, upper


__all__ = [
    "GYRO_MISALIGNMENT_HALF_WIDTH",
    "MISALIGNMENT_HALF_WIDTH",
    "PAPER_ACC_SCALE",
    "PAPER_GYRO_SCALE",
    "SCALE_FACTOR_RANGE",
    "data_bounds",
    "paper_bounds",
]
