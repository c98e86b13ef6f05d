"""Rigid-body kinematics of the gyroscope calibration: quaternions, RK4 propagation, motions.

The gravity-direction method (Tedaldi, Pretto, Menegatti, ICRA 2014; docs/IMU.md section 3)
integrates the calibrated rate ``omega = K (y - b)`` over each motion between two static
intervals and compares the rotated gravity direction with the next one. This module holds
that integration, vectorised over candidates and steps, and nothing about optimisation, so
the Cramer-Rao code (:mod:`problems.imu.crb`), the ``apply`` tool and the problem share it.

Vectorisation: the RK4 step of ``q' = q (x) (0, omega)/2`` is linear in ``q``, so
``q_{l+1} = q_l (x) Phi_l`` with ``Phi_l`` the step started from the identity. All steps of
all transitions and candidates are computed at once, then multiplied in order by a
pairwise tree (``log2`` of the longest motion rounds), no loop over candidates or samples.
"""

from __future__ import annotations

import numpy as np

from metaopt.space import FloatArray

_CHUNK_STEPS = 100_000  # candidates x steps per chunk: cache-sized arrays bound the memory of a batch


# -- quaternion kernels (Hamilton convention, q = (w, x, y, z), component-first arrays (4, ...)) ----
# Component-first so every arithmetic operation runs on contiguous (...) arrays.
def quat_multiply(p: FloatArray, q: FloatArray) -> FloatArray:
    """Hamilton product ``p (x) q`` of quaternion arrays (4, ...)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ]
    )


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    return np.stack([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])


def rk4_step_propagators(w0: FloatArray, w1: FloatArray, dt: FloatArray) -> FloatArray:
    """RK4 steps ``Phi`` (4, ...) of ``q' = q (x) (0, omega)/2`` started from the identity.

    ``w0``, ``w1`` (3, ...): body rates (rad/s) at the start and end of each step, linearly
    interpolated (midpoint ``m = (w0 + w1)/2``); ``dt`` (...) step lengths in s. The equation
    is linear in ``q``, so the RK4 step from any ``q`` is ``q (x) Phi``. ``dt = 0`` gives the
    identity. The four stages from the identity, written with dot and cross products
    (``(s, v) (x) (0, w) = (-v.w, s w + v x w)``, ``a = w0``, ``c = w1``, ``h = dt``)::

        k1 = (0, a/2)
        k2 = (-(h/8) a.m, m/2 + (h/8) a x m)
        k3 = (-(h/8) |m|^2, s3 m/2 + (h^2/32) (a x m) x m),    s3 = 1 - (h^2/16) a.m
        p4 = 1 + h k3 = (s4, v4);  k4 = (-v4.c / 2, (s4 c + v4 x c) / 2)
        Phi = 1 + (h/6) (k1 + 2 k2 + 2 k3 + k4)
    """
    h = np.asarray(dt, dtype=float)
    a, c = w0, w1
    m = 0.5 * (a + c)
    am, mm = _dot(a, m), _dot(m, m)
    axm = _cross(a, m)
    axm_m = _cross(axm, m)
    h2 = h * h
    s3 = 1.0 - (h2 / 16.0) * am
    s4 = 1.0 - (h2 / 8.0) * mm
    v4 = (0.5 * h * s3) * m + (h2 * h / 32.0) * axm_m
    scalar = (h / 6.0) * (-(h / 4.0) * (am + mm) - 0.5 * _dot(v4, c))
    vector = (h / 6.0) * (0.5 * a + m + (h / 4.0) * axm + s3 * m + (h2 / 16.0) * axm_m + 0.5 * (s4 * c + _cross(v4, c)))
    return np.concatenate([(1.0 + scalar)[None], vector])


def chain_product(Phi: FloatArray) -> FloatArray:
    """Ordered product ``Phi_0 (x) Phi_1 (x) ... (x) Phi_{L-1}`` over the last axis of (4, ..., L), normalised.

    Pairwise tree: ``ceil(log2 L)`` rounds of vectorised products (padding with the identity).
    Normalising once at the end equals renormalising after every step (a scalar factor).
    """
    P = np.asarray(Phi, dtype=float)
    while P.shape[-1] > 1:
        if P.shape[-1] % 2:
            pad = np.zeros((*P.shape[:-1], 1))
            pad[0] = 1.0
            P = np.concatenate([P, pad], axis=-1)
        P = quat_multiply(P[..., 0::2], P[..., 1::2])
        P = P / np.sqrt(np.sum(P * P, axis=0))  # keeps magnitudes near 1 along the tree
    return P[..., 0]


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrices (..., 3, 3) of unit quaternions (4, ...): ``v_start = R v_body``."""
    w, x, y, z = q
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )


