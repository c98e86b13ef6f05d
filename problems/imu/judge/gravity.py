"""The gravity's own uncertainty in the accelerometer's scales: they are proportional to 1/g.

The fit makes ``||K (y - b)|| = g``, so a gravity wrong by ``dg`` gives a ``K`` wrong by the
factor ``1 + dg/g``: every scale ``s_i`` moves by ``s_i dg/g``, together (fully correlated),
and the biases and misalignments not at all. :func:`with_gravity_sd` adds that covariance,
``(s sd_g / g)(s sd_g / g)^T`` on the scales, to the uncertainty from the recording
(docs/IMU.md section 11); the gravity's sd comes from how it was given
(:func:`problems.imu.data.dataset.gravity_uncertainty`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from problems.imu.judge.verdict import Uncertainty, correlation

SCALE_NAMES = ("s_x", "s_y", "s_z")


def with_gravity_sd(unc: Uncertainty, gravity: float, gravity_sd: float, source: str) -> Uncertainty:
    """``unc`` with the gravity's sd propagated into the scales (unchanged when ``gravity_sd`` is 0)."""
    if not gravity_sd > 0:
        return dataclasses.replace(unc, method=f"{unc.method}; gravity {gravity:.6g} m/s^2 {source}")
    v = np.zeros(len(unc.names))
    for i, name in enumerate(unc.names):
        if name in SCALE_NAMES:
            v[i] = unc.values[i] * gravity_sd / gravity
    sd, corr = correlation(unc.cov + np.outer(v, v))
    method = (
        f"{unc.method}; plus the gravity's sd {gravity_sd:g} m/s^2 ({source}) in the scales, which are proportional "
        f"to 1/g (relative sd {gravity_sd / gravity:.2e}, fully correlated between the axes)"
    )
    return dataclasses.replace(unc, sd=sd, correlation=corr, method=method)


__all__ = ["SCALE_NAMES", "with_gravity_sd"]
