"""``imu_accel``: the paper's cost, the identifiable model, LM recovery of the synthetic truth, real data."""

import numpy as np
import pytest

from conftest import xsens_dir
from metaopt import minimize
from metaopt.errors import MetaoptError
from metaopt.optimizers.lm import LevenbergMarquardt
from problems.imu.fit.accel import ImuAccel
from problems.imu.model.triad import gram, gram_to_tri9, paper_K


@pytest.fixture(scope="module")
def problems():
    return {(m, c): ImuAccel(model=m, cost=c) for m in ("paper12", "tri9") for c in ("paper", "squared", "moments")}


def _points(p, n=12, seed=0):
    return np.random.default_rng(seed).uniform(p.lower, p.upper, (n, p.dim))


def test_defaults_and_names(problems):
    p = problems[("paper12", "paper")]
    assert p.dim == 12 and p.param_names[:3] == ("b_x", "b_y", "b_z") and p.param_names[-1] == "a_yx"
    assert problems[("tri9", "squared")].dim == 9
    assert not p.has_residuals and problems[("tri9", "moments")].has_residuals
    assert p.gravity == pytest.approx(9.81744)  # the synthetic truth's gravity when gravity=None
    truth = p.dataset.truth
    x12 = truth.acc_params12()
    assert np.all((x12 >= p.lower) & (x12 <= p.upper)), "the data box must contain the truth"


def test_paper_cost_is_mean_of_eq9(problems):
    p = problems[("paper12", "paper")]
    X = _points(p, 3)
    K, b = paper_K(X)
    a = np.einsum("nij,nsj->nsi", K, p._Y[None] - b[:, None])
    expected = np.mean(np.sqrt(np.abs(np.sum(a**2, axis=-1) - p.gravity**2)), axis=1)
    np.testing.assert_allclose(p.evaluate(X), expected, rtol=1e-10)


@pytest.mark.parametrize("model", ["paper12", "tri9"])
@pytest.mark.parametrize("cost", ["paper", "squared", "moments"])
def test_batch_equals_row_by_row(problems, model, cost):
    p = problems[(model, cost)]
    X = _points(p, 8, seed=1)
    np.testing.assert_allclose(p.evaluate(X), [p.evaluate(x)[0] for x in X], rtol=1e-12)


@pytest.mark.parametrize("model", ["paper12", "tri9"])
def test_moments_cost_equals_direct_and_residuals_sum(problems, model):
    sq, mo = problems[(model, "squared")], problems[(model, "moments")]
    guess = sq.initial_guess()
    rng = np.random.default_rng(2)
    X = guess + rng.uniform(-0.02, 0.02, (20, sq.dim)) * (sq.upper - sq.lower)  # near and far from the optimum
    X = np.clip(X, sq.lower, sq.upper)
    np.testing.assert_allclose(mo.evaluate(X), sq.evaluate(X), rtol=1e-9)
    for p in (sq, mo):
        f, R = p.evaluate_residuals(X)
        np.testing.assert_allclose(np.sum(R**2, axis=1), f, rtol=1e-10)


def test_lm_on_tri9_recovers_the_synthetic_truth_within_crb():
    """LM from the data-driven start reaches the truth within 5 Cramer-Rao standard deviations.

    CRB of the identifiable model from the residual Jacobian at the estimate:
    ``cov = s^2 (J^T J)^-1`` with ``s^2 = sum r^2 / (N - 9)`` (docs/IMU.md section 7).
    """
    p = ImuAccel(model="tri9", cost="squared")
    res = minimize(p, LevenbergMarquardt(restarts=False), budget=500, seed=0, x0=p.initial_guess())
    assert res.stop_reason == "optimizer" and res.n_evals < 200
    truth = p.dataset.truth
    t9 = gram_to_tri9(gram(truth.acc_K()[None]), truth.acc_bias[None])[0]
    x = res.x
    h = 1e-6 * np.abs(x) + 1e-9
    R = p.residuals(np.vstack([x + np.diag(h), x - np.diag(h)]))
    J = ((R[:9] - R[9:]) / (2 * h[:, None])).T
    r = p.residuals(x)[0]
    cov = np.sum(r**2) / (r.size - 9) * np.linalg.inv(J.T @ J)
    sd = np.sqrt(np.diag(cov))
    z = (x - t9) / sd
    assert np.all(np.abs(z) < 5), dict(zip(p.param_names, z.round(2), strict=True))
    assert np.all(np.abs(p.initial_guess() - t9) / sd > 50)  # the start was far away in these units
    rep = p.solution_report(x)
    assert rep.static_norm_rms_m_s2 <= rep.truth_static_norm_rms_m_s2 * (1 + 1e-6)
    assert rep.static_norm_rms_m_s2 < 0.012  # noise of the synthetic sensor, 0.008 m/s^2 per axis
    assert set(rep.tri9_error) == set(p.param_names)


