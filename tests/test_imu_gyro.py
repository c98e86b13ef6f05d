"""``imu_gyro``: quaternion RK4 kernels, the gravity method's recovery, the paper fitness' degeneracy, real data."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import xsens_dir
from metaopt import minimize
from metaopt.errors import MetaoptError
from metaopt.optimizers.lm import LevenbergMarquardt
from problems.imu.constants import EARTH_RATE
from problems.imu.data.synthetic import truth_in_accelerometer_frame
from problems.imu.fit.gyro import ImuGyro
from problems.imu.model.kinematics import Motions, chain_product, quat_multiply, quat_to_matrix, rk4_step_propagators
from problems.imu.model.triad import paper_K


@pytest.fixture(scope="module")
def gravity_problem():
    return ImuGyro(method="gravity")


@pytest.fixture(scope="module")
def paper_problem():
    return ImuGyro(method="paper")


def _rk4_reference(q, w, t):
    """Plain step-by-step RK4 of q' = q (x) (0, w)/2 with renormalisation, rates linear within a step."""

    def f(q, w):
        return 0.5 * quat_multiply(q[:, None], np.concatenate([[0.0], w])[:, None])[:, 0]

    for j in range(len(t) - 1):
        h, w0, w1 = t[j + 1] - t[j], w[j], w[j + 1]
        wm = 0.5 * (w0 + w1)
        k1 = f(q, w0)
        k2 = f(q + 0.5 * h * k1, wm)
        k3 = f(q + 0.5 * h * k2, wm)
        k4 = f(q + h * k3, w1)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q = q / np.linalg.norm(q)
    return q


def test_rk4_constant_rate_matches_the_exact_rotation():
    w = np.array([0.3, -0.5, 0.8])
    n = 400
    phi = rk4_step_propagators(np.tile(w[:, None], n), np.tile(w[:, None], n), np.full(n, 0.01))
    R = quat_to_matrix(chain_product(phi))
    np.testing.assert_allclose(R, Rotation.from_rotvec(w * n * 0.01).as_matrix(), atol=1e-10)


def test_tree_product_equals_the_sequential_rk4_loop():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.008, 0.012, 131))
    w = np.cumsum(rng.normal(0, 0.2, (131, 3)), axis=0)  # a wandering rate, rad/s
    ref = _rk4_reference(np.array([1.0, 0, 0, 0]), w, t)
    phi = rk4_step_propagators(w[:-1].T, w[1:].T, np.diff(t))
    q = chain_product(phi)
    np.testing.assert_allclose(q * np.sign(q[0]), ref * np.sign(ref[0]), atol=1e-12)


def test_motions_rotations_batch_equals_the_reference_per_candidate():
    rng = np.random.default_rng(1)
    t = np.arange(600) * 0.01
    gyro = 32000 + np.cumsum(rng.normal(0, 40, (600, 3)), axis=0)
    starts, stops = np.array([0, 200, 420]), np.array([100, 300, 500])
    mot = Motions(t, starts, stops)
    P = np.zeros((3, 12))
    P[:, :3] = 32000 + rng.normal(0, 5, (3, 3))
    P[:, 3:6] = rng.uniform(1.9e-4, 2.1e-4, (3, 3))
    P[:, 6:] = rng.uniform(-0.01, 0.01, (3, 6))
    K, b = paper_K(P)
    R = mot.rotations(K, b, gyro)
    assert R.shape == (3, 2, 3, 3)
    for n in range(3):
        for k, (a, z) in enumerate([(99, 200), (299, 420)]):  # last static sample .. first of the next interval
            w = (gyro[a : z + 1] - b[n]) @ K[n].T
            q = _rk4_reference(np.array([1.0, 0, 0, 0]), w, t[a : z + 1])
            np.testing.assert_allclose(R[n, k], quat_to_matrix(q), atol=1e-12)


def test_gravity_method_recovers_the_synthetic_gyro_truth(gravity_problem):
    """Scales to 0.1 % and misalignments to 2e-3 (truth: up to 1.3e-2).

    The tolerance is set by the fixed still-period bias, off by the Earth rate (about 0.36
    counts) plus its noise (28 counts / sqrt(4000)), which tilts the misalignments by ~1e-3.
    """
    p = gravity_problem
    assert p.dim == 9 and p.has_residuals and p.param_names[0] == "s_x"
    res = minimize(p, LevenbergMarquardt(restarts=False), budget=400, seed=0, x0=p.initial_guess())
    assert res.stop_reason == "optimizer"
    truth = truth_in_accelerometer_frame(p.dataset.truth)
    np.testing.assert_allclose(res.x[:3], truth[3:6], rtol=1e-3)
    assert np.max(np.abs(res.x[3:] - truth[6:])) < 2e-3
    assert np.max(np.abs(p.initial_guess()[3:] - truth[6:])) > 1e-2  # the start was not already there
    rep = p.solution_report(res.x)
    assert rep.direction_residual_rms_deg < 0.15
    assert rep.direction_residual_rms_deg <= rep.truth_direction_residual_rms_deg * 1.001
    assert rep.transitions == rep.static_intervals - 1 == len(rep.direction_residual_deg)
    f, R = p.evaluate_residuals(res.x)
    np.testing.assert_allclose(np.sum(R**2), f[0], rtol=1e-10)


