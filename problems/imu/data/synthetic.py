"""Synthetic multi-position IMU recordings with known calibration (``docs/IMU.md`` section 6).

The protocol mimics the real recording and Tedaldi et al. (ICRA 2014): an initial still
period, then ``n_poses`` static poses joined by smooth rotations. Every physical quantity is
an analytic function of time, evaluated at the sample times:

* Orientation ``R(t)`` (body to a local level frame, z up). Pose ``k+1`` is reached from
  pose ``k`` by ``R_{k+1} = R_k Exp(phi e)`` about a fixed body axis ``e`` with the quintic
  smooth-step profile ``theta(tau) = phi (10 tau^3 - 15 tau^4 + 6 tau^5)`` (zero rate and
  angular acceleration at both ends), so the body rate is exactly ``theta'(t) e``.
* Gravity directions: the first orientation is uniformly random; each next body gravity
  direction is uniform on the sphere among those 30 to 150 degrees from the previous one
  (a rotation-invariant step, so every pose's gravity direction is uniform on the sphere),
  with a random twist of up to 60 degrees about it.
* Accelerometer (specific force): ``f = R^T (g z + a_dyn)``, with an optional dynamic
  acceleration ``a_dyn = dynamic_acc sin(2 pi tau) d`` during each motion (random world
  direction ``d``; it returns the sensor to rest).
* Gyroscope: ``omega = theta' e + R^T Omega_E`` with the Earth rate
  ``Omega_E = 7.292115e-5 rad/s`` at latitude 45 degrees.
* Raw readings through the inverse of the paper's model ``a = K (y - b)``, ``K = S M``
  (Sinha and Maurya, Eq. 1-5): ``y = K^{-1} a + b + n``, white Gaussian ``n`` in raw units,
  then rounding to integer counts clipped to 0..65535.

All randomness comes from one ``numpy.random.Generator``: same seed, same data.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray
from problems.imu.constants import EARTH_RATE
from problems.imu.data.recording import ImuRecording
from problems.imu.model.triad import Kb_to_paper12

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

LATITUDE_DEG = 45.0
TILT_RANGE_DEG = (30.0, 150.0)  # angle between consecutive body gravity directions
MAX_TWIST_DEG = 60.0  # rotation about the new gravity direction
PARAM_NAMES = ("b_x", "b_y", "b_z", "s_x", "s_y", "s_z", "a_yz", "a_zy", "a_xz", "a_zx", "a_xy", "a_yx")


# -- the paper's model ---------------------------------------------------------------------
def misalignment_matrix(m: ArrayLike) -> FloatArray:
    """``M = [[1, a_yz, a_zy], [a_xz, 1, a_zx], [a_xy, a_yx, 1]]`` from ``m = [a_yz, a_zy, a_xz, a_zx, a_xy, a_yx]``.

    Sinha and Maurya, Eq. 5 (parameter order of Eq. 10).
    """
    a_yz, a_zy, a_xz, a_zx, a_xy, a_yx = np.asarray(m, dtype=float)
    return np.array([[1.0, a_yz, a_zy], [a_xz, 1.0, a_zx], [a_xy, a_yx, 1.0]])


def k_matrix(scale: ArrayLike, m: ArrayLike) -> FloatArray:
    """``K = S M`` (3, 3), ``S = diag(scale)`` (Eq. 1-5)."""
    return np.asarray(scale, dtype=float)[:, None] * misalignment_matrix(m)


@dataclass(frozen=True, eq=False)
class ImuTruth:
    """True calibration of a synthetic IMU, in the paper's model ``a = S M (y - b)``.

    Attributes
    ----------
    acc_bias, acc_scale : (3,) arrays
        Accelerometer bias (raw counts) and scale ((m/s^2)/count).
    acc_misalignment : (6,) array
        ``[a_yz, a_zy, a_xz, a_zx, a_xy, a_yx]`` (dimensionless, Eq. 5).
    gyro_bias, gyro_scale, gyro_misalignment
        The same for the gyroscope (counts, (rad/s)/count, dimensionless).
    gravity : float
        Local gravity, m/s^2.
    acc_noise, gyro_noise : float
        White-noise standard deviation per axis, raw counts.
    static_bounds : (K, 2) int array or None
        Set by :func:`make_synthetic`: the true static sample ranges ``[start, stop)`` (the
        initial still period, then each pose).
    gravity_directions : (K, 3) array or None
        Set by :func:`make_synthetic`: unit gravity direction in the body frame in each
        static interval (the calibrated accelerometer reading divided by ``gravity``).
    """

    acc_bias: FloatArray
    acc_scale: FloatArray
    acc_misalignment: FloatArray
    gyro_bias: FloatArray
    gyro_scale: FloatArray
    gyro_misalignment: FloatArray
    gravity: float = 9.81744
    acc_noise: float = 3.3
    gyro_noise: float = 27.0
    static_bounds: NDArray[np.intp] | None = field(default=None, repr=False)
    gravity_directions: FloatArray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for sensor in ("acc", "gyro"):
            for part, size in (("bias", 3), ("scale", 3), ("misalignment", 6)):
                key = f"{sensor}_{part}"
                arr = np.asarray(getattr(self, key), dtype=float)
                if arr.shape != (size,) or not np.all(np.isfinite(arr)):
                    raise MetaoptError(f"ImuTruth.{key} must be {size} finite numbers, got {getattr(self, key)!r}")
                object.__setattr__(self, key, arr)
        for key in ("acc_scale", "gyro_scale"):
            if np.any(getattr(self, key) == 0):
                raise MetaoptError(f"ImuTruth.{key} has a zero entry: K = S M would be singular")
        if not (self.gravity > 0 and self.acc_noise >= 0 and self.gyro_noise >= 0):
            raise MetaoptError("ImuTruth: gravity must be positive and the noise levels non-negative")

    def acc_params12(self) -> FloatArray:
        """(12,) ``[b_x, b_y, b_z, s_x, s_y, s_z, a_yz, a_zy, a_xz, a_zx, a_xy, a_yx]`` (Eq. 10)."""
        return np.concatenate((self.acc_bias, self.acc_scale, self.acc_misalignment))

    def gyro_params12(self) -> FloatArray:
        """(12,) gyroscope parameters in the order of Eq. 15."""
        return np.concatenate((self.gyro_bias, self.gyro_scale, self.gyro_misalignment))

    def acc_K(self) -> FloatArray:
        """(3, 3) ``K = S M`` of the accelerometer."""
        return k_matrix(self.acc_scale, self.acc_misalignment)

    def gyro_K(self) -> FloatArray:
        """(3, 3) ``K = S M`` of the gyroscope."""
        return k_matrix(self.gyro_scale, self.gyro_misalignment)

    def calibrate_acc(self, raw: ArrayLike) -> FloatArray:
        """(N, 3) ``a = K (y - b)`` in m/s^2 from raw ``y`` (N, 3)."""
        return (np.asarray(raw, dtype=float) - self.acc_bias) @ self.acc_K().T

    def calibrate_gyro(self, raw: ArrayLike) -> FloatArray:
        """(N, 3) ``omega = K_g (y - b_g)`` in rad/s from raw ``y`` (N, 3)."""
        return (np.asarray(raw, dtype=float) - self.gyro_bias) @ self.gyro_K().T

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (lists and floats), e.g. for JSON/YAML output."""
        out: dict[str, Any] = {
            "acc": dict(zip(PARAM_NAMES, self.acc_params12().tolist(), strict=True)),
            "gyro": dict(zip(PARAM_NAMES, self.gyro_params12().tolist(), strict=True)),
            "gravity": float(self.gravity),
            "acc_noise": float(self.acc_noise),
            "gyro_noise": float(self.gyro_noise),
        }
        if self.static_bounds is not None:
            out["static_bounds"] = np.asarray(self.static_bounds).tolist()
        return out


