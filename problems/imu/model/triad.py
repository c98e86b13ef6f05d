"""The inertial-triad error model as pure vectorised kernels.

Seed paper (Sinha and Maurya, PSO and HOD calibration), Eq. 1-8 (accelerometer) and
11-13 (gyroscope): the true quantity ``a`` from the raw triad output ``y`` is::

    a = K (y - b),   K = S M,   S = diag(s_x, s_y, s_z),
    M = [[1, a_yz, a_zy], [a_xz, 1, a_zx], [a_xy, a_yx, 1]]

with the paper's 12-parameter order (Eq. 10 and 15)
``[b_x, b_y, b_z, s_x, s_y, s_z, a_yz, a_zy, a_xz, a_zx, a_xy, a_yx]``.

The norm ``||K (y - b)||`` sees ``K`` only through ``K^T K``: ``R K`` gives the same norm
for every rotation ``R``, so 3 of the 12 directions are flat (docs/IMU.md section 2).
The identifiable model (Tedaldi, Pretto, Menegatti, ICRA 2014; IMU-TK) fixes that gauge
with an upper-triangular misalignment, 9 parameters
``[b_x, b_y, b_z, s_x, s_y, s_z, alpha_yz, alpha_zy, alpha_zx]``::

    a = T S (y - b),   T = [[1, -alpha_yz, alpha_zy], [0, 1, -alpha_zx], [0, 0, 1]]

The three angles are Tedaldi et al.'s axis-misalignment angles, with their signs and places
in ``T``; they are named ``alpha_*`` so that they cannot be read as the paper's ``a_*``,
which sit at other places in another matrix (``M``) with other signs.

Shapes: a population of parameter vectors ``P`` is ``(n, 12)`` or ``(n, 9)``, matrices
``K`` are ``(n, 3, 3)``, biases ``(n, 3)``, samples ``Y`` are ``(N, 3)`` in raw units
(counts or SI); outputs ``(n, N, 3)`` or norms ``(n, N)`` in the calibrated unit
(m/s^2 or rad/s, whatever the scales convert to).

Each parameterisation is a :class:`TriadModel` (:data:`PAPER12`, :data:`TRI9`): the problems,
judges and file writers look it up once from its name (:func:`triad_model`) and ask it for its
names, its ``K`` and whether it is identifiable, instead of comparing names. One calibrated
triad (``K`` (3, 3), ``b`` (3,)): :func:`apply_calibration`, and the no-fit baseline
:func:`nominal_accelerometer` with its residual :func:`norm_rms`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray

Model = Literal["paper12", "tri9"]

PAPER12_NAMES = ("b_x", "b_y", "b_z", "s_x", "s_y", "s_z", "a_yz", "a_zy", "a_xz", "a_zx", "a_xy", "a_yx")
TRI9_NAMES = ("b_x", "b_y", "b_z", "s_x", "s_y", "s_z", "alpha_yz", "alpha_zy", "alpha_zx")
MODEL_NAMES: dict[str, tuple[str, ...]] = {"paper12": PAPER12_NAMES, "tri9": TRI9_NAMES}

# Positions of the paper's six misalignments in M (row, column), in parameter order.
_M_INDEX = ((0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1))

# Elements (i, j), i <= j, of a symmetric 3x3 matrix, in the order used by the moments.
SYM_INDEX = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))

# Chunk so the (n, chunk) intermediates stay near this many floats (32 MB).
_CHUNK_FLOATS = 4_000_000


def param_names(model: str) -> tuple[str, ...]:
    """The parameter names of ``model`` ("paper12" or "tri9")."""
    return triad_model(model).names


def _as_population(P: FloatArray, d: int) -> FloatArray:
    P = np.asarray(P, dtype=float)
    P2 = P[None, :] if P.ndim == 1 else P
    if P2.ndim != 2 or P2.shape[1] != d:
        raise MetaoptError(f"parameter vectors must have shape (n, {d}), got {P.shape}")
    return P2


def misalignment_paper(A: FloatArray) -> FloatArray:
    """The paper's ``M`` (n, 3, 3) from its six misalignments ``A`` (n, 6) in Eq. 10 order."""
    A = np.asarray(A, dtype=float)
    M = np.broadcast_to(np.eye(3), (A.shape[0], 3, 3)).copy()
    for k, (i, j) in enumerate(_M_INDEX):
        M[:, i, j] = A[:, k]
    return M


