"""Cramer-Rao bound kernels: linear least squares; accelerometer (tri9) and gyro (gravity) bounds on synthetic data."""

import numpy as np
import pytest

from metaopt import minimize
from metaopt.errors import MetaoptError
from metaopt.optimizers.lm import LevenbergMarquardt
from problems.imu.data.synthetic import make_synthetic, truth_in_accelerometer_frame
from problems.imu.fit.gyro import ImuGyro
from problems.imu.fit.moments import calibrate_accelerometer
from problems.imu.judge.crb import (
    accel_crb,
    crb_covariance,
    gyro_crb,
    gyro_residual_covariance,
    jacobian,
)
from problems.imu.model.kinematics import Motions, gravity_residuals
from problems.imu.model.triad import gram, gram_to_tri9, paper_K, params_to_Kb, squared_norms


@pytest.fixture(scope="module")
def linear():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((40, 4)) * np.array([1.0, 10.0, 0.1, 3.0])
    return A, np.array([1.0, -2.0, 0.5, 3.0])


def test_jacobian_of_a_linear_map_is_its_matrix(linear):
    A, x = linear
    J = jacobian(lambda X: X @ A.T, x, 1e-3)
    np.testing.assert_allclose(J, A, rtol=1e-9, atol=1e-12)


def test_crb_of_linear_least_squares_is_the_known_covariance(linear):
    A, _ = linear
    sigma = 0.3
    np.testing.assert_allclose(crb_covariance(A, sigma=sigma), sigma**2 * np.linalg.inv(A.T @ A), rtol=1e-10)
    s = np.linspace(0.1, 1.0, A.shape[0])  # heteroscedastic: weighted least squares
    expected = np.linalg.inv(A.T @ (A / s[:, None] ** 2))
    np.testing.assert_allclose(crb_covariance(A, sigma=s), expected, rtol=1e-10)
    np.testing.assert_allclose(crb_covariance(A, noise_cov=np.diag(s**2)), expected, rtol=1e-10)
    prior = np.diag([0.0, 5.0, 0.0, 0.0])
    np.testing.assert_allclose(
        crb_covariance(A, sigma=s, prior_information=prior), np.linalg.inv(np.linalg.inv(expected) + prior), rtol=1e-10
    )


def test_least_squares_estimates_attain_the_bound_in_monte_carlo(linear):
    A, x = linear
    sigma, rng = 0.5, np.random.default_rng(11)
    noise = rng.normal(0.0, sigma, (4000, A.shape[0]))
    est = np.linalg.lstsq(A, (A @ x)[:, None] + noise.T, rcond=None)[0].T  # (4000, 4)
    np.testing.assert_allclose(est.std(axis=0), np.sqrt(np.diag(crb_covariance(A, sigma=sigma))), rtol=0.05)


def test_singular_information_raises():
    A = np.array([[1.0, 2.0], [2.0, 4.0], [3.0, 6.0]])  # dependent columns: not identifiable
    with pytest.raises(MetaoptError, match="not identifiable"):
        crb_covariance(A)
    with pytest.raises(MetaoptError, match="positive"):
        crb_covariance(A[:, :1], sigma=0.0)


@pytest.fixture(scope="module")
def small_recording():
    rec, truth = make_synthetic(5, n_poses=14, t_init=20.0)
    sb = truth.static_bounds
    assert sb is not None
    mask = np.zeros(rec.n_samples, dtype=bool)
    for a, b in sb:
        mask[a + 20 : b - 20] = True  # inside the true static periods
    return rec, truth, mask


def test_tri9_truth_is_the_paper_truth_in_the_accelerometer_gauge(small_recording):
    rec, truth, mask = small_recording
    Kt, bt = truth.acc_K()[None], truth.acc_bias[None]
    x9 = gram_to_tri9(gram(Kt), bt)[0]
    K9, b9 = params_to_Kb(x9[None], "tri9")
    assert np.allclose(K9[0][[1, 2, 2], [0, 0, 1]], 0.0)  # upper triangular: body frame = accelerometer frame
    np.testing.assert_allclose(squared_norms(K9, b9, rec.acc[mask]), squared_norms(Kt, bt, rec.acc[mask]), rtol=1e-12)


