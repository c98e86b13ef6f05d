"""The fast gyro kinematics: closed-form RK4 step, blocked chunked product, the scale start."""

import numpy as np
import pytest

from problems.imu.model import kinematics
from problems.imu.model.kinematics import Motions, chain_product, quat_multiply, quat_to_matrix, rk4_step_propagators


def _rk4_stages(a, c, h):
    """One RK4 step from the identity, stage by stage (the textbook form), (4, n)."""

    def f(q, w):
        return 0.5 * quat_multiply(q, np.concatenate([np.zeros((1, w.shape[1])), w]))

    one = np.zeros((4, a.shape[1]))
    one[0] = 1.0
    m = 0.5 * (a + c)
    k1 = f(one, a)
    k2 = f(one + 0.5 * h * k1, m)
    k3 = f(one + 0.5 * h * k2, m)
    k4 = f(one + h * k3, c)
    return one + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_closed_form_rk4_step_equals_the_four_stages():
    rng = np.random.default_rng(3)
    a, c = rng.normal(0, 3, (3, 500)), rng.normal(0, 3, (3, 500))
    h = rng.uniform(0.0, 0.05, 500)
    np.testing.assert_allclose(rk4_step_propagators(a, c, h), _rk4_stages(a, c, h), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rk4_step_propagators(a, c, np.zeros(500)).T, np.tile([1.0, 0, 0, 0], (500, 1)))


def _reference_rotations(mot, K, b, gyro):
    """The padded (P, L) tree of every candidate, one at a time (the layout before the blocked kernel)."""
    out = np.empty((K.shape[0], mot.n, 3, 3))
    for i in range(K.shape[0]):
        w = (gyro - b[i]) @ K[i].T
        phi = rk4_step_propagators(w[mot.start].T, w[mot.end].T, mot.dt)
        padded = np.zeros((4, mot.n, mot.length))
        padded[0] = 1.0
        padded[:, mot.row, mot.col] = phi
        out[i] = quat_to_matrix(chain_product(padded))
    return out


@pytest.fixture
def long_motions():
    rng = np.random.default_rng(5)
    n = 9000
    t = np.cumsum(rng.uniform(0.009, 0.011, n))
    gyro = 32000 + np.cumsum(rng.normal(0, 30, (n, 3)), axis=0)
    starts = np.array([0, 1500, 1700, 4600, 4700, 8800])  # transitions of 1400, 100, 2800, 0 (adjacent), 4000 steps
    stops = np.array([1000, 1600, 4500, 4700, 8700, 9000])
    return t, gyro, starts, stops


@pytest.mark.parametrize("chunk", [256, 16_384, 10**7])
def test_blocked_rotations_equal_the_padded_tree(long_motions, monkeypatch, chunk):
    """Several chunks along the steps and over the candidates, per-candidate biases, a 1-step transition."""
    t, gyro, starts, stops = long_motions
    monkeypatch.setattr(kinematics, "_CHUNK_STEPS", chunk)
    mot = Motions(t, starts, stops)
    rng = np.random.default_rng(6)
    n = 21
    K = rng.uniform(1.9e-4, 2.1e-4, (n, 3))[:, :, None] * (np.eye(3) + rng.normal(0, 0.01, (n, 3, 3)))
    b = 32000 + rng.normal(0, 5, (n, 3))
    R = mot.rotations(K, b, gyro)
    np.testing.assert_allclose(R, _reference_rotations(mot, K, b, gyro), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(mot.rotations(K, b, gyro), R)  # reused buffers carry nothing over
    np.testing.assert_array_equal(mot.rotations(K[3:4], b[3:4], gyro)[0], R[3])  # batch-independent


def test_absurd_rates_stay_finite(long_motions):
    """A scale scan asks scales 1e10 times nominal: rotations must stay finite (not overflow to NaN)."""
    t, gyro, starts, stops = long_motions
    mot = Motions(t, starts, stops)
    K = np.eye(3)[None] * np.array([1e-8, 2e-4, 1.0, 100.0])[:, None, None]
    R = mot.rotations(K, np.full((4, 3), 32000.0), gyro)
    assert np.all(np.isfinite(R))
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)


def test_scale_start_is_the_one_dimensional_minimum():
    """The Gauss-Newton refinement ends at the minimum of the isotropic cost, as the old 0.1 % grids did."""
    from problems.imu.fit.gyro import ImuGyro

    p = ImuGyro(method="gravity")
    s = p.nominal_scale
    c = p._gravity_cost(p._isotropic(s * np.array([1.0, 1 - 1e-4, 1 + 1e-4, 0.999, 1.001])))
    assert np.all(c[1:] >= c[0])
    best = 1.0  # the grids the refinement replaced
    for i, grid in enumerate((np.logspace(-8, 2, 61), np.linspace(0.7, 1.4, 36), np.linspace(0.98, 1.02, 21))):
        g = grid if i == 0 else best * grid
        best = float(g[np.argmin(p._gravity_cost(p._isotropic(g), first=8 if i == 0 else None))])
    assert abs(s / best - 1) < 1.5e-3


@pytest.mark.parametrize("chunk", [256, 16_384])
def test_shared_bias_features_give_the_same_rotations(long_motions, monkeypatch, chunk):
    """The matrix-product path (one bias for every candidate, as method gravity and the scale scan)."""
    t, gyro, starts, stops = long_motions
    monkeypatch.setattr(kinematics, "_CHUNK_STEPS", chunk)
    mot = Motions(t, starts, stops)
    rng = np.random.default_rng(8)
    n = 19
    K = rng.uniform(1.9e-4, 2.1e-4, (n, 3))[:, :, None] * (np.eye(3) + rng.normal(0, 0.05, (n, 3, 3)))
    b0 = 32000 + rng.normal(0, 5, 3)
    b = np.tile(b0, (n, 1))
    R = mot.rotations(K, b, gyro, mot.step_features(gyro, b0))
    np.testing.assert_allclose(R, mot.rotations(K, b, gyro), rtol=0, atol=1e-13)
    np.testing.assert_allclose(R, _reference_rotations(mot, K, b, gyro), rtol=0, atol=1e-13)
