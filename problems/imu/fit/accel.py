"""``imu_accel``: accelerometer calibration against the gravity norm (paper Eq. 6-10).

Seed paper (Sinha and Maurya, PSO and HOD calibration): with ``g = K (l - b)``
(Eq. 6-8, :mod:`problems.imu.model.triad`) the per-sample fitness is (Eq. 9)::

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
  (:mod:`problems.imu.fit.moments`), O(1) per evaluation in the number of samples; its
  residuals are the 10 numbers ``R theta`` with the same sum of squares.
* ``samples="static"`` (default): only samples inside detected static intervals. The model
  ``||a|| = G`` holds only when the sensor is still; during motion the dynamic acceleration
  biases the fit. ``samples="all"`` is the paper's (unstated) reading.

Units: the raw samples keep their unit (counts for the shared Xsens recording); ``G`` and
the calibrated output are in m/s^2; scales are (m/s^2) per raw unit.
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
from problems.imu.data.dataset import DataOptions, Dataset, load_dataset, with_data_options
from problems.imu.fit.bounds import PAPER_ACC_SCALE, data_bounds, paper_bounds
from problems.imu.fit.costs import SQUARED_COST, NormCost, norm_cost
from problems.imu.fit.fixed_order import sample_sums
from problems.imu.fit.moments import NormMoments, coefficients, features
from problems.imu.fit.reports import AccelSolution
from problems.imu.judge import accel as judge
from problems.imu.judge.coverage import check_pose_count, distinct_poses, interval_means
from problems.imu.judge.gravity import with_gravity_sd
from problems.imu.judge.verdict import Uncertainty, Verdict, judgement
from problems.imu.model.triad import (
    PAPER12,
    TRI9,
    TRIAD_MODELS,
    TriadModel,
    gram,
    gram_to_tri9,
    nominal_accelerometer,
    squared_norms,
)
from problems.imu.output.artifacts import accelerometer_calibration, save_calibration_artifacts
from problems.imu.output.calibration import Calibration

FLAT_NOTE = (
    "paper12 model: the norm cost sees K only through K^T K, so 3 directions of the 12 parameters are exactly "
    "flat (K -> R K for any rotation R); the individual scales and misalignments are NOT identifiable. "
    "Read the invariants (biases, K^T K, tri9_equivalent) instead."
)


@register_problem("imu_accel")
class ImuAccel(Problem):
    """Accelerometer calibration against the gravity norm: the paper's Eq. 6-10 and its fixes.

    Parameters
    ----------
    data, data_seed, gyro_data, format, gravity, t_init, static_k, window, min_length, min_intervals
        The data options of :class:`problems.imu.data.dataset.DataOptions` (default: the synthetic
        recording of seed 0; the gyroscope file is unused by this cost).
    model : str
        ``"paper12"`` (default, Eq. 10) or ``"tri9"`` (identifiable upper-triangular model).
    cost : str
        ``"paper"`` (default, mean over samples of Eq. 9), ``"squared"`` or ``"moments"``.
    samples : str
        ``"static"`` (default) or ``"all"``.
    bounds : str
        ``"data"`` (default, :func:`data_bounds`) or ``"paper"`` (the paper's magnitudes).
    """

    single_basin = True  # a least-squares calibration from a data-driven box: restarts find the same answer
    wants_polish = True  # polish=auto: a metaheuristic's result is polished by LM (docs/IMU.md section 5)
    description = "IMU accelerometer calibration against the gravity norm (paper Eq. 6-10; tri9/squared/moments fixes)"

    @with_data_options
    def __init__(
        self,
        *,
        model: str = "paper12",
        cost: str = "paper",
        samples: str = "static",
        bounds: str = "data",
        **data: Any,
    ) -> None:
        self._set_options(model=model, cost=cost, samples=samples, bounds=bounds)  # before any file is read
        options = DataOptions.from_kwargs(data, "imu_accel")
        self._build(load_dataset(options, require_static=self.samples == "static"))

    @classmethod
    def from_dataset(
        cls,
        dataset: Dataset,
        *,
        model: str = "tri9",
        cost: str = "moments",
        samples: str = "static",
        bounds: str = "data",
    ) -> ImuAccel:
        """The problem on an already loaded :class:`~problems.imu.data.dataset.Dataset` (no file is read again)."""
        self = cls.__new__(cls)
        self._set_options(model=model, cost=cost, samples=samples, bounds=bounds)
        self._build(dataset)
        return self

    def _set_options(self, *, model: str, cost: str, samples: str, bounds: str) -> None:
        self._model: TriadModel = TRIAD_MODELS[check_choice("model", model, tuple(TRIAD_MODELS))]
        self._cost: NormCost = norm_cost(cost)
        self.samples = check_choice("samples", samples, ("static", "all"))
        self.bounds = check_choice("bounds", bounds, ("data", "paper"))

    def _build(self, dataset: Dataset) -> None:
        if self.samples == "static" and dataset.static is None:
            raise MetaoptError(dataset.static_error or "no static intervals were found")
        self.dataset = dataset
        self.gravity = self.dataset.gravity
        acc = np.asarray(self.dataset.recording.acc, dtype=float)
        st = self.dataset.static
        self._static_mask = None if st is None else np.asarray(st.mask(acc.shape[0]), dtype=bool)
        self._Y_static: FloatArray | None = None if self._static_mask is None else acc[self._static_mask]
        # one copy of the static samples, not two (samples="static" has a mask: checked above)
        self._Y: FloatArray = acc if self._Y_static is None or self.samples != "static" else self._Y_static
        if st is not None and self._Y_static is not None:  # fewer poses than parameters: refused before any fit
            K0, b0 = nominal_accelerometer(self._Y_static, self.gravity)
            a0 = (interval_means(self._Y_static, st.lengths) - b0) @ K0.T
            self.n_poses = distinct_poses(a0 / np.linalg.norm(a0, axis=1, keepdims=True))
            check_pose_count(self.n_poses, 9, "accelerometer", str(dataset.recording.source))
        self._center = self._Y.mean(axis=0)
        self._F = np.empty((0, 10)) if self._cost.from_moments else features(self._Y - self._center)
        names = self._model.names
        d = len(names)
        nominal_from = self._Y_static if self._Y_static is not None else self._Y
        self._guess_lo, self._guess_hi = data_bounds(nominal_from, self.gravity, d)
        if self.bounds == "data":
            lower, upper = self._guess_lo, self._guess_hi
        else:
            lower, upper = paper_bounds(d, PAPER_ACC_SCALE)
        super().__init__(lower, upper, param_names=names)

    @property
    def model(self) -> str:
        """The ``model`` option: ``"paper12"`` or ``"tri9"``."""
        return self._model.name

    @property
    def triad_model(self) -> TriadModel:
        """The parameterisation of ``K`` (the ``model`` option, looked up once)."""
        return self._model

    @property
    def cost(self) -> str:
        """The ``cost`` option: ``"paper"``, ``"squared"`` or ``"moments"``."""
        return self._cost.name

    # -- the objective -------------------------------------------------------------------
    @property
    def _moments(self) -> NormMoments | None:
        """The data moments of the moments cost, on first use: a report on a fit made elsewhere needs none."""
        if not self._cost.from_moments:
            return None
        got: NormMoments | None = self.__dict__.get("_moments_of_data")
        if got is None:
            got = self._moments_of_data = NormMoments.from_samples(self._Y)
        return got

    @property
    def has_residuals(self) -> bool:
        """Residuals exist for the squared and moments costs, not for the paper's sqrt fitness."""
        return self._cost.least_squares

    def _evaluate(self, X: FloatArray) -> FloatArray:
        K, b = self._model.Kb(X)
        if self._moments is not None:
            return self._moments.cost(K, b, self.gravity)
        # per sample: ||a_i||^2 - G^2 = theta . f(z_i), in a fixed order (not BLAS): the same bits on every CPU
        theta = coefficients(K, b, self._center, self.gravity)
        return sample_sums(theta, self._F, self._cost.per_sample) / self._F.shape[0]  # Eq. 9 (or its square)

    def least_squares_form(self) -> tuple[Problem, str] | None:
        """The squared cost of the same samples for the paper's sqrt cost (same data, same box); else itself."""
        if self._cost.least_squares:
            return self, "the same cost"
        squared = copy.copy(self)  # shares the loaded data and features; only the cost differs
        squared._cost = SQUARED_COST
        squared.__dict__.pop("_evidence", None)  # its evidence names its own cost
        return squared, "the squared cost of the same samples (the paper's sqrt cost is not a sum of squares)"

    def _residuals(self, X: FloatArray) -> FloatArray:
        K, b = self._model.Kb(X)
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
        K, b = self._model.Kb(np.asarray(x, dtype=float)[None, :])
        n2 = squared_norms(K, b, self._Y_static)[0]
        return float(np.sqrt(np.mean((np.sqrt(np.maximum(n2, 0.0)) - self.gravity) ** 2)))

    # -- its own judge and file ------------------------------------------------------------------
    def evidence(self) -> judge.AccelEvidence:
        """What the accelerometer judge reads of this problem (:mod:`problems.imu.judge.accel`), built once: it
        keeps the judge's fit per solution, which the verdict, the uncertainty and the coverage share."""
        got: judge.AccelEvidence | None = self.__dict__.get("_evidence")
        if got is None:
            got = self._evidence = self._new_evidence()
        return got

    def _new_evidence(self) -> judge.AccelEvidence:
        ds = self.dataset
        return judge.AccelEvidence(
            recording=ds.recording,
            static=ds.static,
            static_error=ds.static_error,
            t_init=float(ds.options.t_init),
            gravity=self.gravity,
            model=self._model,
            formulation=f"model={self.model}, cost={self.cost}",
            polish_works=self.has_residuals or self.least_squares_form() is not None,
            gravity_caveat=gravity_caveat(ds),
        )

    def verdict(self, x: ArrayLike) -> Verdict:
        """Residual against the noise floor of the recording, no-fit baseline, one word and the next step."""
        return judge.verdict(self.evidence(), x)

    def uncertainty(self, x: ArrayLike, *, errors: str = "robust") -> Uncertainty:
        """Standard deviation and correlations of the identifiable (tri9 or tri9-equivalent) parameters at ``x``."""
        ds = self.dataset
        return with_gravity_sd(
            judge.uncertainty(self.evidence(), x, errors), ds.gravity, ds.gravity_sd, ds.gravity_source
        )

    def calibration(self, record: RunRecord) -> Calibration:
        """The calibration file's accelerometer section for the record's solution."""
        return Calibration(accelerometer=accelerometer_calibration(self, record))

    def save_artifacts(self, record: RunRecord, outdir: Path) -> list[Path]:
        """Write ``outdir/calibration.yaml`` for the record's solution (:mod:`problems.imu.output.artifacts`)."""
        return save_calibration_artifacts(self, record, Path(outdir))

    def solution_report(self, x: FloatArray) -> AccelSolution:
        """Invariants, static residual, (synthetic data) the truth beside the estimate, verdict and uncertainty."""
        x = np.asarray(x, dtype=float)
        K, b = self._model.Kb(x[None, :])
        Q = gram(K)[0]
        mean_abs_sq = None
        if self._Y_static is not None:
            n2 = squared_norms(K, b, self._Y_static)[0]
            mean_abs_sq = float(np.mean(np.abs(n2 - self.gravity**2)))
        tri = _safe_tri9(Q, b[0])
        flat = not self._model.identifiable  # paper12: report the invariants and the tri9 equivalent
        truth_fields: dict[str, Any] = {}
        truth = self.dataset.truth
        if truth is not None:
            Kt = np.asarray(truth.acc_K(), dtype=float)[None]
            bt = np.asarray(truth.acc_bias, dtype=float)
            Qt = gram(Kt)[0]
            tri_t = gram_to_tri9(Qt, bt)[0]
            truth12 = np.asarray(truth.acc_params12(), dtype=float)
            truth_fields = {
                "truth_bias": bt.tolist(),
                "bias_error": (b[0] - bt).tolist(),
                "KtK_relative_error": float(np.linalg.norm(Q - Qt) / np.linalg.norm(Qt)),
                "truth_tri9": _named(TRI9, tri_t),
                "tri9_error": None if tri is None else _named(TRI9, tri - tri_t),
                "truth_paper12": _named(PAPER12, truth12) if flat else None,
                "truth_static_norm_rms_m_s2": self.static_norm_rms(truth12 if flat else tri_t),
            }
        static = self.dataset.static
        verdict, uncertainty = judgement(self, x)
        cov = judge.pose_coverage(self.evidence(), x)
        return AccelSolution(
            model=self.model,
            cost=self.cost,
            samples=self.samples,
            gravity_m_s2=self.gravity,
            n_samples_used=int(self._Y.shape[0]),
            static_intervals=None if static is None else len(static),
            static_k=None if static is None else float(static.k),
            static_norm_rms_m_s2=self.static_norm_rms(x),
            biases=b[0].tolist(),
            KtK=Q.tolist(),
            static_mean_abs_sq_residual=mean_abs_sq,
            static_detection=self.dataset.static_error if self._Y_static is None else None,
            note=FLAT_NOTE if flat else None,
            tri9_equivalent=_named(TRI9, tri) if flat and tri is not None else None,
            **truth_fields,
            coverage=None if cov is None else cov.to_dict(),
            verdict=verdict,
            uncertainty=uncertainty,
        )


def gravity_caveat(ds: Dataset) -> str | None:
    """The headline's caveat for a gravity taken on trust (``check_gravity=false``), else None."""
    if ds.options.check_gravity or ds.options.gravity is None:
        return None
    return (
        f"check_gravity=false: the scales are only as good as the gravity given, {ds.gravity:g} m/s^2; a gravity "
        "wrong by 0.5 % makes them wrong by 0.5 % at the same residual"
    )


def _named(model: TriadModel, values: FloatArray) -> dict[str, float]:
    return dict(zip(model.names, values.tolist(), strict=True))


def _safe_tri9(Q: FloatArray, b: FloatArray) -> FloatArray | None:
    try:
        return gram_to_tri9(Q[None], b[None])[0]
    except MetaoptError:
        return None


__all__ = ["ImuAccel"]
