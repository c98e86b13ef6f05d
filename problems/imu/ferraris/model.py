"""imucal's Ferraris model of a triad, with named parameters, vectorised over candidates.

Ferraris, Grimaldi and Parvis (1995) as imucal writes it (``FerrarisCalibrationInfo``)::

    accelerometer:  a = R_a^-1 K_a^-1 (y_a - b_a)
    gyroscope:      w = R_g^-1 K_g^-1 (y_g - b_g - K_ga a)

``K`` diagonal (the scales, raw units per output unit, imucal's "scaling"), ``R`` a matrix
with unit rows (the misalignment: row ``i`` is the direction, in the body frame, along which
raw axis ``i`` measures), ``b`` the bias in raw units and ``K_ga`` (imucal's "acceleration
influence", the gyroscope's g-dependency: raw gyro units per m/s^2). So ``M = K R`` maps the
true quantity to the raw one, ``y = M a + b``.

Parameters of one triad (:data:`ACC_NAMES`): ``b_x, b_y, b_z``, ``k_x, k_y, k_z`` (the
diagonal of ``K``), ``r_xy, r_xz, r_yx, r_yz, r_zx, r_zy`` (``R[i, j]`` off the diagonal;
``R[i, i] = sqrt(1 - sum_j R[i, j]^2) > 0``, so each row is a unit vector); the gyroscope
(:data:`GYR_NAMES`) adds ``G_xx ... G_zz`` (``K_ga[i, j]``: gyro axis ``i`` per m/s^2 along
``j``). The names carry an ``acc_`` or ``gyr_`` prefix in the problem's joint vector.
"""

from __future__ import annotations

import numpy as np

from metaopt.space import FloatArray

AXES = "xyz"
TRIAD_NAMES = (
    *(f"b_{a}" for a in AXES),
    *(f"k_{a}" for a in AXES),
    *(f"r_{AXES[i]}{AXES[j]}" for i in range(3) for j in range(3) if i != j),
)
G_NAMES = tuple(f"G_{AXES[i]}{AXES[j]}" for i in range(3) for j in range(3))
ACC_NAMES = tuple(f"acc_{n}" for n in TRIAD_NAMES)
GYR_NAMES = tuple(f"gyr_{n}" for n in TRIAD_NAMES + G_NAMES)
_OFF = [(i, j) for i in range(3) for j in range(3) if i != j]


def triad_matrices(P: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(b (n, 3), k (n, 3), R (n, 3, 3))`` of triad parameters ``P`` (n, 12) in :data:`TRIAD_NAMES` order."""
    P = np.asarray(P, dtype=float)
    R = np.zeros((P.shape[0], 3, 3))
    for c, (i, j) in enumerate(_OFF):
        R[:, i, j] = P[:, 6 + c]
    off = np.einsum("nij,nij->ni", R, R)
    idx = np.arange(3)
    R[:, idx, idx] = np.sqrt(np.maximum(1.0 - off, 1e-12))
    return P[:, 0:3], P[:, 3:6], R


def forward_matrix(P: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``M = K R`` (n, 3, 3), raw per output unit, and ``b`` (n, 3) of triad parameters ``P`` (n, >= 12)."""
    b, k, R = triad_matrices(P[:, :12])
    return k[:, :, None] * R, b


def calibration_matrix(P: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The project's ``calibrated = K (raw - b)`` form: ``K = M^-1 = R^-1 K^-1`` (n, 3, 3) and ``b`` (n, 3)."""
    M, b = forward_matrix(P)
    return np.asarray(np.linalg.inv(M), dtype=float), b


def g_matrix(P: FloatArray) -> FloatArray:
    """The gyroscope's ``K_ga`` (n, 3, 3) from its parameters ``P`` (n, 21)."""
    return np.asarray(P[:, 12:21], dtype=float).reshape(-1, 3, 3)


def parameters_of(M: FloatArray, b: FloatArray, G: FloatArray | None = None) -> FloatArray:
    """The named parameters (12, or 21 with ``G``) of one forward matrix ``M = K R`` (3, 3) and bias ``b``.

    ``K`` is the norm of each row of ``M`` (imucal's Eq. 23 and 12), ``R`` the rows made unit; a
    row whose diagonal entry is negative (an axis read reversed) has no such parameters.
    """
    M = np.asarray(M, dtype=float)
    k = np.linalg.norm(M, axis=1)
    R = M / k[:, None]
    off = [R[i, j] for i, j in _OFF]
    out = [*np.asarray(b, dtype=float).tolist(), *k.tolist(), *off]
    if G is not None:
        out += np.asarray(G, dtype=float).ravel().tolist()
    return np.asarray(out, dtype=float)


__all__ = [
    "ACC_NAMES",
    "GYR_NAMES",
    "G_NAMES",
    "TRIAD_NAMES",
    "calibration_matrix",
    "forward_matrix",
    "g_matrix",
    "parameters_of",
    "triad_matrices",
]
