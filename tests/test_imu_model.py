"""The IMU error-model kernels against the paper's per-sample formulas, conversions, the flat directions."""

import numpy as np
import pytest

from metaopt.errors import MetaoptError
from problems.imu.fit.moments import NormMoments
from problems.imu.model.triad import (
    PAPER12_NAMES,
    TRI9_NAMES,
    Kb_to_paper12,
    Kb_to_tri9,
    apply,
    gram,
    gram_to_tri9,
    paper_K,
    param_names,
    params_to_Kb,
    squared_norms,
    tri_K,
)

G = 9.81744


def _params(rng, n, d):
    P = np.empty((n, d))
    P[:, 0:3] = rng.uniform(31000, 34000, (n, 3))
    P[:, 3:6] = rng.uniform(0.002, 0.007, (n, 3))
    P[:, 6:] = rng.uniform(-0.05, 0.05, (n, d - 6))
    return P


def _counts(rng, N=400):
    """Raw samples on a sphere of about 1600 counts around 32768, with noise."""
    u = rng.normal(size=(N, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return 32768 + 1600 * u + rng.normal(0, 3, (N, 3))


def test_names_and_orders():
    assert PAPER12_NAMES == ("b_x", "b_y", "b_z", "s_x", "s_y", "s_z", "a_yz", "a_zy", "a_xz", "a_zx", "a_xy", "a_yx")
    assert TRI9_NAMES == ("b_x", "b_y", "b_z", "s_x", "s_y", "s_z", "alpha_yz", "alpha_zy", "alpha_zx")
    assert not set(TRI9_NAMES[6:]) & set(PAPER12_NAMES)  # never mistaken for the paper's misalignments
    assert param_names("tri9") == TRI9_NAMES
    with pytest.raises(MetaoptError, match="paper12"):
        param_names("paper13")


def test_paper_kernel_matches_eq_6_to_8():
    rng = np.random.default_rng(0)
    P = _params(rng, 4, 12)
    Y = _counts(rng, 7)
    K, b = paper_K(P)
    out = apply(K, b, Y)
    for n in range(4):
        bx, by, bz, sx, sy, sz, a_yz, a_zy, a_xz, a_zx, a_xy, a_yx = P[n]
        for i, (lx, ly, lz) in enumerate(Y):
            gx = sx * (lx - bx) + a_yz * sx * (ly - by) + a_zy * sx * (lz - bz)  # Eq. 6
            gy = a_xz * sy * (lx - bx) + sy * (ly - by) + a_zx * sy * (lz - bz)  # Eq. 7
            gz = a_xy * sz * (lx - bx) + a_yx * sz * (ly - by) + sz * (lz - bz)  # Eq. 8
            np.testing.assert_allclose(out[n, i], [gx, gy, gz], rtol=1e-13)


def test_tri_kernel_is_T_times_S():
    rng = np.random.default_rng(1)
    P = _params(rng, 3, 9)
    K, b = tri_K(P)
    for n in range(3):
        _, _, _, sx, sy, sz, alpha_yz, alpha_zy, alpha_zx = P[n]
        T = np.array([[1, -alpha_yz, alpha_zy], [0, 1, -alpha_zx], [0, 0, 1]])
        np.testing.assert_allclose(K[n], T @ np.diag([sx, sy, sz]), rtol=1e-14)
        np.testing.assert_array_equal(b[n], P[n, :3])


@pytest.mark.parametrize("model", ["paper12", "tri9"])
def test_quadratic_form_equals_explicit_norms(model):
    rng = np.random.default_rng(2)
    P = _params(rng, 5, len(param_names(model)))
    Y = _counts(rng)
    K, b = params_to_Kb(P, model)
    direct = np.sum(apply(K, b, Y) ** 2, axis=-1)
    np.testing.assert_allclose(squared_norms(K, b, Y), direct, rtol=1e-12)


def test_conversions_round_trip():
    rng = np.random.default_rng(3)
    P12 = _params(rng, 6, 12)
    np.testing.assert_allclose(Kb_to_paper12(*paper_K(P12)), P12, rtol=1e-12, atol=1e-15)
    P9 = _params(rng, 6, 9)
    np.testing.assert_allclose(Kb_to_tri9(*tri_K(P9)), P9, rtol=1e-12, atol=1e-15)
    # the Cholesky route gives the unique tri9 form of any K with the same K^T K
    K, b = paper_K(P12)
    T9 = gram_to_tri9(gram(K), b)
    np.testing.assert_allclose(gram(tri_K(T9)[0]), gram(K), rtol=1e-12)
    np.testing.assert_allclose(gram_to_tri9(gram(tri_K(P9)[0]), P9[:, :3]), P9, rtol=1e-10, atol=1e-14)
    with pytest.raises(MetaoptError, match="upper-triangular"):
        Kb_to_tri9(K, b)
    with pytest.raises(MetaoptError, match="shape"):
        paper_K(np.zeros((2, 9)))


def test_paper12_cost_is_invariant_under_rotations_of_K():
    """||R K (y - b)|| = ||K (y - b)||: the rotated K, rewritten as S' M', gives the same norms."""
    rng = np.random.default_rng(4)
    P = _params(rng, 1, 12)
    Y = _counts(rng)
    K, b = paper_K(P)
    # a small rotation (Rodrigues) keeps the diagonal of R K away from zero, so S' M' exists
    angle = 0.05
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx
    P_rot = Kb_to_paper12(R @ K[0], b[0])
    assert not np.allclose(P_rot, P)  # other scales and misalignments...
    np.testing.assert_allclose(squared_norms(*paper_K(P_rot), Y), squared_norms(K, b, Y), rtol=1e-12)  # same cost


def _jacobian(fun, x, rel=1e-6):
    h = rel * np.maximum(np.abs(x), 1e-3)
    X = np.vstack([x + np.diag(h), x - np.diag(h)])
    R = fun(X)
    d = x.size
    return ((R[:d] - R[d:]) / (2 * h[:, None])).T


def test_paper12_has_three_flat_directions_tri9_none():
    rng = np.random.default_rng(5)
    P = _params(rng, 1, 12)[0]
    K, b = paper_K(P[None])
    u = rng.normal(size=(600, 3))
    u *= G / np.linalg.norm(u, axis=1, keepdims=True)
    Y = u @ np.linalg.inv(K[0]).T + b[0]  # exact data for this K: the residual is zero there

    def res12(X):
        return squared_norms(*paper_K(X), Y) - G**2

    def res9(X):
        return squared_norms(*tri_K(X), Y) - G**2

    J12 = _jacobian(res12, P) * np.maximum(np.abs(P), 1e-3)  # normalised columns
    sv = np.linalg.svd(J12, compute_uv=False)
    assert sv[-3] / sv[-4] < 1e-5 and sv[-4] / sv[0] > 1e-4, sv
    P9 = gram_to_tri9(gram(K), b)[0]
    J9 = _jacobian(res9, P9) * np.maximum(np.abs(P9), 1e-3)
    sv9 = np.linalg.svd(J9, compute_uv=False)
    assert sv9[-1] / sv9[0] > 1e-4, sv9


@pytest.mark.parametrize("model", ["paper12", "tri9"])
def test_moments_equal_direct_squared_cost(model):
    rng = np.random.default_rng(6)
    Y = _counts(rng, 3000)
    mom = NormMoments.from_samples(Y)
    P = _params(rng, 40, len(param_names(model)))
    P[:, 3:6] = rng.uniform(0.0055, 0.0065, (40, 3))  # near the nominal scale, where costs are small
    K, b = params_to_Kb(P, model)
    direct = np.mean((squared_norms(K, b, Y) - G**2) ** 2, axis=1)
    np.testing.assert_allclose(mom.cost(K, b, G), direct, rtol=1e-9)
    r = mom.residuals(K, b, G)
    assert r.shape == (40, 10)
    np.testing.assert_allclose(np.sum(r**2, axis=1), direct, rtol=1e-9)