def test_paper12_report_gives_invariants_and_the_flat_note(problems):
    p = problems[("paper12", "paper")]
    truth = p.dataset.truth
    rep = p.solution_report(truth.acc_params12())
    assert "NOT identifiable" in rep.note
    assert rep.KtK_relative_error < 1e-12 and np.allclose(rep.bias_error, 0)
    assert max(abs(v) for v in rep.tri9_error.values()) < 1e-9
    assert rep.static_intervals >= 12 and rep.static_norm_rms_m_s2 < 0.012
    assert rep.truth_paper12 is not None


def test_lm_needs_residuals_and_bad_options_fail(problems):
    with pytest.raises(MetaoptError, match="residual"):
        minimize(problems[("paper12", "paper")], "lm", budget=10, seed=0)
    for bad in ({"model": "tri6"}, {"cost": "abs"}, {"samples": "some"}, {"bounds": "wide"}, {"gravity": -9.8}):
        with pytest.raises(MetaoptError):
            ImuAccel(**bad)
    with pytest.raises(MetaoptError):
        ImuAccel(data="/nonexistent/recording.txt")


def test_paper_bounds_preset():
    p = ImuAccel(bounds="paper", model="tri9")
    assert p.lower[0] == 30000 and p.upper[3] == 0.01 and p.lower[-1] == -0.1


def test_shared_recording_lm_reaches_the_noise_floor():
    d = xsens_dir()
    if not (d / "xsens_acc.mat").exists():
        pytest.skip(f"shared Xsens recording not found in {d} (set METAOPT_XSENS_DIR)")
    kw = dict(data=str(d / "xsens_acc.mat"), gyro_data=str(d / "xsens_gyro.mat"), model="tri9", gravity=9.81744)
    p = ImuAccel(cost="moments", **kw)
    assert len(p.dataset.static) == 38  # IMU.md section 5, k = 6
    res = minimize(p, LevenbergMarquardt(restarts=False), budget=500, seed=0, x0=p.initial_guess())
    rep = p.solution_report(res.x)
    assert 0.0078 < rep.static_norm_rms_m_s2 < 0.0086, rep.static_norm_rms_m_s2  # IMU-TK: about 0.0082
    assert 0.12 < rep.static_mean_abs_sq_residual < 0.135  # IMU-TK: about 0.128
    # the O(1) moments cost equals the direct one on the real data too
    sq = ImuAccel(cost="squared", **kw)
    X = np.clip(res.x + np.random.default_rng(0).normal(0, 1e-3, (5, 9)) * (p.upper - p.lower), p.lower, p.upper)
    np.testing.assert_allclose(p.evaluate(X), sq.evaluate(X), rtol=1e-9)


def test_lm_on_paper12_moments_reaches_the_tri9_minimum_and_its_invariants(problems):
    """10 moment residuals for 12 parameters (3 flat): LM still converges; the invariants match tri9."""
    p12, p9 = problems[("paper12", "moments")], problems[("tri9", "moments")]
    r12 = minimize(p12, LevenbergMarquardt(restarts=False), budget=1000, seed=0, x0=p12.initial_guess())
    r9 = minimize(p9, LevenbergMarquardt(restarts=False), budget=1000, seed=0, x0=p9.initial_guess())
    assert r12.stop_reason == "optimizer" and r12.n_evals < 300
    assert r12.f == pytest.approx(r9.f, rel=1e-6)
    tri = np.array(list(p12.solution_report(r12.x).tri9_equivalent.values()))
    np.testing.assert_allclose(tri[:6], r9.x[:6], rtol=1e-5)
    np.testing.assert_allclose(tri[6:], r9.x[6:], atol=1e-5)


def test_all_samples_without_static_intervals_still_works():
    """samples='all' does not need static intervals; the report says why the static figures are missing."""
    p = ImuAccel(samples="all", min_intervals=1000)
    assert p.dataset.static is None and "static" in p.dataset.static_error
    assert p._Y.shape[0] == p.dataset.recording.acc.shape[0]
    rep = p.solution_report(p.initial_guess())
    assert rep.static_norm_rms_m_s2 is None and "min_intervals" not in rep.to_dict()
    assert "static-interval detection found" in rep.static_detection
    with pytest.raises(MetaoptError, match="static"):
        ImuAccel(samples="static", min_intervals=1000)


def test_static_k_sweep_keeps_the_best_fitting_threshold():
    from problems.imu.fit.moments import calibrate_accelerometer

    p = ImuAccel(model="tri9", cost="moments", static_k="sweep")
    k = p.dataset.static.k
    assert k in range(2, 11) and p.solution_report(p.initial_guess()).static_k == k
    acc = p.dataset.recording.acc
    chosen = calibrate_accelerometer(acc[p._static_mask], p.gravity)[1]
    k6 = ImuAccel(model="tri9", cost="moments")
    assert chosen <= calibrate_accelerometer(acc[k6._static_mask], p.gravity)[1]
    with pytest.raises(MetaoptError, match="sweep"):
        ImuAccel(static_k="best")