def test_gravity_batch_equals_row_by_row(gravity_problem):
    p = gravity_problem
    X = np.random.default_rng(2).uniform(p.lower, p.upper, (4, p.dim))
    np.testing.assert_allclose(p.evaluate(X), [p.evaluate(x)[0] for x in X], rtol=1e-10)


def test_paper_fitness_prefers_a_shrunken_scale(paper_problem):
    """Eq. 14 is smaller at 1/100 of the true scale than at the truth: the degeneracy."""
    p = paper_problem
    assert p.dim == 12 and not p.has_residuals
    truth = p.dataset.truth.gyro_params12()
    shrunk = truth.copy()
    shrunk[3:6] /= 100
    f_truth, f_shrunk = p.evaluate(np.vstack([truth, shrunk]))
    assert f_shrunk < 0.05 * f_truth
    assert f_truth > 50 * EARTH_RATE  # at the truth Eq. 14 is about the noise norm, far above the Earth rate
    rep = p.solution_report(shrunk)
    assert "degenerate" in rep.note and rep.mean_static_rate_norm_rad_s < 10 * EARTH_RATE
    # and the direction residual exposes the shrunken solution as wrong
    assert rep.direction_residual_rms_deg > 10 * p.solution_report(truth).direction_residual_rms_deg
    assert np.all(p.lower[3:6] < shrunk[3:6]), "the data box must contain the degenerate minimum"


def test_bad_options(gravity_problem):
    for bad in ({"method": "earth"}, {"samples": "moving"}, {"bounds": "wide"}, {"acc_params": [1.0, 2.0]}):
        with pytest.raises(MetaoptError):
            ImuGyro(**bad)


def test_shared_recording_gravity_method():
    d = xsens_dir()
    if not (d / "xsens_acc.mat").exists():
        pytest.skip(f"shared Xsens recording not found in {d} (set METAOPT_XSENS_DIR)")
    p = ImuGyro(data=str(d / "xsens_acc.mat"), gyro_data=str(d / "xsens_gyro.mat"), method="gravity", gravity=9.81744)
    res = minimize(p, LevenbergMarquardt(restarts=False), budget=400, seed=0, x0=p.initial_guess())
    rep = p.solution_report(res.x)
    assert rep.transitions == 37
    assert 0.4 < rep.direction_residual_rms_deg < 0.65, rep.direction_residual_rms_deg  # IMU-TK: about 0.5
    assert abs(1 / res.x[0] - 4770) < 100  # about 4770 counts per rad/s (data README)


def test_gravity_bias_method_fits_bias_too(gravity_problem):
    p = ImuGyro(method="gravity_bias", acc_params=gravity_problem.acc_params.tolist())
    assert p.dim == 12 and p.param_names[:3] == ("b_x", "b_y", "b_z")
    assert np.all((p.lower[:3] < p.gyro_bias0) & (p.gyro_bias0 < p.upper[:3]))
    res = minimize(p, LevenbergMarquardt(restarts=False), budget=600, seed=0, x0=p.initial_guess())
    truth = truth_in_accelerometer_frame(p.dataset.truth)
    np.testing.assert_allclose(res.x[3:6], truth[3:6], rtol=1e-3)
    assert np.max(np.abs(res.x[6:] - truth[6:])) < 2e-3
    fixed = gravity_problem.evaluate(gravity_problem.initial_guess())
    assert res.f < fixed[0]


def test_given_paper12_accelerometer_sets_the_frame():
    """With the generator's own accelerometer K (paper12 truth), the gyro fit lands on the generator's gyro truth."""
    from problems.imu.data.synthetic import make_synthetic

    truth = make_synthetic(seed=0, t_init=50.0)[1]
    p = ImuGyro(method="gravity", acc_params=truth.acc_params12().tolist())
    res = minimize(p, LevenbergMarquardt(restarts=False), budget=400, seed=0, x0=p.initial_guess())
    t12 = truth.gyro_params12()
    np.testing.assert_allclose(res.x[:3], t12[3:6], rtol=1e-3)
    assert np.max(np.abs(res.x[3:] - t12[6:])) < 2e-3
    np.testing.assert_allclose(truth_in_accelerometer_frame(truth, truth.acc_K()), t12, rtol=1e-9, atol=1e-12)
