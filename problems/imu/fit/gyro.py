"""``imu_gyro``: gyroscope calibration, the paper's Earth-rate fitness and the method that works.

``method="paper"``: the seed paper's Eq. 11-15 (Sinha and Maurya): ``omega = K (y - b)``,
``K = S M`` (:mod:`problems.imu.model.triad`), per-sample fitness
``f = sqrt(| omega_x^2 + omega_y^2 + omega_z^2 - Omega_E^2 |)`` with the Earth rate
``Omega_E = 7.292115e-5 rad/s``, mean over samples (the paper does not say how samples
are combined), 12 parameters in the paper's order. Reproduced faithfully, and
**degenerate for MEMS gyros**: their noise is far above the Earth rate (about 0.0056 rad/s
per sample on the shared Xsens recording, 76 times Omega_E; docs/IMU.md section 3), and during motion
``||omega||`` is not the Earth rate at all, so the fitness is minimised by shrinking the
scale until the noise norm matches Omega_E (with pso at 20,000 evaluations the scales fall to
the lower edge of the data box, 1e-3 of nominal), not by the true calibration (docs/IMU.md section 3).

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

``method="gravity_gsens"``: ``gravity`` with a g-sensitivity matrix ``G`` (raw units per
m/s^2, 9 more parameters ``G_xx, G_xy, ..., G_zz``): the rate is ``K (y - b0 - G (a(t) - a0))``
with ``a(t)`` the calibrated specific force and ``a0`` its still-period mean (so the
still-period bias stays ``b0``); the calibration file holds ``b = b0 - G a0`` and ``G``
(docs/IMU.md section 14). Each candidate's corrected gyro is integrated on its own.

The integration lives in :mod:`problems.imu.model.kinematics`.
Units: gyro raw units (counts or rad/s), scales in rad/s per raw unit, times in s.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError, check_choice
from metaopt.problem import Problem
from metaopt.record import RunRecord
from metaopt.registry import register_problem
from metaopt.space import FloatArray
from problems.imu.constants import EARTH_RATE
from problems.imu.data.dataset import DataOptions, load_dataset, with_data_options
from problems.imu.data.synthetic import truth_in_accelerometer_frame
from problems.imu.fit.accel import ImuAccel
from problems.imu.fit.bounds import (
    GYRO_MISALIGNMENT_HALF_WIDTH,
    MISALIGNMENT_HALF_WIDTH,
    PAPER_GYRO_SCALE,
    paper_bounds,
)
from problems.imu.fit.costs import PAPER_COST, SQUARED_COST
from problems.imu.fit.methods import GyroMethod, gyro_method
from problems.imu.fit.moments import calibrate_accelerometer
from problems.imu.fit.reports import AccelSolution, GyroSolution
from problems.imu.judge import gyro as judge
from problems.imu.judge.coverage import check_gyro_poses, distinct_poses
from problems.imu.judge.verdict import Uncertainty, Verdict, judgement
from problems.imu.model.kinematics import Motions, direction_residual_degrees, gravity_residuals
from problems.imu.model.triad import PAPER12_NAMES, TriadModel, model_of_size, paper_K, squared_norms
from problems.imu.output.artifacts import (
    gyro_accelerometer_calibration,
    gyroscope_calibration,
    save_calibration_artifacts,
)
from problems.imu.output.calibration import Calibration

G_SENSITIVITY_HALF_WIDTH = 2e-3  # rad/s per m/s^2 (about 1.1 deg/s per g; MEMS gyros: 0.01-0.1 deg/s per g)

DEGENERACY_NOTE = (
    "method='paper' (Eq. 11-15) is degenerate for MEMS gyros: the per-sample noise is far above the Earth rate "
    "7.292115e-5 rad/s, and during motion ||omega|| is not the Earth rate, so the fitness is minimised by shrinking "
    "the scale until the noise norm matches the Earth rate, not by the true calibration. Use method='gravity'."
)


@register_problem("imu_gyro")
class ImuGyro(Problem):
    """Gyroscope calibration: the paper's Earth-rate fitness (degenerate) or gravity directions (works).

    Parameters
    ----------
    data, data_seed, gyro_data, format, gravity, t_init, static_k, window, min_length, min_intervals
        The data options of :class:`problems.imu.data.dataset.DataOptions` (default: the synthetic
        recording of seed 0). ``gravity`` is used by the accelerometer step; the initial still
        period ``t_init`` also gives the gyro bias; ``static_k="sweep"`` keeps the k in 2..10
        whose accelerometer fit is best.
    method : str
        ``"paper"`` (default, Eq. 11-15, degenerate: see the module docstring), ``"gravity"``
        (9 parameters), ``"gravity_bias"`` (12 parameters, bias included) or ``"gravity_gsens"``
        (18: ``gravity``'s 9 and a g-sensitivity matrix, docs/IMU.md section 14).
    samples : str
        ``"paper"`` method only: ``"static"`` (default) or ``"all"`` samples.
    acc_params : list of float or None
        Accelerometer calibration to use (9 tri9 or 12 paper12 parameters); None: calibrate here.
        Its frame is the frame of the gyro calibration (the gravity directions are measured in it).
    bounds : str
        ``"data"`` (default): scales around the nominal isotropic scale found by a scan of
        the gravity cost, misalignments +-0.1, bias (``gravity_bias``) the still-period mean
        +- 3 noise standard deviations, or for ``"paper"`` the observed range of the samples
        used with scales from 1e-3 to 2 times nominal (so the degenerate minimum is inside).
        ``"paper"``: the paper's magnitudes.
    """

    single_basin = True  # a least-squares calibration from a data-driven box: restarts find the same answer
    description = "IMU gyroscope calibration: paper Eq. 11-15 Earth-rate fitness (degenerate) or gravity directions"

    @with_data_options
    def __init__(
        self,
        *,
        method: str = "paper",
        samples: str = "static",
        acc_params: list[float] | None = None,
        bounds: str = "data",
        **data: Any,
    ) -> None:
        self._method: GyroMethod = gyro_method(method)
        self.wants_polish = not self._method.earth_rate  # polish=auto: not the paper's degenerate fitness
        self.samples = check_choice("samples", samples, ("static", "all"))
        self.bounds = check_choice("bounds", bounds, ("data", "paper"))
        self._earth_cost = PAPER_COST  # SQUARED_COST: the least-squares form a polish uses
        options = DataOptions.from_kwargs(data, "imu_gyro")
        ds = load_dataset(options, require_static=True)
        t_init = options.t_init
        rec = ds.recording
        if rec.gyro is None:
            raise MetaoptError(
                f"imu_gyro needs gyroscope samples but {rec.source} has none; pass gyro_data=<gyro file>"
            )
        self.dataset, self.gravity = ds, ds.gravity
        t = np.asarray(rec.t, dtype=float)
        acc = np.asarray(rec.acc, dtype=float)
        self._gyro = np.asarray(rec.gyro, dtype=float)
        assert ds.static is not None  # require_static=True
        mask = np.asarray(ds.static.mask(acc.shape[0]), dtype=bool)  # the accelerometer's static samples
        self._static_mask = mask

        # 1. accelerometer calibration and gravity directions
        self.acc_params = self._acc_params(acc_params, acc[mask])
        self.acc_params_given = acc_params is not None
        self.acc_model: TriadModel = model_of_size(self.acc_params.size)
        Ka, ba = self.acc_model.Kb(self.acc_params[None, :])
        self._K_acc, self._b_acc = Ka[0], ba[0]
        # 2. gyro bias from the initial still period
        n_init = int(np.searchsorted(t, t[0] + t_init, side="left"))
        # calibrated specific force (m/s^2) of the still period, a0; a(t) - a0 (N, 3) on first use: only G needs it
        self.specific_force0 = np.einsum("ij,nj->ni", Ka[0], acc[:n_init] - ba[0]).mean(axis=0)
        still = self._gyro[:n_init]
        self.gyro_bias0 = still.mean(axis=0)
        noise = still.std(axis=0)
        # the gyro's poses: inner edges where the gyro still turns trimmed (the detector's window lets motion in)
        st = self.static = ds.static.trimmed_for_gyro(self._gyro, noise, options.window)
        u = np.einsum("ij,kj->ki", Ka[0], st.means(acc) - ba[0])  # the gravity directions of the poses
        self._u = u / np.linalg.norm(u, axis=1, keepdims=True)
        if not self._method.earth_rate:  # fewer poses than parameters: refused before any fit (judge/coverage.py)
            check_gyro_poses(distinct_poses(self._u), len(st), len(self._method.names), str(rec.source))
        # 3. motions between consecutive static intervals
        self._motions = Motions(t, st.starts, st.stops)
        self._features: dict[int | None, tuple[Motions, FloatArray]] = {}  # per transition count, for the bias b0
        self.nominal_scale = self._scan_scale()
        _check_gyro_unit(self.nominal_scale, rec.gyro_units, str(options.gyro_data or options.data))

        names = self._method.names
        if self._method.earth_rate:
            Yp = self._gyro[mask] if self.samples == "static" else self._gyro
            self._Y, self._center = Yp, Yp.mean(axis=0)
            s0 = self.nominal_scale
            if self.bounds == "data":
                lower = np.concatenate([Yp.min(axis=0), np.full(3, 1e-3 * s0), np.full(6, -MISALIGNMENT_HALF_WIDTH)])
                upper = np.concatenate([Yp.max(axis=0), np.full(3, 2.0 * s0), np.full(6, MISALIGNMENT_HALF_WIDTH)])
            else:
                lower, upper = paper_bounds(12, PAPER_GYRO_SCALE)
        else:
            s0 = self.nominal_scale
            lower = np.concatenate([np.full(3, 0.5 * s0), np.full(6, -GYRO_MISALIGNMENT_HALF_WIDTH)])
            upper = np.concatenate([np.full(3, 1.5 * s0), np.full(6, GYRO_MISALIGNMENT_HALF_WIDTH)])
            if self.bounds == "paper":
                lower, upper = paper_bounds(12, PAPER_GYRO_SCALE)
                lower, upper = self._method.free(lower), self._method.free(upper)
            elif self._method.fits_bias:
                half = 3.0 * np.maximum(noise, 1e-12 * np.maximum(1.0, np.abs(self.gyro_bias0)))
                lower = np.concatenate([self.gyro_bias0 - half, lower])
                upper = np.concatenate([self.gyro_bias0 + half, upper])
            if self._method.g_sensitivity:  # G in raw units per m/s^2: G_SENSITIVITY_HALF_WIDTH rad/s per m/s^2
                half_g = G_SENSITIVITY_HALF_WIDTH / s0
                lower = np.concatenate([lower, np.full(9, -half_g)])
                upper = np.concatenate([upper, np.full(9, half_g)])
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
        Gauss-Newton steps in ``log s`` on all transitions refine it (forward-difference
        derivative, the point and its neighbour in one batch of 2; a step is kept where it
        lowers the cost, else halved; ``s`` stays within one grid spacing of the grid's best)
        until a step is below 1e-7. About 6 batches of 2 candidates instead of two linear
        grids of 36 and 21 candidates to 0.1 % (the scan was half the in-process time).
        """
        grid = np.logspace(-8, 2, 61)
        cost = self._gravity_cost(self._isotropic(grid), first=8)
        best = float(grid[np.argmin(np.where(np.isfinite(cost), cost, np.inf))])
        spacing = np.log(grid[1] / grid[0])
        u_lo, u_hi = np.log(best) - spacing, np.log(best) + spacing
        eps = 1e-6

        def probe(u: float) -> tuple[float, FloatArray, FloatArray]:
            e = self._gravity_e(self._isotropic(np.exp([u, u + eps]))).reshape(2, -1)
            return float(e[0] @ e[0]), e[0], (e[1] - e[0]) / eps

        u = np.log(best)
        c, r, d = probe(u)
        for _ in range(40):
            step = -float(d @ r) / max(float(d @ d), 1e-300)
            for _ in range(8):  # halve until the cost drops
                u_new = float(np.clip(u + step, u_lo, u_hi))
                if u_new == u:
                    break
                c_new, r_new, d_new = probe(u_new)
                if c_new < c:
                    break
                step *= 0.5
            else:
                break
            if u_new == u or c_new >= c:
                break
            moved = abs(u_new - u)
            u, c, r, d = u_new, c_new, r_new, d_new
            if moved < 1e-7:
                break
        return float(np.exp(u))

    def _isotropic(self, s: FloatArray) -> FloatArray:
        """paper12 parameters (n, 12) of isotropic scales ``s`` (n,), no misalignment, still-period bias."""
        s = np.asarray(s, dtype=float)
        P = np.zeros((s.size, 12))
        P[:, 0:3] = self.gyro_bias0
        P[:, 3:6] = s[:, None]
        return P

    @property
    def _specific_force(self) -> FloatArray:
        """``a(t) - a0`` (N, 3), m/s^2: what a g-sensitivity matrix multiplies (computed once, on first use)."""
        got: FloatArray | None = self.__dict__.get("_specific_force_of_data")
        if got is None:
            acc = np.asarray(self.dataset.recording.acc, dtype=float)
            a_cal = np.einsum("ij,nj->ni", self._K_acc, acc - self._b_acc)
            got = self._specific_force_of_data = a_cal - self.specific_force0
        return got

    # -- the objective ----------------------------------------------------------------------
    @property
    def method(self) -> str:
        """The ``method`` option: ``"paper"``, ``"gravity"`` or ``"gravity_bias"``."""
        return self._method.name

    @property
    def gyro_method(self) -> GyroMethod:
        """The method (the ``method`` option, looked up once)."""
        return self._method

    def _params12(self, X: FloatArray) -> FloatArray:
        return self._method.params12(X, self.gyro_bias0)

    def _gravity_e(self, P12: FloatArray, first: int | None = None) -> FloatArray:
        K, b = paper_K(P12)
        if np.all(b == self.gyro_bias0):  # the still-period bias (method gravity, the scan): precomputed sums
            got = self._features.get(first)
            if got is None:
                motions = self._motions if first is None else self._motions.first(first)
                got = self._features[first] = (motions, motions.step_features(self._gyro, self.gyro_bias0))
            motions, features = got
            R = motions.rotations(K, b, self._gyro, features)
        else:
            motions = self._motions if first is None else self._motions.first(first)
            R = motions.rotations(K, b, self._gyro)
        return gravity_residuals(R, self._u[: motions.n + 1])

    def _e(self, X: FloatArray) -> FloatArray:
        """Residuals (n, P, 3) of candidates ``X`` (n, d) of a gravity method, ``G`` applied when it has one."""
        G = self._method.g_matrix(X)
        P12 = self._params12(X)
        if G is None:
            return self._gravity_e(P12)
        K, b = paper_K(P12)
        out = np.empty((X.shape[0], self._motions.n, 3))
        for i in range(X.shape[0]):  # the corrected gyro differs per candidate: one integration each
            gyro = self._gyro - self._specific_force @ G[i].T
            out[i] = gravity_residuals(self._motions.rotations(K[i : i + 1], b[i : i + 1], gyro), self._u)[0]
        return out

    def _gravity_cost(self, P12: FloatArray, first: int | None = None) -> FloatArray:
        e = self._gravity_e(P12, first)
        return np.einsum("npi,npi->n", e, e) / e.shape[1]

    @property
    def has_residuals(self) -> bool:
        """The gravity methods are least squares; the paper's sqrt fitness is not (its squared form is)."""
        return not self._method.earth_rate or self._earth_cost.least_squares

    def least_squares_form(self) -> tuple[Problem, str] | None:
        """The paper method's squared Earth-rate cost of the same samples (still degenerate); else itself."""
        if self.has_residuals:
            return self, "the same cost"
        squared = copy.copy(self)
        squared._earth_cost = SQUARED_COST
        return squared, "the squared Earth-rate cost of the same samples (as degenerate as the paper's)"

    def _evaluate(self, X: FloatArray) -> FloatArray:
        if self._method.earth_rate:
            K, b = paper_K(X)
            return self._earth_cost.mean(squared_norms(K, b, self._Y, self._center), EARTH_RATE)
        e = self._e(X)
        return np.einsum("npi,npi->n", e, e) / e.shape[1]

    def _residuals(self, X: FloatArray) -> FloatArray:
        if self._method.earth_rate:
            K, b = paper_K(X)
            n2 = squared_norms(K, b, self._Y, self._center)
            return (n2 - EARTH_RATE**2) / np.sqrt(n2.shape[1])
        e = self._e(X)
        return e.reshape(e.shape[0], -1) / np.sqrt(e.shape[1])

    # -- reports -----------------------------------------------------------------------------
    def initial_guess(self) -> FloatArray:
        """Nominal isotropic scale, no misalignment, the still-period bias (d,)."""
        x = np.concatenate([self.gyro_bias0, np.full(3, self.nominal_scale), np.zeros(6)])
        x = self._method.free(x)
        if self._method.g_sensitivity:
            x = np.concatenate([x, np.zeros(9)])
        return np.clip(x, self.lower, self.upper)

    def direction_residuals_deg(self, x: FloatArray) -> FloatArray:
        """Angle (degrees) between predicted and measured gravity direction per transition (P,)."""
        x = np.asarray(x, dtype=float)[None, :]
        if self._method.earth_rate:
            return direction_residual_degrees(self._gravity_e(self._params12(x)))[0]
        return direction_residual_degrees(self._e(x))[0]

    def g_matrix(self, x: ArrayLike) -> FloatArray | None:
        """The g-sensitivity matrix (3, 3) of a solution (raw units per m/s^2), or None for a method without."""
        G = self._method.g_matrix(np.asarray(x, dtype=float)[None, :])
        return None if G is None else G[0]

    def constant_bias(self, x: ArrayLike) -> FloatArray:
        """The constant part ``b`` (3,) of the bias ``b + G a(t)`` (raw units): ``b0 - G a0``, or ``b0`` without G."""
        P12 = self._params12(np.asarray(x, dtype=float)[None, :])[0]
        G = self.g_matrix(x)
        if G is None:
            return P12[:3]
        return np.asarray(P12[:3] - G @ self.specific_force0, dtype=float)

    # -- its own judge and file ------------------------------------------------------------------
    def evidence(self) -> judge.GyroEvidence:
        """What the gyroscope judge reads of this problem (:mod:`problems.imu.judge.gyro`), built once: it keeps
        the judge's fit per solution, which the verdict and the uncertainty share."""
        got: judge.GyroEvidence | None = self.__dict__.get("_evidence")
        if got is None:
            got = self._evidence = self._new_evidence()
        return got

    def _new_evidence(self) -> judge.GyroEvidence:
        ds = self.dataset
        return judge.GyroEvidence(
            recording=ds.recording,
            static=self.static,
            t_init=float(ds.options.t_init),
            gravity=self.gravity,
            acc_K=self._K_acc,
            acc_b=self._b_acc,
            names=self._method.names,
            formulation=f"method={self.method}",
            degenerate=self._method.earth_rate,
            fits_bias=self._method.fits_bias,
            params12=self._params12,
            residuals_deg=self.direction_residuals_deg,
            baseline_x=self.initial_guess(),
            specific_force=self._specific_force if self._method.g_sensitivity else None,
            motions=self._motions,
        )

    def verdict(self, x: ArrayLike) -> Verdict:
        """Direction residual against the noise floor of the recording, no-fit baseline, one word, next step."""
        return judge.verdict(self.evidence(), x)

    def uncertainty(self, x: ArrayLike, *, errors: str = "robust") -> Uncertainty:
        """Standard deviation and correlations of the parameters at ``x`` (the gravity methods; paper raises)."""
        return judge.uncertainty(self.evidence(), x, errors)

    def accelerometer_report(self) -> AccelSolution:
        """The accelerometer step judged as an ``imu_accel`` problem on the same (already loaded) data (once:
        the run's summary and its calibration file both show it)."""
        report = self.__dict__.get("_accelerometer_report")
        if report is None:
            report = ImuAccel.from_dataset(self.dataset, model=self.acc_model.name).solution_report(self.acc_params)
            self.__dict__["_accelerometer_report"] = report
        return report

    def calibration(self, record: RunRecord) -> Calibration:
        """The calibration file's sections: the gyroscope and, for the gravity methods, the accelerometer it used."""
        gyro = gyroscope_calibration(self, record)
        if self._method.earth_rate:
            return Calibration(gyroscope=gyro)
        acc = gyro_accelerometer_calibration(self, self.accelerometer_report())
        return Calibration(accelerometer=acc, gyroscope=gyro)

    def save_artifacts(self, record: RunRecord, outdir: Path) -> list[Path]:
        """Write ``outdir/calibration.yaml`` for the record's solution (:mod:`problems.imu.output.artifacts`)."""
        return save_calibration_artifacts(self, record, Path(outdir))

    def solution_report(self, x: FloatArray) -> GyroSolution:
        """Direction residuals per transition, the accelerometer step, warnings and truth."""
        x = np.asarray(x, dtype=float)
        P12 = self._params12(x[None, :])[0]
        ang = self.direction_residuals_deg(x)
        paper: dict[str, Any] = {}
        if self._method.earth_rate:
            K, b = paper_K(x[None, :])
            n2 = squared_norms(K, b, self._gyro[self._static_mask])[0]
            paper = {
                "note": DEGENERACY_NOTE,
                "mean_static_rate_norm_rad_s": float(np.mean(np.sqrt(np.maximum(n2, 0.0)))),
                "earth_rate_rad_s": EARTH_RATE,
                "scale_over_nominal": (P12[3:6] / self.nominal_scale).tolist(),
            }
        truth_fields: dict[str, Any] = {}
        truth = self.dataset.truth
        if truth is not None:
            t12 = truth_in_accelerometer_frame(truth, self._K_acc)
            truth_fields = {
                "truth_params12_sensor_frame": dict(zip(PAPER12_NAMES, truth.gyro_params12().tolist(), strict=True)),
                "truth_params12": dict(zip(PAPER12_NAMES, t12.tolist(), strict=True)),
                "params12_error": dict(zip(PAPER12_NAMES, (P12 - t12).tolist(), strict=True)),
                "truth_direction_residual_rms_deg": float(
                    np.sqrt(np.mean(direction_residual_degrees(self._gravity_e(t12[None]))[0] ** 2))
                ),
            }
        static = self.dataset.static
        assert static is not None  # the gyro problem requires static intervals
        verdict, uncertainty = judgement(self, x)
        return GyroSolution(
            method=self.method,
            static_intervals=len(static),
            static_k=float(static.k),
            transitions=int(ang.size),
            direction_residual_rms_deg=float(np.sqrt(np.mean(ang**2))),
            direction_residual_max_deg=float(ang.max()),
            direction_residual_deg=[round(float(v), 4) for v in ang],
            gyro_params12=dict(zip(PAPER12_NAMES, P12.tolist(), strict=True)),
            gyro_bias_still_period=self.gyro_bias0.tolist(),
            nominal_scale=self.nominal_scale,
            acc_params=self.acc_params.tolist(),
            accelerometer_verdict=None if self._method.earth_rate else self.accelerometer_report().verdict,
            **paper,
            **truth_fields,
            verdict=verdict,
            uncertainty=uncertainty,
        )


def _check_gyro_unit(scale: float, units: str | None, source: str) -> None:
    """Refuse SI gyro data whose best isotropic scale says they are in another unit (deg/s taken for rad/s)."""
    if units != "rad/s":
        return
    for factor, unit in ((np.pi / 180.0, "deg/s"), (180.0 / np.pi, "a unit 57 times smaller than rad/s")):
        if abs(scale / factor - 1.0) < 0.1:
            raise MetaoptError(
                f"{source}: the gyroscope samples were read as rad/s, but the rotations between the static poses "
                f"match them only when scaled by {scale:.4g} (about {factor:.4g}): they look like {unit}; pass "
                "gyro_units='deg/s' (problem.gyro_units=deg/s), or check the unit in the file's header"
            )


__all__ = ["ImuGyro"]
