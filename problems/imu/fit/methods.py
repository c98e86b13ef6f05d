"""The gyroscope methods of ``imu_gyro`` as small strategies: paper, gravity, gravity_bias, gravity_gsens.

* ``paper``: the seed paper's Earth-rate fitness (Eq. 11-15), 12 parameters; degenerate for
  MEMS gyros (docs/IMU.md section 3).
* ``gravity``: gravity directions between static poses (Tedaldi et al. 2014), 9 parameters;
  the bias is the mean of the initial still period.
* ``gravity_bias``: the same with the bias fitted, 12 parameters.
* ``gravity_gsens``: ``gravity`` with a g-sensitivity matrix ``G`` (raw gyro units per m/s^2):
  the bias is ``b0 + G (a(t) - a0)``, ``a(t)`` the calibrated specific force, ``a0`` its
  still-period mean, so the still period keeps its mean; 18 parameters (docs/IMU.md section 14).

``ImuGyro`` looks its method up once from the option's string (:func:`gyro_method`) and asks
the object which reference it fits and which parameters are free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from metaopt.errors import check_choice
from metaopt.space import FloatArray
from problems.imu.model.triad import PAPER12_NAMES

GRAVITY_NAMES = PAPER12_NAMES[3:]  # the gravity method's 9: scales and misalignments
G_NAMES = tuple(f"G_{i}{j}" for i in "xyz" for j in "xyz")  # G[i, j]: gyro axis i per specific-force axis j


@dataclass(frozen=True)
class GyroMethod:
    """What a gyro method fits against and which of the paper's 12 parameters it frees.

    Attributes
    ----------
    name : str
        The option value (``problem.method=...``).
    earth_rate : bool
        The paper's Earth-rate norm fitness (degenerate); else gravity directions between poses.
    fits_bias : bool
        The bias is a parameter; else it is the still-period mean and the parameters are the last 9.
    g_sensitivity : bool
        The 9 entries of ``G`` (row-major, :data:`G_NAMES`) follow the 9 of ``gravity``.
    """

    name: str
    earth_rate: bool
    fits_bias: bool
    g_sensitivity: bool = False

    @property
    def names(self) -> tuple[str, ...]:
        if self.g_sensitivity:
            return GRAVITY_NAMES + G_NAMES
        return PAPER12_NAMES if self.fits_bias else GRAVITY_NAMES

    def g_matrix(self, X: FloatArray) -> FloatArray | None:
        """The g-sensitivity matrices (n, 3, 3) of candidates ``X`` (n, d), or None for a method without."""
        if not self.g_sensitivity:
            return None
        return np.asarray(X[:, 9:18], dtype=float).reshape(-1, 3, 3)

    @property
    def calibration_model(self) -> str:
        """The ``model`` of the calibration file's gyroscope section."""
        return "paper12" if self.earth_rate else self.name

    def params12(self, X: FloatArray, bias0: FloatArray) -> FloatArray:
        """The paper's 12 parameters (n, 12) of candidates ``X`` (n, d), the still-period bias ``bias0`` filled in."""
        if self.fits_bias:
            return X
        return np.concatenate([np.broadcast_to(bias0, (X.shape[0], 3)), X[:, :9]], axis=1)

    def free(self, x12: FloatArray) -> FloatArray:
        """The fitted part of a 12-parameter vector (12,) or box edge: all of it, or the last 9."""
        return x12 if self.fits_bias else x12[3:]


GYRO_METHODS = {
    m.name: m
    for m in (
        GyroMethod("paper", earth_rate=True, fits_bias=True),
        GyroMethod("gravity", earth_rate=False, fits_bias=False),
        GyroMethod("gravity_bias", earth_rate=False, fits_bias=True),
        GyroMethod("gravity_gsens", earth_rate=False, fits_bias=False, g_sensitivity=True),
    )
}


def gyro_method(name: str) -> GyroMethod:
    """The method called ``name``; another value is one line naming the choices."""
    return GYRO_METHODS[check_choice("method", name, tuple(GYRO_METHODS))]


__all__ = ["GRAVITY_NAMES", "GYRO_METHODS", "G_NAMES", "GyroMethod", "gyro_method"]
