"""What the poses of a recording can tell: how many, which directions they cover, what one more would give.

A recording whose poses leave a direction uncovered is "at the noise floor" on itself (the fit
explains its own poses) yet its calibration is worse on poses it never saw; only its larger
standard deviations hint at it. This judge says it outright (docs/IMU.md section 11):

* **poses**: the static intervals whose calibrated gravity directions differ by more than
  :data:`POSE_MERGE_DEG` (an interval detected twice in one pose counts once). Fewer poses than
  identifiable parameters (9 for the accelerometer) is refused (:func:`check_pose_count`); fewer
  than :data:`MIN_POSES` gets a warning (the minimum was measured: ``benchmarks/results/imu_coverage.md``).
* **directions**: the scatter matrix ``S = mean_k u_k u_k^T`` of the unit gravity directions of
  the poses, in sensor axes; its smallest eigenvalue (1/3 for poses spread evenly) and the
  eigenvector name the direction least covered.
* **one more pose**: the information of the tri9 parameters, each pose one independent
  measurement (errors are correlated within a pose, so a pose counts once, as in the
  cluster-robust uncertainty), ``I = sum_k j_k j_k^T`` with ``j_k`` the gradient of the pose's
  radial residual ``||K (y_k - b)|| - g``. A hypothetical pose reading ``+g`` along ``v`` adds
  ``j_v j_v^T``; the ``v`` (of :data:`N_CANDIDATES` directions spread on the sphere) that adds the
  most information (largest ``j_v^T I^-1 j_v``) is the pose to add, and the new sd over the old,
  per parameter, is computed from ``(I + j_v j_v^T)^-1`` (Sherman-Morrison), not guessed.

The coverage is poor (:attr:`Coverage.poorly_covered`) when that one pose would bring some
parameter's sd below :data:`POOR_SD_RATIO` of its value (the recording knows less about it than
one well-placed pose would tell), or when the smallest scatter eigenvalue is below
:data:`MIN_SCATTER` (a direction hardly any pose points along): the recording then does not
determine the parameters as well as its poses' count suggests, and the verdict is not "at the
noise floor". Measured on the shared recording (``benchmarks/results/imu_coverage.md``): all
its poses, best extra pose cuts an sd by 54 %, smallest eigenvalue 0.27 (not poor); its odd
intervals, 93 % (poor; that calibration is 1.52x the floor on the full recording).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray
from problems.imu.judge.crb import norm_jacobian
from problems.imu.model.triad import TRI9, TRI9_NAMES

POSE_MERGE_DEG = 3.0  # two intervals whose gravity directions are closer than this are one pose (held twice)
MIN_POSES = 15  # below this many poses, a warning (measured: docs/IMU.md section 11)
MIN_SCATTER = 0.1  # smallest scatter eigenvalue of poses that cover every direction (1/3 when even)
POOR_SD_RATIO = 0.4  # one more pose would cut some sd by more than 60 %: the poses know less than it would tell
N_CANDIDATES = 400  # directions tried for the next pose (a Fibonacci sphere)
_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Coverage:
    """How the poses of a recording cover the directions, and what one more pose would give.

    Attributes
    ----------
    n_intervals, n_poses, n_params, min_poses : int
        Static intervals, distinct poses among them, identifiable parameters, the warning minimum.
    scatter_eigenvalues : list of float
        Of ``mean_k u_k u_k^T`` over the poses, ascending (they sum to 1; 1/3 each when even).
    weakest_direction : list of float
        Unit eigenvector of the smallest eigenvalue, sensor axes (its sign is arbitrary).
    next_pose : list of float
        The unit direction, in sensor axes, along which a pose reading ``+g`` adds most information.
    next_pose_sd_ratio : dict
        Per tri9 parameter: its sd after that pose over its sd now (1: no gain).
    poorly_covered : bool
        One more pose would bring some sd below :data:`POOR_SD_RATIO` of its value, or the smallest
        scatter eigenvalue is below :data:`MIN_SCATTER` (a direction hardly any pose points along).
    """

    n_intervals: int
    n_poses: int
    n_params: int
    min_poses: int
    scatter_eigenvalues: list[float]
    weakest_direction: list[float]
    next_pose: list[float]
    next_pose_sd_ratio: dict[str, float]
    poorly_covered: bool

    @property
    def few_poses(self) -> bool:
        return self.n_poses < self.min_poses

    def summary(self) -> str:
        """One line: the poses, the weakest direction and the pose to add, with its predicted gain."""
        gains = sorted(self.next_pose_sd_ratio.items(), key=lambda kv: kv[1])[:3]
        gain = ", ".join(f"{n} {100 * (1 - r):.0f} %" for n, r in gains)
        return (
            f"{self.n_poses} poses ({self.n_intervals} static intervals) for {self.n_params} parameters; least covered "
            f"direction {direction_name(self.weakest_direction, signed=False)} (scatter eigenvalue "
            f"{self.scatter_eigenvalues[0]:.3f}, 0.333 when even); one more pose reading +g along "
            f"{direction_name(self.next_pose)} would cut the sd of {gain}"
        )

    def warning(self) -> str | None:
        """What the user must read: too few poses, or a direction poorly covered; else None."""
        parts = []
        if self.few_poses:
            parts.append(f"{self.n_poses} poses, fewer than the {self.min_poses} recommended (docs/IMU.md section 11)")
        if self.poorly_covered:
            parts.append("the poses leave a direction poorly covered: the parameters are not well determined")
        if not parts:
            return None
        return "; ".join(parts) + ". " + self.summary()

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_intervals": self.n_intervals,
            "n_poses": self.n_poses,
            "n_params": self.n_params,
            "min_poses": self.min_poses,
            "scatter_eigenvalues": [round(v, 6) for v in self.scatter_eigenvalues],
            "weakest_direction": [round(v, 4) for v in self.weakest_direction],
            "next_pose": [round(v, 4) for v in self.next_pose],
            "next_pose_sd_ratio": {k: round(v, 4) for k, v in self.next_pose_sd_ratio.items()},
            "poorly_covered": self.poorly_covered,
            "summary": self.summary(),
        }


def direction_name(v: FloatArray | list[float], *, signed: bool = True) -> str:
    """``"+z"`` for a direction within 25 degrees of a sensor axis, else its components: ``"(+0.71, -0.70, +0.05)"``."""
    u = np.asarray(v, dtype=float)
    u = u / np.linalg.norm(u)
    i = int(np.argmax(np.abs(u)))
    if abs(u[i]) >= np.cos(np.radians(25.0)):
        sign = ("+" if u[i] > 0 else "-") if signed else "±"
        return f"{sign}{_AXES[i]}"
    if not signed and u[i] < 0:
        u = -u
    return "(" + ", ".join(f"{c:+.2f}" for c in u) + ")"


def distinct_poses(u: FloatArray, tol_deg: float = POSE_MERGE_DEG) -> int:
    """Number of distinct directions among the unit rows of ``u`` (greedy: within ``tol_deg`` of one kept is
    the same)."""
    rows = np.asarray(u, dtype=float)
    c = np.cos(np.radians(tol_deg))
    kept = np.empty_like(rows)
    n = 0
    for row in rows:
        dots = kept[:n] @ row  # one product against all kept (a Python loop over them was quadratic)
        near = dots >= c - 1e-12
        if near.any() and not (dots > c + 1e-12).any():  # within rounding of the boundary: as before, one by one
            near = np.array([float(row @ k) >= c for k in kept[:n]])
        if not near.any():
            kept[n] = row
            n += 1
    return n


def interval_means(Y: FloatArray, lengths: ArrayLike) -> FloatArray:
    """Mean raw sample (G, 3) of each static interval, ``Y`` holding the intervals one after another."""
    n = np.asarray(lengths)
    offsets = np.concatenate([[0], np.cumsum(n)[:-1]]).astype(int)
    return np.asarray(np.add.reduceat(Y, offsets, axis=0) / n[:, None])


def check_pose_count(n_poses: int, n_params: int, sensor: str, source: str) -> None:
    """Refuse a recording with fewer poses than parameters (one line, before any fit)."""
    if n_poses < n_params:
        raise MetaoptError(
            f"{source}: {n_poses} distinct static poses for the {n_params} parameters of the {sensor}: the calibration "
            f"is not determined; record at least {n_params} poses ({MIN_POSES} or more recommended, docs/IMU.md "
            "section 11)"
        )


def check_gyro_poses(n_poses: int, n_intervals: int, n_params: int, source: str) -> None:
    """Refuse a gravity-method gyro recording that cannot determine its fit (one line, before any fit): the
    accelerometer step needs 9 poses, and each transition between intervals gives 2 numbers (a direction),
    so the gyroscope's ``n_params`` need ``ceil(n_params / 2)`` transitions."""
    check_pose_count(n_poses, 9, "accelerometer (the gyroscope's reference)", source)
    need = -(-n_params // 2)
    if n_intervals - 1 < need:
        raise MetaoptError(
            f"{source}: {n_intervals - 1} transitions between static intervals for the {n_params} parameters of the "
            f"gyroscope (2 numbers each): the calibration is not determined; record at least {need + 1} poses"
        )


def _sphere(n: int) -> FloatArray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z**2)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def coverage(means: FloatArray, x9: FloatArray, gravity: float, *, n_params: int = 9) -> Coverage:
    """The :class:`Coverage` of the poses whose mean raw samples are ``means`` (G, 3), at the tri9 solution ``x9``."""
    means = np.asarray(means, dtype=float)
    x9 = np.asarray(x9, dtype=float)
    K, b = TRI9.Kb(x9[None, :])
    K, b = K[0], b[0]
    a = (means - b) @ K.T
    u = a / np.linalg.norm(a, axis=1, keepdims=True)
    n_poses = distinct_poses(u)
    S = u.T @ u / u.shape[0]
    w, V = np.linalg.eigh(S)
    cand = _sphere(N_CANDIDATES)
    raw_cand = np.linalg.solve(K, (gravity * cand).T).T + b  # what a pose reading +g along v would give
    pts = np.vstack([means, raw_cand])
    J = norm_jacobian(x9, pts, gravity, np.ptp(means, axis=0))  # (G + N_CANDIDATES, 9)
    Jp, Jc = J[: means.shape[0]], J[means.shape[0] :]
    scale = np.sqrt(np.sum(Jp**2, axis=0))
    scale[scale == 0] = 1.0
    Jp, Jc = Jp / scale, Jc / scale  # unit-free: the same ratios, a better-conditioned inverse
    info = Jp.T @ Jp
    C = np.linalg.pinv(info, rcond=1e-12)
    lev = np.einsum("ni,ij,nj->n", Jc, C, Jc)
    best = int(np.argmax(lev))
    j = Jc[best]
    Cj = C @ j
    new_diag = np.diag(C) - Cj**2 / (1.0 + float(j @ Cj))
    ratio = np.sqrt(np.maximum(new_diag, 0.0) / np.maximum(np.diag(C), 1e-300))
    sd_ratio = {n: float(r) for n, r in zip(TRI9_NAMES, ratio, strict=True)}
    return Coverage(
        n_intervals=int(means.shape[0]),
        n_poses=n_poses,
        n_params=n_params,
        min_poses=MIN_POSES,
        scatter_eigenvalues=[float(v) for v in w],
        weakest_direction=[float(v) for v in V[:, 0]],
        next_pose=[float(v) for v in cand[best]],
        next_pose_sd_ratio=sd_ratio,
        poorly_covered=bool(ratio.min() < POOR_SD_RATIO or w[0] < MIN_SCATTER),
    )


__all__ = [
    "MIN_POSES",
    "MIN_SCATTER",
    "POOR_SD_RATIO",
    "POSE_MERGE_DEG",
    "Coverage",
    "check_gyro_poses",
    "check_pose_count",
    "coverage",
    "direction_name",
    "distinct_poses",
    "interval_means",
]
