"""The gyroscope methods of ``imu_gyro`` as small strategies: ``paper``, ``gravity``, ``gravity_bias``.

* ``paper``: the seed paper's Earth-rate fitness (Eq. 11-15), 12 parameters; degenerate for
  MEMS gyros (docs/IMU.md section 3).
* ``gravity``: gravity directions between static poses (Tedaldi et al. 2014), 9 parameters;
  the bias is the mean of the initial still period.
* ``gravity_bias``: the same with the bias fitted, 12 parameters.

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
    """

    name: str
    earth_rate: bool
    fits_bias: bool

    @property
    def names(self) -> tuple[str, ...]:
        return PAPER12_NAMES if self.fits_bias else GRAVITY_NAMES

    @property
    def calibration_model(self) -> str:
        """The ``model`` of the calibration file's gyroscope section."""
        return "paper12" if self.earth_rate else self.name

    def params12(self, X: FloatArray, bias0: FloatArray) -> FloatArray:
        """The paper's 12 parameters (n, 12) of candidates ``X`` (n, d), the still-period bias ``bias0`` filled in."""
        if self.fits_bias:
            return X
        return np.concatenate([np.broadcast_to(bias0, (X.shape[0], 3)), X], axis=1)

    def free(self, x12: FloatArray) -> FloatArray:
        """The fitted part of a 12-parameter vector (12,) or box edge: all of it, or the last 9."""
        return x12 if self.fits_bias else x12[3:]


GYRO_METHODS = {
    m.name: m
    for m in (
        GyroMethod("paper", earth_rate=True, fits_bias=True),
        GyroMethod("gravity", earth_rate=False, fits_bias=False),
        GyroMethod("gravity_bias", earth_rate=False, fits_bias=True),
    )
}


def gyro_method(name: str) -> GyroMethod:
    """The method called ``name``; another value is one line naming the choices."""
    return GYRO_METHODS[check_choice("method", name, tuple(GYRO_METHODS))]


__all__ = ["GRAVITY_NAMES", "GYRO_METHODS", "GyroMethod", "gyro_method"]