def default_truth(preset: str = "paper") -> ImuTruth:
    """A fixed, plausible calibration.

    ``"paper"``: magnitudes of the seed paper's Tables 2-3 (biases 31400-33700 counts, accel
    scale about 0.006 (m/s^2)/count, gyro scale about 0.0002 (rad/s)/count, misalignments
    1e-3..1e-2); noise chosen to equal the real recording's in SI units (0.008 m/s^2,
    0.0056 rad/s per axis). ``"xsens"``: magnitudes of the shared IMU-TK recording (about 415
    counts per m/s^2, 4770 counts per rad/s, biases 32300-33300, noise 3.3 and 27 counts).
    These are representative values, not fitted ones.
    """
    if preset == "paper":
        return ImuTruth(
            acc_bias=np.array([32567.0, 31846.0, 33412.0]),
            acc_scale=np.array([0.00598, 0.00606, 0.00611]),
            acc_misalignment=np.array([2.1e-3, -3.4e-3, 4.6e-3, 1.2e-3, -6.8e-3, 8.3e-3]),
            gyro_bias=np.array([31478.0, 33655.0, 32291.0]),
            gyro_scale=np.array([2.03e-4, 1.97e-4, 2.08e-4]),
            gyro_misalignment=np.array([-5.2e-3, 3.7e-3, 1.9e-3, -9.1e-3, 6.4e-3, -2.5e-3]),
            gravity=9.81744,
            acc_noise=1.35,
            gyro_noise=28.0,
        )
    if preset == "xsens":
        return ImuTruth(
            acc_bias=np.array([33123.0, 33327.0, 32360.0]),
            acc_scale=np.array([1 / 414.2, 1 / 413.1, 1 / 416.8]),
            acc_misalignment=np.array([4.1e-3, -2.2e-3, -6.3e-3, 1.5e-3, 3.2e-3, -7.4e-3]),
            gyro_bias=np.array([32777.0, 32460.0, 32512.0]),
            gyro_scale=np.array([1 / 4771.0, 1 / 4762.0, 1 / 4784.0]),
            gyro_misalignment=np.array([8.7e-3, -4.9e-3, 2.8e-3, 6.1e-3, -3.3e-3, 9.4e-3]),
            gravity=9.81744,
            acc_noise=3.3,
            gyro_noise=27.0,
        )
    raise MetaoptError(f"default_truth(preset={preset!r}): unknown preset; use 'paper' or 'xsens'")