def test_accelerometer_bound_and_lm_estimate_on_a_small_recording(small_recording):
    rec, truth, mask = small_recording
    Y = rec.acc[mask]
    x_true = gram_to_tri9(gram(truth.acc_K()[None]), truth.acc_bias[None])[0]
    bound = accel_crb(x_true, Y, truth.gravity, truth.acc_noise)
    assert bound.sd.shape == (9,) and np.all(np.isfinite(bound.sd)) and np.all(bound.sd > 0)
    assert np.all(bound.sd[:3] < 1.0)  # biases known to a fraction of a count from ~10^4 samples
    x_hat, _ = calibrate_accelerometer(Y, truth.gravity)
    z = bound.z_scores(x_hat, x_true)
    assert np.all(np.abs(z) < 5), z
    with pytest.raises(MetaoptError, match="not identifiable"):  # the 12-parameter model has 3 flat directions
        accel_crb(truth.acc_params12(), Y, truth.gravity, truth.acc_noise, model="paper12")


def test_gyro_residual_covariance_matches_monte_carlo():
    rec, truth = make_synthetic(2, n_poses=6, t_init=10.0, gyro_noise=0.0, quantize=False)
    sb, u = truth.static_bounds, truth.gravity_directions
    assert sb is not None and u is not None and rec.gyro is not None
    starts, stops = sb[:, 0] + 20, sb[:, 1] - 20
    mot = Motions(rec.t, starts, stops)
    x12 = truth.gyro_params12()
    K, b = paper_K(x12[None])
    rng = np.random.default_rng(0)
    sigma = 28.0
    E = np.array(
        [
            gravity_residuals(mot.rotations(K, b, rec.gyro + rng.normal(0.0, sigma, rec.gyro.shape)), u)[0].ravel()
            for _ in range(300)
        ]
    )
    cov = gyro_residual_covariance(rec.t, rec.gyro, starts, stops, K[0], b[0], u, sigma, quantized=False)
    predicted = np.sqrt(np.diag(cov).reshape(-1, 3).sum(axis=1))
    observed = np.sqrt(E.var(axis=0).reshape(-1, 3).sum(axis=1))
    np.testing.assert_allclose(observed, predicted, rtol=0.15)


def test_gyro_bound_and_lm_estimate_of_the_gravity_method():
    prob = ImuGyro(method="gravity", data_seed=1)
    res = minimize(prob, LevenbergMarquardt(restarts=False), budget=3000, seed=0, x0=prob.initial_guess())
    ds = prob.dataset
    truth, rec, st = ds.truth, ds.recording, ds.static
    x12 = truth_in_accelerometer_frame(truth)
    acc_true = gram_to_tri9(gram(truth.acc_K()[None]), truth.acc_bias[None])[0]
    n_init = int(np.searchsorted(rec.t, rec.t[0] + 50.0))
    bound = gyro_crb(
        rec.t, rec.gyro, rec.acc, st.starts, st.stops, acc_true, x12, truth.gyro_noise,
        acc_noise=truth.acc_noise, gravity=prob.gravity, n_init=n_init,
    )  # fmt: skip
    sd = bound.sd[3:]
    assert np.all(np.isfinite(sd)) and np.all(sd > 0)
    z = (res.x - x12[3:]) / sd
    assert np.all(np.abs(z) < 5), z
    free = gyro_crb(
        rec.t, rec.gyro, rec.acc, st.starts, st.stops, acc_true, x12, truth.gyro_noise,
        acc_noise=truth.acc_noise, gravity=prob.gravity,
    )  # fmt: skip
    assert np.all(free.sd >= bound.sd * (1 - 1e-9))  # information about the bias can only tighten the bound


def test_transition_covariance_by_blocks_is_the_dense_matrix():
    """Its products, trace and Frobenius norm (what the gyro judge reads, O(P)) are the dense matrix's."""
    from problems.imu.judge.crb import TransitionCovariance

    rng = np.random.default_rng(3)
    P = 7
    diag = rng.standard_normal((P, 3, 3))
    diag = diag @ np.transpose(diag, (0, 2, 1)) + 3.0 * np.eye(3)
    C = TransitionCovariance(diag, 0.3 * rng.standard_normal((P - 1, 3, 3)), np.zeros((3 * P, 0)))
    C = C.with_low_rank(0.1 * rng.standard_normal((3 * P, 2)))
    D = C.dense()
    assert np.allclose(D, D.T) and not np.allclose(D[:3, 3:6], 0.0)  # the neighbours' blocks are there
    X = rng.standard_normal((3 * P, 4))
    assert np.allclose(C.matmul(X), D @ X, rtol=1e-13, atol=1e-13)
    assert C.trace() == pytest.approx(np.trace(D), rel=1e-13)
    lam = np.linalg.eigvalsh(D)
    assert C.frobenius2() == pytest.approx(np.sum(lam**2), rel=1e-12)
