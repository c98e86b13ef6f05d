"""Rigid-body kinematics of the gyroscope calibration: quaternions, RK4 propagation, motions.

The gravity-direction method (Tedaldi, Pretto, Menegatti, ICRA 2014; docs/IMU.md section 3)
integrates the calibrated rate ``omega = K (y - b)`` over each motion between two static
intervals and compares the rotated gravity direction with the next one. This module holds
that integration, vectorised over candidates and steps, and nothing about optimisation, so
the Cramer-Rao code (:mod:`problems.imu.judge.crb`), the ``apply`` tool and the problem share it.

Vectorisation: the RK4 step of ``q' = q (x) (0, omega)/2`` is linear in ``q``, so
``q_{l+1} = q_l (x) Phi_l`` with ``Phi_l`` the step started from the identity. All steps of
all transitions and candidates are computed at once, then multiplied in order by a
pairwise tree (``log2`` of the longest motion rounds), no loop over candidates or samples.
"""

from __future__ import annotations

import numpy as np

from metaopt.space import FloatArray

_CHUNK_STEPS = 16_384  # candidates x steps per chunk of Motions.rotations: cache-sized buffers, reused
_BLOCK = 16  # steps multiplied on the flat layout before the padded tree (a power of 2)
_LEVELS = 4  # log2(_BLOCK)
_SYM = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))  # the 6 entries of a symmetric 3 x 3 matrix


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
    identity. With pure quaternions ``A = (0, a)/2``, ``M = (0, m)/2``, ``C = (0, c)/2``
    (``a = w0``, ``c = w1``, ``h = dt``) the four stages from the identity are ``k1 = A``,
    ``k2 = (1 + h A/2) M``, ``k3 = (1 + h k2/2) M``, ``k4 = (1 + h k3) C``; since
    ``M M = -|m|^2/4``, ``A + C = 2 M`` and ``a x m = m x c = (a x c)/2``, their sum
    ``Phi = 1 + (h/6) (k1 + 2 k2 + 2 k3 + k4)`` is, with ``s = a + c`` and ``x = a x c``::

        Phi = (1 - (h^2/32) |s|^2 + (h^4/1536) |s|^2 (a.c),
               (h/4 - (h^3/384) |s|^2) s + (h^2/24 - (h^4/1536) |s|^2) x)

    (39 arithmetic operations a step instead of about 100 for the stages one by one).
    """
    h = np.asarray(dt, dtype=float)
    a, c = w0, w1
    s = a + c
    x = _cross(a, c)
    ss, ac = _dot(s, s), _dot(a, c)
    h2 = h * h
    scalar = 1.0 - (h2 / 32.0) * ss + (h2 * h2 / 1536.0) * ss * ac
    alpha = h / 4.0 - (h2 * h / 384.0) * ss
    beta = h2 / 24.0 - (h2 * h2 / 1536.0) * ss
    return np.concatenate([scalar[None], alpha * s + beta * x])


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


class _Workspace:
    """Reused buffers of one chunk shape (``nc`` candidates, ``L`` steps) of :meth:`Motions.rotations`."""

    def __init__(self, nc: int, L: int, levels: int) -> None:
        self.W = np.empty((nc, 3, L + 1))  # rates at the L + 1 nodes
        self.S = np.empty((3, nc, L))  # s = a + c, then the vector part
        self.X = np.empty((3, nc, L))  # x = a x c
        self.SS = np.empty((nc, L))
        self.AC = np.empty((nc, L))
        self.T = np.empty((nc, L))
        self.phi = np.empty((4, nc, L))
        self.SV = np.empty((nc, 3, L))  # s and x of the shared-bias path (candidate-first, from matmuls)
        self.XV = np.empty((nc, 3, L))
        self.levels = [np.empty((4, nc, L >> (k + 1))) for k in range(levels)]
        self.tmp = [np.empty((nc, L >> (k + 1))) for k in range(levels)]


def _quat_multiply_into(p: FloatArray, q: FloatArray, out: FloatArray, tmp: FloatArray) -> None:
    """``out = p (x) q`` for quaternion arrays (4, ...) without new arrays (``tmp``: one component's shape)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    terms = (
        ((pw, qw, 1.0), (px, qx, -1.0), (py, qy, -1.0), (pz, qz, -1.0)),
        ((pw, qx, 1.0), (px, qw, 1.0), (py, qz, 1.0), (pz, qy, -1.0)),
        ((pw, qy, 1.0), (px, qz, -1.0), (py, qw, 1.0), (pz, qx, 1.0)),
        ((pw, qz, 1.0), (px, qy, 1.0), (py, qx, -1.0), (pz, qw, 1.0)),
    )
    for o, row in zip(out, terms, strict=True):
        np.multiply(row[0][0], row[0][1], out=o)
        for u, v, sign in row[1:]:
            np.multiply(u, v, out=tmp)
            (np.add if sign > 0 else np.subtract)(o, tmp, out=o)