def paper_K(P: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(K, b)`` of the paper's model for parameters ``P`` (n, 12): ``K = S M`` (Eq. 1-5).

    Row ``i`` of ``M`` is multiplied by ``s_i`` (Eq. 6-8: ``g_x = s_x (l_x - b_x) + a_yz s_x (l_y - b_y) + ...``).
    """
    P = _as_population(P, 12)
    M = misalignment_paper(P[:, 6:12])
    return P[:, 3:6, None] * M, P[:, 0:3].copy()


def tri_K(P: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(K, b)`` of the upper-triangular model for parameters ``P`` (n, 9): ``K = T S``.

    ``T = [[1, -a_yz, a_zy], [0, 1, -a_zx], [0, 0, 1]]``; column ``j`` of ``T`` is
    multiplied by ``s_j``.
    """
    P = _as_population(P, 9)
    n = P.shape[0]
    T = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    T[:, 0, 1] = -P[:, 6]
    T[:, 0, 2] = P[:, 7]
    T[:, 1, 2] = -P[:, 8]
    return T * P[:, None, 3:6], P[:, 0:3].copy()


def params_to_Kb(P: FloatArray, model: str) -> tuple[FloatArray, FloatArray]:
    """``(K (n, 3, 3), b (n, 3))`` for parameters ``P`` of ``model``."""
    return triad_model(model).Kb(P)


def Kb_to_paper12(K: FloatArray, b: FloatArray) -> FloatArray:
    """The paper's 12 parameters (n, 12) of a matrix ``K`` (n, 3, 3) with a non-zero diagonal.

    ``s_i = K_ii`` and ``M = S^-1 K``: every such ``K`` has exactly one ``S M`` form.
    """
    K = np.asarray(K, dtype=float).reshape(-1, 3, 3)
    b = np.asarray(b, dtype=float).reshape(-1, 3)
    s = np.einsum("nii->ni", K)
    M = K / s[:, :, None]
    A = np.stack([M[:, i, j] for i, j in _M_INDEX], axis=1)
    return np.concatenate([b, s, A], axis=1)


def Kb_to_tri9(K: FloatArray, b: FloatArray) -> FloatArray:
    """The 9 parameters (n, 9) of an upper-triangular ``K = T S`` (n, 3, 3).

    ``K`` must be upper triangular (use :func:`gram_to_tri9` for a general ``K``).
    """
    K = np.asarray(K, dtype=float).reshape(-1, 3, 3)
    b = np.asarray(b, dtype=float).reshape(-1, 3)
    if np.any(np.abs(K[:, [1, 2, 2], [0, 0, 1]]) > 1e-12 * np.abs(K).max(axis=(1, 2))[:, None]):
        raise MetaoptError("Kb_to_tri9 needs an upper-triangular K; use gram_to_tri9 for a general matrix")
    s = np.einsum("nii->ni", K)
    T = K / s[:, None, :]
    A = np.stack([-T[:, 0, 1], T[:, 0, 2], -T[:, 1, 2]], axis=1)
    return np.concatenate([b, s, A], axis=1)


def gram_to_tri9(Q: FloatArray, b: FloatArray) -> FloatArray:
    """The unique tri9 parameters (n, 9) whose ``K^T K`` equals ``Q`` (n, 3, 3).

    Cholesky ``Q = U^T U`` with ``U`` upper triangular and a positive diagonal; ``U = T S``.
    This maps any 12-parameter solution to the identifiable form (its invariants).
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, 3, 3)
    try:
        L = np.linalg.cholesky(Q)
    except np.linalg.LinAlgError:
        raise MetaoptError("K^T K is not positive definite: the scales are degenerate (zero or dependent)") from None
    return Kb_to_tri9(np.transpose(L, (0, 2, 1)), b)


def gram(K: FloatArray) -> FloatArray:
    """``K^T K`` (n, 3, 3): the part of ``K`` a norm-based cost can see."""
    return np.einsum("nki,nkj->nij", K, K)


def apply(K: FloatArray, b: FloatArray, Y: FloatArray) -> FloatArray:
    """Calibrated samples ``a = K (y - b)`` (n, N, 3) for ``K`` (n, 3, 3), ``b`` (n, 3), ``Y`` (N, 3)."""
    Y = np.asarray(Y, dtype=float)
    return np.einsum("nij,nsj->nsi", K, Y[None, :, :] - b[:, None, :])


def squared_norms(K: FloatArray, b: FloatArray, Y: FloatArray, center: FloatArray | None = None) -> FloatArray:
    """``||K (y - b)||^2`` (n, N) through the quadratic form ``(y - b)^T K^T K (y - b)``.

    The data are centred on ``center`` (default: their mean) first, so raw counts near
    32768 lose no digits: with ``z = y - c`` and ``d = b - c``,
    ``||K (y - b)||^2 = z^T Q z - 2 d^T Q z + d^T Q d``. Work is chunked over samples so the
    ``(n, chunk)`` intermediates stay small for any ``N``.
    """
    Y = np.asarray(Y, dtype=float)
    c = Y.mean(axis=0) if center is None else np.asarray(center, dtype=float)
    Z = Y - c
    d = np.asarray(b, dtype=float) - c
    Q = gram(K)
    sym = np.stack([Q[:, i, j] * (1.0 if i == j else 2.0) for i, j in SYM_INDEX], axis=1)  # (n, 6)
    lin = -2.0 * np.einsum("nij,nj->ni", Q, d)  # (n, 3)
    const = np.einsum("ni,nij,nj->n", d, Q, d)  # (n,)
    n, N = Q.shape[0], Y.shape[0]
    out = np.empty((n, N))
    step = max(1, _CHUNK_FLOATS // max(n, 1))
    for s0 in range(0, N, step):
        z = Z[s0 : s0 + step]
        feats = np.stack([z[:, i] * z[:, j] for i, j in SYM_INDEX], axis=1)  # (chunk, 6)
        out[:, s0 : s0 + step] = sym @ feats.T + lin @ z.T + const[:, None]
    return out


@dataclass(frozen=True)
class TriadModel:
    """One parameterisation of the triad's ``K``: looked up once from its name, then asked, never compared.

    Attributes
    ----------
    name : str
        ``"paper12"`` or ``"tri9"`` (the ``model`` option of ``imu_accel``, the calibration file's ``model``).
    names : tuple of str
        The parameter names, in order.
    Kb : callable
        ``(K (n, 3, 3), b (n, 3))`` of parameters (n, d).
    identifiable : bool
        Whether a norm cost determines every parameter; paper12's 12 have 3 flat directions
        (``K -> R K``), so only its invariants (biases, ``K^T K``, the tri9 equivalent) are measured.
    """

    name: str
    names: tuple[str, ...]
    Kb: Callable[[FloatArray], tuple[FloatArray, FloatArray]]
    identifiable: bool

    def to_tri9(self, x: FloatArray, K: FloatArray, b: FloatArray) -> FloatArray:
        """The tri9 (equivalent) parameters (9,) of ``x`` whose ``(K, b)`` (1, 3, 3), (1, 3) are given."""
        return np.asarray(x, dtype=float) if self.identifiable else gram_to_tri9(gram(K), b)[0]


PAPER12 = TriadModel("paper12", PAPER12_NAMES, paper_K, identifiable=False)
TRI9 = TriadModel("tri9", TRI9_NAMES, tri_K, identifiable=True)
TRIAD_MODELS = {m.name: m for m in (PAPER12, TRI9)}


def triad_model(name: str) -> TriadModel:
    """The :class:`TriadModel` called ``name``; an unknown name is one line naming the choices."""
    try:
        return TRIAD_MODELS[name]
    except KeyError:
        raise MetaoptError(f"unknown IMU model {name!r}; choose 'paper12' or 'tri9'") from None


def model_of_size(n: int) -> TriadModel:
    """The model of a parameter vector of ``n`` numbers (9: tri9, else paper12), as ``acc_params`` is read."""
    return TRI9 if n == 9 else PAPER12


# -- one triad, one calibration ---------------------------------------------------------------------
def apply_calibration(K: FloatArray, b: FloatArray, raw: FloatArray) -> FloatArray:
    """``K (y - b)`` (N, 3) for ``K`` (3, 3), ``b`` (3,) and raw samples ``y`` (N, 3)."""
    return (np.asarray(raw, dtype=float) - np.asarray(b, dtype=float)) @ np.asarray(K, dtype=float).T


def nominal_accelerometer(acc_static: FloatArray, gravity: float) -> tuple[FloatArray, FloatArray]:
    """The "before" calibration ``(K (3, 3), b (3,))`` of raw static samples (N, 3): no fit at all.

    ``b`` = per-axis mid-range ``(max + min) / 2`` of the static samples, ``K = s I`` with the
    isotropic scale ``s = 2 G / mean(max - min)`` (an axis pointing up and down spans ``2 G``).
    """
    Y = np.asarray(acc_static, dtype=float)
    lo, hi = Y.min(axis=0), Y.max(axis=0)
    span = float(np.mean(hi - lo))
    if not span > 0:
        raise MetaoptError("the static accelerometer samples do not vary; no nominal scale can be formed")
    return np.eye(3) * (2.0 * gravity / span), 0.5 * (lo + hi)


NOMINAL_DESCRIPTION = (
    "before = no fit: bias = per-axis mid-range (max + min)/2 of the static samples, isotropic scale "
    "2 g / mean per-axis range, no misalignment"
)


def norm_rms(calibrated: FloatArray, gravity: float) -> float:
    """RMS of ``||a|| - G`` over calibrated samples ``a`` (N, 3), in the samples' unit."""
    a = np.asarray(calibrated, dtype=float)
    return float(np.sqrt(np.mean((np.linalg.norm(a, axis=1) - gravity) ** 2)))


__all__ = [
    "MODEL_NAMES",
    "NOMINAL_DESCRIPTION",
    "PAPER12",
    "PAPER12_NAMES",
    "SYM_INDEX",
    "TRI9",
    "TRI9_NAMES",
    "TRIAD_MODELS",
    "Kb_to_paper12",
    "Kb_to_tri9",
    "Model",
    "TriadModel",
    "apply",
    "apply_calibration",
    "gram",
    "gram_to_tri9",
    "misalignment_paper",
    "model_of_size",
    "nominal_accelerometer",
    "norm_rms",
    "paper_K",
    "param_names",
    "params_to_Kb",
    "squared_norms",
    "tri_K",
    "triad_model",
]
