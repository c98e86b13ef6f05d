"""``imu_accel``: accelerometer calibration against the gravity norm (paper Eq. 6-10).

Seed paper (Sinha and Maurya, PSO and HOD calibration): with ``g = K (l - b)``
(Eq. 6-8, :mod:`problems.imu.model`) the per-sample fitness is (Eq. 9)::

    f = sqrt(| g_x^2 + g_y^2 + g_z^2 - G^2 |)

over the 12 parameters of Eq. 10. The paper does not say how samples are combined; this
problem takes the **mean over samples** (``cost="paper"``). Options beside the paper:

* ``model="tri9"``: the identifiable upper-triangular model of Tedaldi et al. (ICRA 2014).
  The 12-parameter model has 3 exactly flat directions (docs/IMU.md section 2), so its
  individual scales and misalignments are not measurements; :meth:`ImuAccel.solution_report`
  reports its invariants (biases, ``K^T K``) instead.
* ``cost="squared"``: ``mean_i (||K (y_i - b)||^2 - G^2)^2``, Tedaldi's least-squares form;
  residuals ``r_i = (||a_i||^2 - G^2) / sqrt(N)`` are exposed for least-squares solvers.
* ``cost="moments"``: the same value from precomputed data moments
  (:mod:`problems.imu.moments`), O(1) per evaluation in the number of samples; its
  residuals are the 10 numbers ``R theta`` with the same sum of squares.
* ``samples="static"`` (default): only samples inside detected static intervals. The model
  ``||a|| = G`` holds only when the sensor is still; during motion the dynamic acceleration
  biases the fit. ``samples="all"`` is the paper's (unstated) reading.

Units: the raw samples keep their unit (counts for the shared Xsens recording); ``G`` and
the calibrated output are in m/s^2; scales are (m/s^2) per raw unit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from metaopt.errors import MetaoptError
from metaopt.problem import Problem
from metaopt.registry import register_problem
from metaopt.space import FloatArray
from problems.imu.model import (
    gram,
    gram_to_tri9,
    param_names,
    params_to_Kb,
    squared_norms,
)
from problems.imu.moments import NormMoments, coefficients, features

STANDARD_GRAVITY = 9.80665  # m/s^2, used for recorded data when no local value is given
MISALIGNMENT_HALF_WIDTH = 0.05  # "data" bounds: misalignments in [-0.05, 0.05]
SCALE_FACTOR_RANGE = (0.5, 1.5)  # "data" bounds: scales in this multiple of the nominal value
SWEEP_KS = tuple(range(2, 11))  # static_k="sweep": the thresholds of Tedaldi et al.
_CHUNK_FLOATS = 4_000_000  # candidates x samples per chunk of the direct costs (32 MB)

# "paper" bounds: the magnitudes of the paper's Tables 2 and 3 (biases about 31400-33700
# counts, accelerometer scale about 0.006, gyro scale about 0.0002). The paper prints no
# search box; this preset is a box around those magnitudes.
PAPER_BIAS = (30000.0, 35000.0)
PAPER_ACC_SCALE = (0.001, 0.01)
PAPER_GYRO_SCALE = (2e-5, 2e-3)
PAPER_MISALIGNMENT = 0.1

FLAT_NOTE = (
    "paper12 model: the norm cost sees K only through K^T K, so 3 directions of the 12 parameters are exactly "
    "flat (K -> R K for any rotation R); the individual scales and misalignments are NOT identifiable. "
    "Read the invariants (biases, K^T K, tri9_equivalent) instead."
)


def _choice(name: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise MetaoptError(f"option {name}={value!r} is not valid; choose one of {', '.join(map(repr, choices))}")
    return value


@dataclass(frozen=True)
class Dataset:
    """A loaded recording with its static intervals and local gravity (shared by the IMU problems)."""

    recording: Any  # problems.imu.data.ImuRecording
    truth: Any  # problems.imu.synthetic.ImuTruth or None
    gravity: float
    static: Any  # problems.imu.static.StaticIntervals or None
    static_error: str | None  # why detection failed, when it did


def load_dataset(
    data: str,
    *,
    data_seed: int,
    gyro_data: str | None,
    format: str,
    gravity: float | None,
    t_init: float,
    static_k: float | str,
    window: int,
    min_length: int,
    min_intervals: int,
    require_static: bool,
) -> Dataset:
    """Load ``data`` ("synthetic" or a file path), resolve gravity, detect static intervals.

    Synthetic data are generated with an initial still period of ``t_init`` seconds.

    ``gravity=None`` means the synthetic truth's value for synthetic data, else the standard
    9.80665 m/s^2 (the shared Xsens recording needs 9.81744: pass it).

    ``static_k="sweep"`` tries k = 2..10 (:func:`problems.imu.static.detect_static_sweep`),
    fits the tri9 accelerometer model on each set of static samples and keeps the k with
    the smallest mean squared cost (a mean over samples, so sets of different sizes compare),
    as Tedaldi et al. and IMU-TK do (docs/IMU.md section 4).
    """
    from problems.imu.static import detect_static, detect_static_sweep

    truth = None
    if data == "synthetic":
        from problems.imu.synthetic import make_synthetic

        # the synthetic initial still period lasts t_init, the period the detector assumes
        rec, truth = make_synthetic(seed=int(data_seed), t_init=float(t_init))
    else:
        from problems.imu.data import load_recording

        rec = load_recording(data, gyro_data, format=format)
    if gravity is None:
        g = float(truth.gravity) if truth is not None else STANDARD_GRAVITY
    else:
        g = float(gravity)
    if not (np.isfinite(g) and g > 0):
        raise MetaoptError(f"gravity must be a positive number of m/s^2, got {gravity!r}")
    static, err = None, None
    detect: dict[str, Any] = {
        "t_init": t_init,
        "window": window,
        "min_length": min_length,
        "min_intervals": min_intervals,
    }
    try:
        if isinstance(static_k, str):
            if static_k != "sweep":
                raise MetaoptError(f"static_k={static_k!r} must be a number (Tedaldi et al. use 2..10) or 'sweep'")
            acc = np.asarray(rec.acc, dtype=float)
            found = detect_static_sweep(rec.t, acc, ks=SWEEP_KS, **detect)
            costs = [calibrate_accelerometer(acc[f.mask(acc.shape[0])], g)[1] for f in found]
            static = found[int(np.argmin(costs))]
        else:
            static = detect_static(rec.t, rec.acc, k=float(static_k), **detect)
    except MetaoptError as exc:
        if require_static:
            raise
        err = str(exc)
    return Dataset(rec, truth, g, static, err)


def calibrate_accelerometer(acc_static: FloatArray, gravity: float) -> tuple[FloatArray, float]:
    """tri9 accelerometer parameters (9,) and their mean squared norm cost, by LM on static samples.

    Solved in the unit cube of :func:`data_bounds` (``trf``, the box as
    bounds) from its centre, on the 10 moment residuals (O(1) per evaluation).
    """
    lo, hi = data_bounds(acc_static, gravity, 9)
    mom = NormMoments.from_samples(acc_static)
    width = hi - lo

    def fun(u: FloatArray) -> FloatArray:
        K, b = params_to_Kb((lo + u * width)[None, :], "tri9")
        return mom.residuals(K, b, gravity)[0]

    sol = least_squares(fun, np.full(9, 0.5), bounds=(0.0, 1.0), xtol=1e-12, ftol=1e-12, gtol=1e-12)
    x = np.asarray(lo + sol.x * width)
    return x, float(2.0 * sol.cost)  # scipy's cost is half the sum of squares


def data_bounds(Y: FloatArray, gravity: float, d: int) -> tuple[FloatArray, FloatArray]:
    """The "data" box for ``d`` (9 or 12) parameters from samples ``Y`` (N, 3) in raw units.

    Bias of each axis inside the observed range of that axis; scale in
    ``SCALE_FACTOR_RANGE`` times the nominal ``2 G / (max - min)`` (an axis pointing up and
    down spans ``2 G``); misalignments in ``+-MISALIGNMENT_HALF_WIDTH``. Works on raw counts
    of any sensor and on SI data alike.
    """
    lo, hi = Y.min(axis=0), Y.max(axis=0)
    span = hi - lo
    if np.any(span <= 0):
        raise MetaoptError("an accelerometer axis is constant over the samples used; the data cannot calibrate it")
    s0 = 2.0 * gravity / span
    m = d - 6
    lower = np.concatenate([lo, SCALE_FACTOR_RANGE[0] * s0, np.full(m, -MISALIGNMENT_HALF_WIDTH)])
    upper = np.concatenate([hi, SCALE_FACTOR_RANGE[1] * s0, np.full(m, MISALIGNMENT_HALF_WIDTH)])
    return lower, upper


def paper_bounds(d: int, scale: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    """The "paper" preset box for ``d`` parameters (see the module constants)."""
    m = d - 6
    lower = np.concatenate([np.full(3, PAPER_BIAS[0]), np.full(3, scale[0]), np.full(m, -PAPER_MISALIGNMENT)])
    upper = np.concatenate([np.full(3, PAPER_BIAS[1]), np.full(3, scale[1]), np.full(m, PAPER_MISALIGNMENT)])
    return lower, upper


def norm_costs(n2: FloatArray, G: float, cost: str) -> FloatArray:
    """Per-candidate cost (n,) from squared norms ``n2`` (n, N): "paper" mean sqrt fitness, else squared."""
    e = n2 - G * G  # a new (n, N) array: the in-place steps below touch nothing of the caller's
    if cost == "paper":
        np.abs(e, out=e)
        return np.sqrt(e, out=e).mean(axis=1)  # Eq. 9, mean over samples
    return np.einsum("ij,ij->i", e, e) / e.shape[1]


@register_problem("imu_accel")
class ImuAccel(Problem):
    """Accelerometer calibration against the gravity norm: the paper's Eq. 6-10 and its fixes.

    Parameters
    ----------
    data : str
        ``"synthetic"`` (default: :func:`problems.imu.synthetic.make_synthetic` with seed
        ``data_seed``) or the path of a recording.
    data_seed : int
        Seed of the synthetic recording (default 0).
    gyro_data : str or None
        Optional separate gyroscope file (passed to ``load_recording``; unused by the cost).
    format : str
        File format for ``load_recording`` (default ``"auto"``).
    model : str
        ``"paper12"`` (default, Eq. 10) or ``"tri9"`` (identifiable upper-triangular model).
    cost : str
        ``"paper"`` (default, mean over samples of Eq. 9), ``"squared"`` or ``"moments"``.
    samples : str
        ``"static"`` (default) or ``"all"``.
    gravity : float or None
        Local gravity in m/s^2; None: the synthetic truth's value, else 9.80665.
    t_init, static_k, window, min_length, min_intervals
        Static-interval detection (docs/IMU.md section 4): initial still period in s,
        threshold factor k (or ``"sweep"``: the best of 2..10, see :func:`load_dataset`),
        variance window in samples, shortest interval in samples, fewest intervals
        accepted. Defaults 50.0, 6.0, 101, 100, 12.
    bounds : str
        ``"data"`` (default, :func:`data_bounds`) or ``"paper"`` (the paper's magnitudes).
    """

    description = "IMU accelerometer calibration against the gravity norm (paper Eq. 6-10; tri9/squared/moments fixes)"

    def __init__(
        self,
        data: str = "synthetic",
        data_seed: int = 0,
        gyro_data: str | None = None,
        format: str = "auto",
        model: str = "paper12",
        cost: str = "paper",
        samples: str = "static",
        gravity: float | None = None,
        t_init: float = 50.0,
        static_k: float | str = 6.0,
        window: int = 101,
        min_length: int = 100,
        min_intervals: int = 12,
        bounds: str = "data",
    ) -> None:
        self.model = _choice("model", model, ("paper12", "tri9"))
        self.cost = _choice("cost", cost, ("paper", "squared", "moments"))
        self.samples = _choice("samples", samples, ("static", "all"))
        self.bounds = _choice("bounds", bounds, ("data", "paper"))
        self.dataset = load_dataset(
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
            require_static=self.samples == "static",
        )
        self.gravity = self.dataset.gravity
        acc = np.asarray(self.dataset.recording.acc, dtype=float)
        st = self.dataset.static
        self._static_mask = None if st is None else np.asarray(st.mask(acc.shape[0]), dtype=bool)
        self._Y = acc[self._static_mask] if self.samples == "static" else acc
        self._Y_static = acc[self._static_mask] if self._static_mask is not None else None
        self._center = self._Y.mean(axis=0)
        self._moments = NormMoments.from_samples(self._Y) if self.cost == "moments" else None
        self._F = features(self._Y - self._center) if self._moments is None else np.empty((0, 10))
        names = param_names(self.model)
        d = len(names)
        nominal_from = self._Y_static if self._Y_static is not None else self._Y
        self._guess_lo, self._guess_hi = data_bounds(nominal_from, self.gravity, d)
        if self.bounds == "data":
            lower, upper = self._guess_lo, self._guess_hi
        else:
            lower, upper = paper_bounds(d, PAPER_ACC_SCALE)
        super().__init__(lower, upper, param_names=names)

    # -- the objective -------------------------------------------------------------------
    @property
    def has_residuals(self) -> bool:
        """Residuals exist for the squared and moments costs, not for the paper's sqrt fitness."""
        return self.cost != "paper"

    def _evaluate(self, X: FloatArray) -> FloatArray:
        K, b = params_to_Kb(X, self.model)
        if self._moments is not None:
            return self._moments.cost(K, b, self.gravity)
        # per sample: ||a_i||^2 - G^2 = theta . f(z_i), one matrix product per chunk of samples
        theta = coefficients(K, b, self._center, self.gravity)
        total = np.zeros(X.shape[0])
        step = max(1, _CHUNK_FLOATS // X.shape[0])
        for s0 in range(0, self._F.shape[0], step):
            excess = theta @ self._F[s0 : s0 + step].T
            total += (np.sqrt(np.abs(excess)) if self.cost == "paper" else excess * excess).sum(axis=1)
        return total / self._F.shape[0]  # Eq. 9 (or its square) averaged over samples

    def _residuals(self, X: FloatArray) -> FloatArray:
        K, b = params_to_Kb(X, self.model)
        if self._moments is not None:
            return self._moments.residuals(K, b, self.gravity)
        theta = coefficients(K, b, self._center, self.gravity)
        return (theta @ self._F.T) / np.sqrt(self._F.shape[0])

    # -- helpers for solvers and reports ---------------------------------------------------
    def initial_guess(self) -> FloatArray:
        """A data-driven start (d,): bias at the middle of each axis' range, nominal scale, no misalignment."""
        mid = 0.5 * (self._guess_lo + self._guess_hi)
        mid[6:] = 0.0
        return np.clip(mid, self.lower, self.upper)

    def static_norm_rms(self, x: FloatArray) -> float | None:
        """RMS of ``||a|| - G`` (m/s^2) over the static samples for parameters ``x``; None without them."""
        if self._Y_static is None:
            return None
        K, b = params_to_Kb(np.asarray(x, dtype=float)[None, :], self.model)
        n2 = squared_norms(K, b, self._Y_static)[0]
        return float(np.sqrt(np.mean((np.sqrt(np.maximum(n2, 0.0)) - self.gravity) ** 2)))

    def save_artifacts(self, x: FloatArray, outdir: Path) -> list[Path]:
        """Write ``outdir/calibration.yaml`` for ``x`` (:mod:`problems.imu.artifacts`); return its path."""
        from problems.imu.artifacts import save_calibration_artifacts

        return save_calibration_artifacts(self, np.asarray(x, dtype=float), Path(outdir))

    def solution_report(self, x: FloatArray) -> dict[str, Any]:
        """Invariants, static residual, and (synthetic data) the truth beside the estimate."""
        x = np.asarray(x, dtype=float)
        K, b = params_to_Kb(x[None, :], self.model)
        Q = gram(K)[0]
        rep: dict[str, Any] = {
            "model": self.model,
            "cost": self.cost,
            "samples": self.samples,
            "gravity_m_s2": self.gravity,
            "n_samples_used": int(self._Y.shape[0]),
            "static_intervals": None if self.dataset.static is None else len(self.dataset.static),
            "static_k": None if self.dataset.static is None else self.dataset.static.k,
            "static_norm_rms_m_s2": self.static_norm_rms(x),
            "biases": b[0].tolist(),
            "KtK": Q.tolist(),
        }
        if self._Y_static is not None:
            n2 = squared_norms(K, b, self._Y_static)[0]
            rep["static_mean_abs_sq_residual"] = float(np.mean(np.abs(n2 - self.gravity**2)))
        else:
            rep["static_detection"] = self.dataset.static_error
        tri = _safe_tri9(Q, b[0])
        if self.model == "paper12":
            rep["note"] = FLAT_NOTE
            rep["tri9_equivalent"] = None if tri is None else dict(zip(param_names("tri9"), tri.tolist(), strict=True))
        truth = self.dataset.truth
        if truth is not None:
            Kt = np.asarray(truth.acc_K(), dtype=float)[None]
            bt = np.asarray(truth.acc_bias, dtype=float)
            Qt = gram(Kt)[0]
            tri_t = gram_to_tri9(Qt, bt)[0]
            rep["truth_bias"] = bt.tolist()
            rep["bias_error"] = (b[0] - bt).tolist()
            rep["KtK_relative_error"] = float(np.linalg.norm(Q - Qt) / np.linalg.norm(Qt))
            rep["truth_tri9"] = dict(zip(param_names("tri9"), tri_t.tolist(), strict=True))
            if tri is not None:
                rep["tri9_error"] = dict(zip(param_names("tri9"), (tri - tri_t).tolist(), strict=True))
            if self.model == "paper12":
                rep["truth_paper12"] = dict(
                    zip(param_names("paper12"), np.asarray(truth.acc_params12(), dtype=float).tolist(), strict=True)
                )
            rep["truth_static_norm_rms_m_s2"] = self.static_norm_rms(
                truth.acc_params12() if self.model == "paper12" else tri_t
            )
        return rep


def _safe_tri9(Q: FloatArray, b: FloatArray) -> FloatArray | None:
    try:
        return gram_to_tri9(Q[None], b[None])[0]
    except MetaoptError:
        return None


__all__ = [
    "Dataset",
    "ImuAccel",
    "calibrate_accelerometer",
    "data_bounds",
    "load_dataset",
    "norm_costs",
    "paper_bounds",
]