class Motions:
    """The integration steps of every transition between consecutive static intervals.

    Transition ``p`` runs from the last sample of interval ``p`` to the first sample of
    interval ``p + 1``: steps ``j -> j + 1`` for ``j`` in ``[stops[p] - 1, starts[p+1] - 1]``.
    Steps are stored flat (``start``, ``end``, ``dt``: (M,)) with their padded positions
    (``row``, ``col``) in a (P, L) layout, ``L`` the longest transition.

    :meth:`rotations` uses a blocked layout instead: each transition's ``c`` steps padded
    with identity steps (``dt = 0``) to a multiple of ``_BLOCK`` (at least ``c + 1``, so the
    step from a transition's last node to the next transition's first is padding); the
    rates at consecutive nodes are then two views of one array, the first ``log2 _BLOCK``
    rounds of the ordered product run on the flat layout in cache-sized chunks with
    buffers kept between calls, and only the block products (1/16 of the steps) go to the
    padded (P, L) tree.
    """

    def __init__(self, t: FloatArray, starts: np.ndarray, stops: np.ndarray) -> None:
        self._args = (t, starts, stops)
        t = np.asarray(t, dtype=float)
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
        self.dt = t[self.end] - t[self.start]
        # blocked layout of rotations()
        B = _BLOCK
        blocks = (counts + B) // B  # blocks * B >= counts + 1
        nodes = blocks * B
        row = np.repeat(np.arange(self.n), nodes)
        i = np.arange(int(nodes.sum())) - np.repeat(np.concatenate([[0], np.cumsum(nodes)[:-1]]), nodes)
        node = first[row] + np.minimum(i, counts[row])
        self._node = np.append(node, node[-1])  # (Mp + 1,) sample index of every node
        h = np.where(i < counts[row], np.diff(t[self._node]), 0.0)  # padding steps: dt = 0, the identity
        h2 = h * h
        self._coef = (h2 / 32.0, h2 * h2 / 1536.0, h / 4.0, h2 * h / 384.0, h2 / 24.0)
        self._block_row = np.repeat(np.arange(self.n), blocks)
        self._block_col = np.arange(int(blocks.sum())) - np.repeat(
            np.concatenate([[0], np.cumsum(blocks)[:-1]]), blocks
        )
        self._blocks = 1 << int(np.ceil(np.log2(int(blocks.max()))))  # columns of the padded tree: a power of 2
        self._workspaces: dict[tuple[int, int], _Workspace] = {}

    def first(self, count: int) -> Motions:
        """The first ``count`` transitions only (a cheaper cost for coarse scans)."""
        t, starts, stops = self._args
        return Motions(t, starts[: count + 1], stops[: count + 1])

    def _workspace(self, nc: int, L: int) -> _Workspace:
        ws = self._workspaces.get((nc, L))
        if ws is None:
            if len(self._workspaces) > 8:  # a few chunk shapes recur (1 candidate, a stencil, a scan)
                self._workspaces.clear()
            ws = self._workspaces[(nc, L)] = _Workspace(nc, L, _LEVELS)
        return ws

    def _sums_from_rates(self, W: FloatArray, ws: _Workspace) -> tuple[list[FloatArray], list[FloatArray]]:
        """``s = a + c``, ``x = a x c`` (3 arrays (nc, L) each) into ``ws.S``, ``ws.X``, and ``|s|^2``, ``a.c`` into
        ``ws.SS``, ``ws.AC``, from the rates ``W`` (nc, 3, L + 1) at a chunk's nodes."""
        a, c = W[:, :, :-1], W[:, :, 1:]
        S, X, SS, AC, T = ws.S, ws.X, ws.SS, ws.AC, ws.T
        for i in range(3):
            np.add(a[:, i], c[:, i], out=S[i])
        for i, (j, k) in enumerate(((1, 2), (2, 0), (0, 1))):
            np.multiply(a[:, j], c[:, k], out=X[i])
            np.multiply(a[:, k], c[:, j], out=T)
            np.subtract(X[i], T, out=X[i])
        np.multiply(S[0], S[0], out=SS)
        np.multiply(a[:, 0], c[:, 0], out=AC)
        for i in (1, 2):
            np.multiply(S[i], S[i], out=T)
            np.add(SS, T, out=SS)
            np.multiply(a[:, i], c[:, i], out=T)
            np.add(AC, T, out=AC)
        return list(S), list(X)

    def _block_products(self, S: list[FloatArray], X: list[FloatArray], j0: int, j1: int, ws: _Workspace) -> FloatArray:
        """Products (4, nc, L / _BLOCK) of the RK4 steps ``j0 .. j1`` from their sums (``s``, ``x`` and, in ``ws.SS``,
        ``ws.AC``, ``|s|^2`` and ``a.c``)."""
        k2, k4, k1, k3, kb = (k[j0:j1] for k in self._coef)
        SS, AC, T, out = ws.SS, ws.AC, ws.T, ws.phi
        # scalar part 1 - |s|^2 (h^2/32 - (h^4/1536) a.c); vector part alpha s + beta x
        np.multiply(AC, k4, out=T)
        np.subtract(k2, T, out=T)
        np.multiply(T, SS, out=T)
        np.subtract(1.0, T, out=out[0])
        np.multiply(SS, k3, out=T)
        np.subtract(k1, T, out=T)  # alpha
        np.multiply(SS, k4, out=AC)
        np.subtract(kb, AC, out=AC)  # beta
        for i in range(3):
            np.multiply(S[i], T, out=out[1 + i])
            np.multiply(X[i], AC, out=X[i])
            np.add(out[1 + i], X[i], out=out[1 + i])
        cur = out
        for level, (nxt, tmp) in enumerate(zip(ws.levels, ws.tmp, strict=True)):
            _quat_multiply_into(cur[..., 0::2], cur[..., 1::2], nxt, tmp)
            cur = nxt
            if level == 1:  # products of 4 steps to unit length: absurd rates (a scale scan) stay finite
                sq = T[:, : tmp.shape[1]]
                np.multiply(cur[0], cur[0], out=tmp)
                for i in (1, 2, 3):
                    np.multiply(cur[i], cur[i], out=sq)
                    np.add(tmp, sq, out=tmp)
                np.sqrt(tmp, out=tmp)
                np.divide(cur, tmp, out=cur)
        return cur

    def step_features(self, gyro: FloatArray, b: FloatArray) -> FloatArray:
        """Candidate-independent sums (18, Mp) of every step for one gyro bias ``b`` (3,), for :meth:`rotations`.

        With ``z = y - b`` at a step's two samples and ``a = K z0``, ``c = K z1``:
        ``a + c = K (z0 + z1)``, ``a x c = cof(K) (z0 x z1)`` (``cof(K)`` the cofactor
        matrix), ``|a + c|^2`` and ``a.c`` are linear in the 6 entries of ``Q = K^T K``. The
        rows: ``z0 + z1`` (3), ``z0 x z1`` (3), the 6 products of ``z0 + z1`` and the 6 of
        ``z0``, ``z1`` weighting ``[Q_xx, Q_yy, Q_zz, Q_xy, Q_xz, Q_yz]``.
        """
        Z = np.asarray(gyro, dtype=float)[self._node] - np.asarray(b, dtype=float)
        z0, z1 = Z[:-1].T, Z[1:].T
        sig = z0 + z1
        rows = [sig, _cross(z0, z1)]
        rows.append(np.stack([sig[i] * sig[j] * (1.0 if i == j else 2.0) for i, j in _SYM]))
        rows.append(np.stack([z0[i] * z1[i] if i == j else z0[i] * z1[j] + z0[j] * z1[i] for i, j in _SYM]))
        return np.ascontiguousarray(np.concatenate(rows))

    def rotations(
        self, K: FloatArray, b: FloatArray, gyro: FloatArray, features: FloatArray | None = None
    ) -> FloatArray:
        """Rotations ``R_k`` (n, P, 3, 3) of every candidate ``K`` (n, 3, 3), bias ``b`` (n, 3) over every motion.

        ``features``: :meth:`step_features` of ``gyro`` for the bias every row of ``b`` equals
        (the same rotations from a few matrix products instead of 22 operations a step).
        """
        K = np.asarray(K, dtype=float)
        n = K.shape[0]
        Mp = self._coef[0].size
        nc = min(n, max(1, _CHUNK_STEPS // (64 * _BLOCK)))  # candidates per chunk
        L = max(_BLOCK, _CHUNK_STEPS // nc // _BLOCK * _BLOCK)  # steps per chunk, whole blocks
        Q = np.empty((4, n, Mp // _BLOCK))
        if features is None:
            Y = np.ascontiguousarray(np.asarray(gyro, dtype=float)[self._node].T)  # (3, Mp + 1)
            Kb = np.einsum("nij,nj->ni", K, np.asarray(b, dtype=float))[:, :, None]
        else:
            cols = [K[:, :, i] for i in range(3)]
            cof = np.stack([np.cross(cols[1], cols[2]), np.cross(cols[2], cols[0]), np.cross(cols[0], cols[1])], -1)
            G = np.einsum("nki,nkj->nij", K, K)
            q6 = np.stack([G[:, i, j] for i, j in _SYM], axis=1)  # (n, 6)
        for c0 in range(0, n, nc):
            Kc = K[c0 : c0 + nc]
            for j0 in range(0, Mp, L):
                j1 = min(Mp, j0 + L)
                ws = self._workspace(Kc.shape[0], j1 - j0)
                if features is None:
                    np.matmul(Kc, Y[:, j0 : j1 + 1], out=ws.W)
                    np.subtract(ws.W, Kb[c0 : c0 + nc], out=ws.W)
                    S, X = self._sums_from_rates(ws.W, ws)
                else:
                    F = features[:, j0:j1]
                    np.matmul(Kc, F[0:3], out=ws.SV)
                    np.matmul(cof[c0 : c0 + nc], F[3:6], out=ws.XV)
                    np.matmul(q6[c0 : c0 + nc], F[6:12], out=ws.SS)
                    np.matmul(q6[c0 : c0 + nc], F[12:18], out=ws.AC)
                    S, X = [ws.SV[:, i] for i in range(3)], [ws.XV[:, i] for i in range(3)]
                Q[:, c0 : c0 + nc, j0 // _BLOCK : j1 // _BLOCK] = self._block_products(S, X, j0, j1, ws)
        cur = np.zeros((4, n, self.n, self._blocks))
        cur[0] = 1.0
        cur[:, :, self._block_row, self._block_col] = Q
        while cur.shape[-1] > 1:  # the pairwise tree over each transition's block products, in time order
            nxt = np.empty((*cur.shape[:-1], cur.shape[-1] // 2))
            _quat_multiply_into(cur[..., 0::2], cur[..., 1::2], nxt, np.empty(nxt.shape[1:]))
            cur = nxt
        q = cur[..., 0]
        return quat_to_matrix(q / np.sqrt(np.sum(q * q, axis=0)))  # block products are unit: normalise once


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