def direction_residual_degrees(e: FloatArray) -> FloatArray:
    """Angle in degrees between ``R^T u_k`` and ``u_k+1`` from residuals ``e`` (..., 3) of unit vectors."""
    chord = np.linalg.norm(e, axis=-1)
    return np.degrees(2.0 * np.arcsin(np.clip(chord / 2.0, 0.0, 1.0)))


class Motions:
    """The integration steps of every transition between consecutive static intervals.

    Transition ``p`` runs from the last sample of interval ``p`` to the first sample of
    interval ``p + 1``: steps ``j -> j + 1`` for ``j`` in ``[stops[p] - 1, starts[p+1] - 1]``.
    Steps are stored flat (``start``, ``end``, ``dt``: (M,)) with their padded positions
    (``row``, ``col``) in a (P, L) layout, ``L`` the longest transition.
    """

    def __init__(self, t: FloatArray, starts: np.ndarray, stops: np.ndarray) -> None:
        self._args = (t, starts, stops)
        first = stops[:-1] - 1
        last = starts[1:]
        counts = last - first
        self.n = int(counts.size)
        self.length = int(counts.max())
        self.row = np.repeat(np.arange(self.n), counts)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.col = np.arange(int(counts.sum())) - np.repeat(offsets, counts)
        self.start = first[self.row] + self.col
        self.end = self.start + 1
        self.dt = np.asarray(t, dtype=float)[self.end] - np.asarray(t, dtype=float)[self.start]

    def first(self, count: int) -> Motions:
        """The first ``count`` transitions only (a cheaper cost for coarse scans)."""
        t, starts, stops = self._args
        return Motions(t, starts[: count + 1], stops[: count + 1])

    def rotations(self, K: FloatArray, b: FloatArray, gyro: FloatArray) -> FloatArray:
        """Rotations ``R_k`` (n, P, 3, 3) of every candidate ``K`` (n, 3, 3), bias ``b`` (n, 3) over every motion."""
        n = K.shape[0]
        out = np.empty((n, self.n, 3, 3))
        y0, y1 = gyro[self.start].T, gyro[self.end].T  # (3, M)
        step = max(1, _CHUNK_STEPS // max(1, self.start.size))
        for c0 in range(0, n, step):  # chunks of candidates bound the memory, all vectorised inside
            Kc, bc = K[c0 : c0 + step], b[c0 : c0 + step]
            Kb = np.einsum("nij,nj->ni", Kc, bc)[:, :, None]
            w0 = np.moveaxis(Kc @ y0 - Kb, 1, 0)  # (3, n, M), each component contiguous
            w1 = np.moveaxis(Kc @ y1 - Kb, 1, 0)
            phi = rk4_step_propagators(
                np.ascontiguousarray(w0), np.ascontiguousarray(w1), np.broadcast_to(self.dt, w0.shape[1:])
            )
            padded = np.zeros((4, Kc.shape[0], self.n, self.length))
            padded[0] = 1.0
            padded[:, :, self.row, self.col] = phi
            out[c0 : c0 + step] = quat_to_matrix(chain_product(padded))
        return out


def gravity_residuals(R: FloatArray, u: FloatArray) -> FloatArray:
    """``e_k = R_k^T u_k - u_k+1`` (n, P, 3) from rotations ``R`` (n, P, 3, 3) and directions ``u`` (P+1, 3)."""
    return np.einsum("npji,pj->npi", R, u[:-1]) - u[None, 1:]


__all__ = [
    "Motions",
    "chain_product",
    "direction_residual_degrees",
    "gravity_residuals",
    "quat_multiply",
    "quat_to_matrix",
    "rk4_step_propagators",
]
