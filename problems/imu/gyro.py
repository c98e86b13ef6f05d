"""``imu_gyro``: gyroscope calibration, the paper's Earth-rate fitness and the method that works.

``method="paper"``: the seed paper's Eq. 11-15 (Sinha and Maurya): ``omega = K (y - b)``,
``K = S M`` (:mod:`problems.imu.model`), per-sample fitness
``f = sqrt(| omega_x^2 + omega_y^2 + omega_z^2 - Omega_E^2 |)`` with the Earth rate
``Omega_E = 7.292115e-5 rad/s``, mean over samples (the paper does not say how samples
are combined), 12 parameters in the paper's order. Reproduced faithfully, and
**degenerate for MEMS gyros**: their noise is far above the Earth rate (about 0.0056 rad/s
per sample on the shared Xsens recording, 76 times Omega_E), and during motion
``||omega||`` is not the Earth rate at all, so the fitness is minimised by shrinking the
scale until the noise norm matches Omega_E (about 170-fold on that recording), not by the
true calibration (docs/IMU.md section 3).

``method="gravity"`` / ``"gravity_bias"``: Tedaldi, Pretto, Menegatti (ICRA 2014), as in
IMU-TK. The accelerometer is calibrated first (tri9 model, squared cost, solved here by
Levenberg-Marquardt on the data moments, or given as ``acc_params``); its static
intervals give unit gravity directions ``u_k`` in the body frame. The gyro bias ``b_g`` is
the mean raw gyro over the initial still period. For each pair of consecutive static
intervals the calibrated rate ``omega = K_g (y - b_g)`` is integrated over the motion
between them (quaternion RK4 on the sample timestamps, rates linearly interpolated) to
the rotation ``R_k``, and::

    e_k = R_k^T u_k - u_k+1      (3 numbers per transition)

The cost is the **mean over transitions** of ``||e_k||^2`` (residuals
``e_k / sqrt(P)`` are exposed, ``P`` transitions), so costs with different numbers of
intervals compare. ``K_g = S_g M_g`` with the paper's general ``M_g`` (6 misalignments,
all identifiable here since the reference is a direction; ``M_g`` also absorbs the
gyro-to-accelerometer rotation): 9 parameters ``[s_x, s_y, s_z, a_yz, a_zy, a_xz, a_zx,
a_xy, a_yx]`` for ``"gravity"``, 12 with the bias ``[b_x, b_y, b_z, ...]`` (paper order)
for ``"gravity_bias"``. (IMU-TK writes ``T_g S_g``; with all six misalignments free both
forms cover the same matrices near the identity; the paper's ``S M`` keeps its layout.)

Vectorisation: the RK4 step of ``q' = q (x) (0, omega)/2`` is linear in ``q``, so
``q_{l+1} = q_l (x) Phi_l`` with ``Phi_l`` the step started from the identity. All steps of
all transitions and candidates are computed at once, then multiplied in order by a
pairwise tree (``log2`` of the longest motion rounds), no loop over candidates or samples.
Units: gyro raw units (counts or rad/s), scales in rad/s per raw unit, times in s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.problem import Problem
from metaopt.registry import register_problem
from metaopt.space import FloatArray
from problems.imu.accel import (
    MISALIGNMENT_HALF_WIDTH,
    PAPER_GYRO_SCALE,
    _choice,
    calibrate_accelerometer,
    load_dataset,
    norm_costs,
    paper_bounds,
)
from problems.imu.model import PAPER12_NAMES, Kb_to_paper12, paper_K, params_to_Kb, squared_norms

EARTH_RATE = 7.292115e-5  # rad/s (IERS)
GRAVITY_NAMES = PAPER12_NAMES[3:]
# The gravity methods' misalignments also absorb the gyro-to-accelerometer rotation: on the
# shared Xsens recording one of them is -0.053 (about 3 degrees), outside the accelerometer's +-0.05.
GYRO_MISALIGNMENT_HALF_WIDTH = 0.1
_CHUNK_STEPS = 100_000  # candidates x steps per chunk: cache-sized arrays (faster and ~20x less memory than one block)

DEGENERACY_NOTE = (
    "method='paper' (Eq. 11-15) is degenerate for MEMS gyros: the per-sample noise is far above the Earth rate "
    "7.292115e-5 rad/s, and during motion ||omega|| is not the Earth rate, so the fitness is minimised by shrinking "
    "the scale until the noise norm matches the Earth rate, not by the true calibration. Use method='gravity'."
)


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


def truth_in_accelerometer_frame(truth: Any, K_acc: FloatArray | None = None) -> FloatArray:
    """The true gyro parameters (12,) expressed in the frame of a calibrated accelerometer.

    Gravity directions, hence the gyro fit, live in the frame of the accelerometer model
    used. For the tri9 gauge that is the orthogonalised accelerometer frame, which differs
    from the generator's frame by the rotation ``R0 = U K_a^-1`` (``U`` the upper-triangular
    factor of ``K_a^T K_a``); this is used when ``K_acc`` is None. With a given ``K_acc``
    (3, 3), ``R0`` is the rotation nearest to ``K_acc K_a^-1`` (polar factor). The gyro truth
    to compare with is ``R0 K_g`` (same bias).
    """
    Ka = np.asarray(truth.acc_K(), dtype=float)
    if K_acc is None:
        R0 = np.linalg.cholesky(Ka.T @ Ka).T @ np.linalg.inv(Ka)
    else:
        U, _, Vt = np.linalg.svd(np.asarray(K_acc, dtype=float) @ np.linalg.inv(Ka))
        R0 = U @ Vt
    Kg = R0 @ np.asarray(truth.gyro_K(), dtype=float)
    return Kb_to_paper12(Kg[None], np.asarray(truth.gyro_bias)[None])[0]


@register_problem("imu_gyro")
class ImuGyro(Problem):
    """Gyroscope calibration: the paper's Earth-rate fitness (degenerate) or gravity directions (works).

    Parameters
    ----------
    data, data_seed, gyro_data, format
        As for ``imu_accel``: ``"synthetic"`` (default, seed ``data_seed`` = 0) or a file path,
        optional separate gyro file, file format (default ``"auto"``).
    method : str
        ``"paper"`` (default, Eq. 11-15, degenerate: see the module docstring), ``"gravity"``
        (9 parameters) or ``"gravity_bias"`` (12 parameters, bias included).
    samples : str
        ``"paper"`` method only: ``"static"`` (default) or ``"all"`` samples.
    gravity : float or None
        Local gravity (m/s^2) for the accelerometer step; None: the synthetic truth's, else 9.80665.
    acc_params : list of float or None
        Accelerometer calibration to use (9 tri9 or 12 paper12 parameters); None: calibrate here.
        Its frame is the frame of the gyro calibration (the gravity directions are measured in it).
    t_init, static_k, window, min_length, min_intervals
        Static-interval detection and the initial still period used for the gyro bias
        (defaults 50.0 s, 6.0, 101, 100, 12); ``static_k="sweep"`` keeps the k in 2..10 whose
        accelerometer fit is best.
    bounds : str
        ``"data"`` (default): scales around the nominal isotropic scale found by a scan of
        the gravity cost, misalignments +-0.1, bias (``gravity_bias``) the still-period mean
        +- 3 noise standard deviations, or for ``"paper"`` the observed range of the samples
        used with scales from 1e-3 to 2 times nominal (so the degenerate minimum is inside).
        ``"paper"``: the paper's magnitudes.
    """

    description = "IMU gyroscope calibration: paper Eq. 11-15 Earth-rate fitness (degenerate) or gravity directions"

    def __init__(
        self,
        data: str = "synthetic",
        data_seed: int = 0,
        gyro_data: str | None = None,
        format: str = "auto",
        method: str = "paper",
        samples: str = "static",
        gravity: float | None = None,
        acc_params: list[float] | None = None,
        t_init: float = 50.0,
        static_k: float | str = 6.0,
        window: int = 101,
        min_length: int = 100,
        min_intervals: int = 12,
        bounds: str = "data",
    ) -> None:
        self.method = _choice("method", method, ("paper", "gravity", "gravity_bias"))
        self.samples = _choice("samples", samples, ("static", "all"))
        self.bounds = _choice("bounds", bounds, ("data", "paper"))
        ds = load_dataset(
            str(data),
            data_seed=data_seed,
            gyro_data=gyro_data,
            format=format,
            gravity=gravity,
            t_init=t_init,
            static_k=static_k,
            window=window,
            min_length=min_length,
            min_intervals=min_intervals,
            require_static=True,
        )
        rec = ds.recording
        if rec.gyro is None:
            raise MetaoptError(
                f"imu_gyro needs gyroscope samples but {rec.source} has none; pass gyro_data=<gyro file>"
            )
        self.dataset, self.gravity = ds, ds.gravity
        t = np.asarray(rec.t, dtype=float)
        acc = np.asarray(rec.acc, dtype=float)
        self._gyro = np.asarray(rec.gyro, dtype=float)
        st = ds.static
        mask = np.asarray(st.mask(acc.shape[0]), dtype=bool)
        self._static_mask = mask

        # 1. accelerometer calibration and gravity directions
        self.acc_params = self._acc_params(acc_params, acc[mask])
        Ka, ba = params_to_Kb(self.acc_params[None, :], "tri9" if self.acc_params.size == 9 else "paper12")
        self._K_acc = Ka[0]
        u = np.einsum("ij,kj->ki", Ka[0], st.means(acc) - ba[0])
        self._u = u / np.linalg.norm(u, axis=1, keepdims=True)
        # 2. gyro bias from the initial still period
        n_init = int(np.searchsorted(t, t[0] + t_init, side="left"))
        still = self._gyro[:n_init]
        self.gyro_bias0 = still.mean(axis=0)
        noise = still.std(axis=0)
        # 3. motions between consecutive static intervals
        self._motions = Motions(t, st.starts, st.stops)
        self.nominal_scale = self._scan_scale()

        names: tuple[str, ...] = PAPER12_NAMES
        if self.method == "paper":
            Yp = self._gyro[mask] if self.samples == "static" else self._gyro
            self._Y, self._center = Yp, Yp.mean(axis=0)
            s0 = self.nominal_scale
            if self.bounds == "data":
                lower = np.concatenate([Yp.min(axis=0), np.full(3, 1e-3 * s0), np.full(6, -MISALIGNMENT_HALF_WIDTH)])
                upper = np.concatenate([Yp.max(axis=0), np.full(3, 2.0 * s0), np.full(6, MISALIGNMENT_HALF_WIDTH)])
            else:
                lower, upper = paper_bounds(12, PAPER_GYRO_SCALE)
        else:
            names = GRAVITY_NAMES if self.method == "gravity" else PAPER12_NAMES
            s0 = self.nominal_scale
            lower = np.concatenate([np.full(3, 0.5 * s0), np.full(6, -GYRO_MISALIGNMENT_HALF_WIDTH)])
            upper = np.concatenate([np.full(3, 1.5 * s0), np.full(6, GYRO_MISALIGNMENT_HALF_WIDTH)])
            if self.bounds == "paper":
                lower, upper = paper_bounds(12, PAPER_GYRO_SCALE)
                lower, upper = (lower[3:], upper[3:]) if self.method == "gravity" else (lower, upper)
            elif self.method == "gravity_bias":
                half = 3.0 * np.maximum(noise, 1e-12 * np.maximum(1.0, np.abs(self.gyro_bias0)))
                lower = np.concatenate([self.gyro_bias0 - half, lower])
                upper = np.concatenate([self.gyro_bias0 + half, upper])
        super().__init__(lower, upper, param_names=names)

    # -- setup helpers ---------------------------------------------------------------------
    def _acc_params(self, given: list[float] | None, acc_static: FloatArray) -> FloatArray:
        if given is None:
            return calibrate_accelerometer(acc_static, self.gravity)[0]
        p = np.asarray(list(given), dtype=float)
        if p.shape not in ((9,), (12,)) or not np.all(np.isfinite(p)):
            raise MetaoptError(
                f"acc_params must be 9 (tri9) or 12 (paper12) finite accelerometer parameters, got {given!r}"
            )
        return p

    def _scan_scale(self) -> float:
        """Isotropic gyro scale minimising the gravity cost (no misalignment, still-period bias).

        A log grid over 10 decades (6 per decade) on the first 8 transitions finds the basin;
        two linear grids on all transitions refine it to 0.1 %. Vectorised over the grid.
        """
        best = 1.0
        grids = (np.logspace(-8, 2, 61), np.linspace(0.7, 1.4, 36), np.linspace(0.98, 1.02, 21))
        for i, grid in enumerate(grids):
            s = grid if i == 0 else best * grid
            P = np.zeros((s.size, 12))
            P[:, 0:3] = self.gyro_bias0
            P[:, 3:6] = s[:, None]
            best = float(s[np.argmin(self._gravity_cost(P, first=8 if i == 0 else None))])
        return best

    # -- the objective ----------------------------------------------------------------------
    def _params12(self, X: FloatArray) -> FloatArray:
        if self.method == "gravity":
            return np.concatenate([np.broadcast_to(self.gyro_bias0, (X.shape[0], 3)), X], axis=1)
        return X

    def _gravity_e(self, P12: FloatArray, first: int | None = None) -> FloatArray:
        K, b = paper_K(P12)
        motions = self._motions if first is None else self._motions.first(first)
        return gravity_residuals(motions.rotations(K, b, self._gyro), self._u[: motions.n + 1])

    def _gravity_cost(self, P12: FloatArray, first: int | None = None) -> FloatArray:
        e = self._gravity_e(P12, first)
        return np.einsum("npi,npi->n", e, e) / e.shape[1]

    @property
    def has_residuals(self) -> bool:
        """The gravity methods are least squares; the paper's sqrt fitness is not."""
        return self.method != "paper"

    def _evaluate(self, X: FloatArray) -> FloatArray:
        if self.method == "paper":
            K, b = paper_K(X)
            return norm_costs(squared_norms(K, b, self._Y, self._center), EARTH_RATE, "paper")
        return self._gravity_cost(self._params12(X))

    def _residuals(self, X: FloatArray) -> FloatArray:
        e = self._gravity_e(self._params12(X))
        return e.reshape(e.shape[0], -1) / np.sqrt(e.shape[1])

    # -- reports -----------------------------------------------------------------------------
    def initial_guess(self) -> FloatArray:
        """Nominal isotropic scale, no misalignment, the still-period bias (d,)."""
        x = np.concatenate([self.gyro_bias0, np.full(3, self.nominal_scale), np.zeros(6)])
        x = x[3:] if self.method == "gravity" else x
        return np.clip(x, self.lower, self.upper)

    def direction_residuals_deg(self, x: FloatArray) -> FloatArray:
        """Angle (degrees) between predicted and measured gravity direction per transition (P,)."""
        x = np.asarray(x, dtype=float)[None, :]
        P12 = self._params12(x) if self.method != "paper" else x
        return direction_residual_degrees(self._gravity_e(P12))[0]

    def save_artifacts(self, x: FloatArray, outdir: Path) -> list[Path]:
        """Write ``outdir/calibration.yaml`` for ``x`` (:mod:`problems.imu.artifacts`); return its path."""
        from problems.imu.artifacts import save_calibration_artifacts

        return save_calibration_artifacts(self, np.asarray(x, dtype=float), Path(outdir))

    def solution_report(self, x: FloatArray) -> dict[str, Any]:
        """Direction residuals per transition, the accelerometer step, warnings and truth."""
        x = np.asarray(x, dtype=float)
        P12 = self._params12(x[None, :])[0] if self.method != "paper" else x
        ang = self.direction_residuals_deg(x)
        rep: dict[str, Any] = {
            "method": self.method,
            "static_intervals": len(self.dataset.static),
            "static_k": self.dataset.static.k,
            "transitions": int(ang.size),
            "direction_residual_rms_deg": float(np.sqrt(np.mean(ang**2))),
            "direction_residual_max_deg": float(ang.max()),
            "direction_residual_deg": [round(float(v), 4) for v in ang],
            "gyro_params12": dict(zip(PAPER12_NAMES, P12.tolist(), strict=True)),
            "gyro_bias_still_period": self.gyro_bias0.tolist(),
            "nominal_scale": self.nominal_scale,
            "acc_params": self.acc_params.tolist(),
        }
        if self.method == "paper":
            K, b = paper_K(x[None, :])
            n2 = squared_norms(K, b, self._gyro[self._static_mask])[0]
            rep["note"] = DEGENERACY_NOTE
            rep["mean_static_rate_norm_rad_s"] = float(np.mean(np.sqrt(np.maximum(n2, 0.0))))
            rep["earth_rate_rad_s"] = EARTH_RATE
            rep["scale_over_nominal"] = (P12[3:6] / self.nominal_scale).tolist()
        truth = self.dataset.truth
        if truth is not None:
            t12 = truth_in_accelerometer_frame(truth, self._K_acc)
            rep["truth_params12_sensor_frame"] = dict(zip(PAPER12_NAMES, truth.gyro_params12().tolist(), strict=True))
            rep["truth_params12"] = dict(zip(PAPER12_NAMES, t12.tolist(), strict=True))
            rep["params12_error"] = dict(zip(PAPER12_NAMES, (P12 - t12).tolist(), strict=True))
            rep["truth_direction_residual_rms_deg"] = float(
                np.sqrt(np.mean(direction_residual_degrees(self._gravity_e(t12[None]))[0] ** 2))
            )
        return rep


__all__ = [
    "EARTH_RATE",
    "ImuGyro",
    "Motions",
    "calibrate_accelerometer",
    "chain_product",
    "direction_residual_degrees",
    "gravity_residuals",
    "quat_multiply",
    "quat_to_matrix",
    "rk4_step_propagators",
]