# -- protocol kernels ----------------------------------------------------------------------
def smootherstep(tau: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Quintic profile ``(s, ds/dtau)`` on ``tau`` in [0, 1]: s(0)=0, s(1)=1, zero 1st/2nd derivatives at ends."""
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    return s, ds


def _random_unit(rng: np.random.Generator, n: int) -> FloatArray:
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _next_gravity(rng: np.random.Generator, u: FloatArray) -> FloatArray:
    """A unit vector uniform on the sphere band 30-150 degrees from ``u``."""
    lo, hi = np.cos(np.radians(TILT_RANGE_DEG))
    cos_t = rng.uniform(hi, lo)
    psi = rng.uniform(0.0, 2.0 * np.pi)
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    sin_t = np.sqrt(1.0 - cos_t**2)
    return cos_t * u + sin_t * (np.cos(psi) * e1 + np.sin(psi) * e2)


def pose_sequence(rng: np.random.Generator, n_poses: int) -> tuple[Rotation, FloatArray]:
    """Orientations of the ``n_poses + 1`` static periods and the body-frame rotation vectors between them.

    Returns ``(R, rotvecs)``: ``R`` holds ``n_poses + 1`` rotations (body to level frame) and
    ``rotvecs`` (n_poses, 3) the ``phi e`` with ``R[k+1] = R[k] Exp(phi e)``.
    """
    from scipy.spatial.transform import Rotation  # on use: scipy.spatial costs 70 ms at start-up

    z = np.array([0.0, 0.0, 1.0])
    q0 = rng.standard_normal(4)
    R = [Rotation.from_quat(q0 / np.linalg.norm(q0))]
    rotvecs = np.zeros((n_poses, 3))
    for k in range(n_poses):
        u = R[k].inv().apply(z)
        u_next = _next_gravity(rng, u)
        axis = np.cross(u_next, u)  # minimal rotation taking u_next onto u ...
        angle = np.arccos(np.clip(u_next @ u, -1.0, 1.0))
        tilt = Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle)
        twist = Rotation.from_rotvec(u_next * np.radians(rng.uniform(-MAX_TWIST_DEG, MAX_TWIST_DEG)))
        delta = tilt * twist  # ... after a twist about u_next: delta^T u = u_next
        rotvecs[k] = delta.as_rotvec()
        R.append(R[k] * delta)
    return Rotation.concatenate(R), rotvecs


def make_synthetic(
    seed: int | np.random.Generator = 0,
    *,
    n_poses: int = 30,
    rate: float = 100.0,
    t_init: float = 40.0,
    static_duration: tuple[float, float] = (3.0, 8.0),
    motion_duration: tuple[float, float] = (2.0, 4.0),
    gravity: float | None = None,
    truth: ImuTruth | None = None,
    acc_noise: float | None = None,
    gyro_noise: float | None = None,
    noise_scale: float = 1.0,
    dynamic_acc: float = 0.0,
    quantize: bool = True,
    time_jitter: float = 0.0,
    gyro_g_sensitivity: ArrayLike | None = None,
) -> tuple[ImuRecording, ImuTruth]:
    """A synthetic multi-position recording in raw counts, and its true calibration.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        Source of all randomness (same seed, same data).
    n_poses : int
        Static poses after the initial still period (so ``n_poses + 1`` static intervals).
    rate : float
        Sampling rate, Hz.
    t_init : float
        Initial still period, s.
    static_duration, motion_duration : (low, high)
        Uniform ranges of each pose's and each rotation's duration, s.
    gravity : float, optional
        Local gravity, m/s^2; ``truth.gravity`` if None (9.81744, the value used with the
        IMU-TK recording, for both presets).
    truth : ImuTruth, optional
        The calibration to apply; ``default_truth("paper")`` if None.
    acc_noise, gyro_noise : float, optional
        White-noise std per axis in raw counts; ``truth``'s values if None.
    noise_scale : float
        Factor on both noise levels (after ``acc_noise`` / ``gyro_noise``): 3 gives a recording
        three times as noisy as the truth's sensor (the returned truth holds the levels used).
    dynamic_acc : float
        Amplitude of the linear acceleration during motions, m/s^2 (0: pure rotations).
    quantize : bool
        Round to integer counts and clip to the 16-bit range 0..65535.
    time_jitter : float
        Std of Gaussian jitter of the sample times, s (kept strictly increasing).
    gyro_g_sensitivity : (3, 3) array, optional
        A g-sensitivity matrix ``G`` (rad/s per m/s^2, sensor frame): the gyro measures
        ``omega + G f`` with ``f`` the true specific force (default: none).

    Returns
    -------
    (ImuRecording, ImuTruth)
        Raw counts (``acc_units = gyro_units = "counts"``); the truth with ``static_bounds``
        and ``gravity_directions`` filled in.
    """
    from scipy.spatial.transform import Rotation  # on use: scipy.spatial costs 70 ms at start-up

    lo_s, hi_s = static_duration
    lo_m, hi_m = motion_duration
    if not (n_poses >= 1 and rate > 0 and t_init > 0 and 0 < lo_s <= hi_s and 0 < lo_m <= hi_m):
        raise MetaoptError(
            "make_synthetic: need n_poses >= 1, rate > 0, t_init > 0 and 0 < low <= high for the durations"
        )
    if not (np.isfinite(noise_scale) and noise_scale >= 0):
        raise MetaoptError(f"noise_scale={noise_scale!r} must be a finite factor >= 0 on the noise levels")
    if not (0 <= time_jitter < 0.25 / rate):
        raise MetaoptError(f"time_jitter={time_jitter} must be in [0, {0.25 / rate:g}) s (a quarter sample)")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    base = truth if truth is not None else default_truth("paper")
    gravity = float(base.gravity if gravity is None else gravity)
    truth = replace(
        base,
        gravity=gravity,
        acc_noise=float(base.acc_noise if acc_noise is None else acc_noise) * float(noise_scale),
        gyro_noise=float(base.gyro_noise if gyro_noise is None else gyro_noise) * float(noise_scale),
    )

    # schedule: [still t_init][motion 1][pose 1][motion 2][pose 2] ...
    t_static = rng.uniform(lo_s, hi_s, n_poses)
    t_motion = rng.uniform(lo_m, hi_m, n_poses)
    seg = np.empty(2 * n_poses + 1)
    seg[0], seg[1::2], seg[2::2] = t_init, t_motion, t_static
    edges = np.concatenate(([0.0], np.cumsum(seg)))  # segment i spans [edges[i], edges[i+1])
    n = int(np.floor(edges[-1] * rate))
    t = np.arange(n) / rate
    if time_jitter > 0:
        t = t + rng.normal(0.0, time_jitter, n).clip(-0.45 / rate, 0.45 / rate)
    R_pose, rotvecs = pose_sequence(rng, n_poses)
    directions = _random_unit(rng, n_poses)  # world direction of each motion's dynamic acceleration

    # per-sample orientation R(t) = R_k Exp(theta(t) e_k) and body rate theta'(t) e_k
    segment = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, seg.size - 1)
    pose = (segment + 1) // 2  # static pose index of a static segment, the start pose of a motion
    moving = segment % 2 == 1
    motion = (segment - 1) // 2  # valid where moving
    tau = np.where(moving, (t - edges[segment]) / seg[segment], 0.0).clip(0.0, 1.0)
    prof, dprof = smootherstep(tau)
    start_pose = np.where(moving, motion, pose)
    phi_e = np.where(moving[:, None], rotvecs[motion.clip(0)], 0.0)
    R = R_pose[start_pose] * Rotation.from_rotvec(prof[:, None] * phi_e)
    omega = (dprof / np.where(moving, seg[segment], 1.0))[:, None] * phi_e

    lat = np.radians(LATITUDE_DEG)
    omega_earth = EARTH_RATE * np.array([0.0, np.cos(lat), np.sin(lat)])  # level frame: x east, y north, z up
    a_world = np.tile([0.0, 0.0, gravity], (n, 1))
    if dynamic_acc:
        a_world += np.where(moving, dynamic_acc * np.sin(2 * np.pi * tau), 0.0)[:, None] * directions[motion.clip(0)]
    f_body = R.inv().apply(a_world)
    w_body = omega + R.inv().apply(omega_earth)
    if gyro_g_sensitivity is not None:
        w_body = w_body + f_body @ np.asarray(gyro_g_sensitivity, dtype=float).reshape(3, 3).T

    acc = _raw(f_body, truth.acc_K(), truth.acc_bias, truth.acc_noise, rng, quantize)
    gyro = _raw(w_body, truth.gyro_K(), truth.gyro_bias, truth.gyro_noise, rng, quantize)
    static_segments = np.arange(0, seg.size, 2)
    bounds = np.column_stack(
        (
            np.searchsorted(segment, static_segments, side="left"),
            np.searchsorted(segment, static_segments, side="right"),
        )
    ).astype(np.intp)
    gdirs = R_pose.inv().apply(np.array([0.0, 0.0, 1.0]))
    truth = replace(truth, static_bounds=bounds, gravity_directions=gdirs)
    source = f"synthetic(seed={seed})" if not isinstance(seed, np.random.Generator) else "synthetic(rng)"
    return ImuRecording(t=t, acc=acc, gyro=gyro, acc_units="counts", gyro_units="counts", source=source), truth


def _raw(
    a: FloatArray, K: FloatArray, b: FloatArray, noise: float, rng: np.random.Generator, quantize: bool
) -> FloatArray:
    """Inverse model ``y = K^{-1} a + b + n``, optionally rounded and clipped to 16-bit counts."""
    y = np.linalg.solve(K, a.T).T + b
    if noise > 0:
        y = y + rng.normal(0.0, noise, y.shape)
    return np.clip(np.rint(y), 0.0, 65535.0) if quantize else y


def truth_in_accelerometer_frame(truth: ImuTruth, K_acc: FloatArray | None = None) -> FloatArray:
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
