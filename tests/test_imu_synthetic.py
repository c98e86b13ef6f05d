"""Synthetic IMU data: the truth model, physical consistency of the readings, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from metaopt.errors import MetaoptError
from problems.imu.data.static import detect_static
from problems.imu.data.synthetic import (
    EARTH_RATE,
    ImuTruth,
    default_truth,
    make_synthetic,
    pose_sequence,
    smootherstep,
)


@pytest.fixture(scope="module", params=["paper", "xsens"])
def synth(request):
    return make_synthetic(5, n_poses=12, t_init=20.0, truth=default_truth(request.param))


def integrate(omega: np.ndarray, t: np.ndarray) -> Rotation:
    """Body-frame rotation over the samples: the product of Exp(mean rate * dt), in time order."""
    steps = Rotation.from_rotvec(0.5 * (omega[1:] + omega[:-1]) * np.diff(t)[:, None])
    out = Rotation.identity()
    for i in range(len(steps)):
        out = out * steps[i]
    return out


def test_truth_model_and_parameter_order():
    tr = default_truth("paper")
    p = tr.acc_params12()
    np.testing.assert_array_equal(p[:3], tr.acc_bias)
    np.testing.assert_array_equal(p[3:6], tr.acc_scale)
    a_yz, a_zy, a_xz, a_zx, a_xy, a_yx = p[6:]
    M = np.array([[1, a_yz, a_zy], [a_xz, 1, a_zx], [a_xy, a_yx, 1]])
    np.testing.assert_allclose(tr.acc_K(), np.diag(tr.acc_scale) @ M)
    # Eq. 6 written out, for one raw sample
    y = np.array([33000.0, 31000.0, 34000.0])
    l = y - tr.acc_bias
    s_x = tr.acc_scale[0]
    g_x = s_x * l[0] + a_yz * s_x * l[1] + a_zy * s_x * l[2]
    assert tr.calibrate_acc(y[None])[0, 0] == pytest.approx(g_x)
    d = tr.to_dict()
    assert list(d["gyro"]) == ["b_x", "b_y", "b_z", "s_x", "s_y", "s_z", "a_yz", "a_zy", "a_xz", "a_zx", "a_xy", "a_yx"]
    assert d["gyro"]["s_y"] == tr.gyro_scale[1]
    xs = default_truth("xsens")
    assert 410 < 1 / xs.acc_scale.mean() < 420 and 4700 < 1 / xs.gyro_scale.mean() < 4800
    assert np.all((xs.acc_bias > 32300) & (xs.acc_bias < 33400))
    assert np.all((tr.acc_bias > 31400) & (tr.acc_bias < 33700)) and np.all(np.abs(tr.acc_scale - 0.006) < 3e-4)
    with pytest.raises(MetaoptError, match="unknown preset"):
        default_truth("mti")
    with pytest.raises(MetaoptError, match="acc_scale has a zero"):
        ImuTruth(
            tr.acc_bias, np.array([0.006, 0.0, 0.006]), tr.acc_misalignment,
            tr.gyro_bias, tr.gyro_scale, tr.gyro_misalignment,
        )  # fmt: skip


def test_noise_free_data_invert_exactly():
    rec, tr = make_synthetic(2, n_poses=6, t_init=5.0, acc_noise=0.0, gyro_noise=0.0, quantize=False)
    a = tr.calibrate_acc(rec.acc)
    w = tr.calibrate_gyro(rec.gyro)
    static = np.zeros(rec.n_samples, dtype=bool)
    for start, stop in tr.static_bounds:
        static[start:stop] = True
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), tr.gravity, rtol=1e-9)  # pure rotations: ||f|| = g
    np.testing.assert_allclose(np.linalg.norm(w[static], axis=1), EARTH_RATE, rtol=1e-6)  # static: Earth rate
    for k, (start, stop) in enumerate(tr.static_bounds):
        expected = np.broadcast_to(tr.gravity_directions[k], (stop - start, 3))
        np.testing.assert_allclose(a[start:stop] / tr.gravity, expected, atol=1e-9)


def test_static_samples_have_norm_g_within_noise(synth):
    rec, tr = synth
    static = np.concatenate([np.arange(a, b) for a, b in tr.static_bounds])
    err = np.linalg.norm(tr.calibrate_acc(rec.acc[static]), axis=1) - tr.gravity
    sigma = np.sqrt(tr.acc_noise**2 + 1 / 12) * tr.acc_scale.mean()  # white noise plus quantisation, in m/s^2
    assert abs(err.mean()) < 5 * sigma / np.sqrt(err.size)
    assert err.std() == pytest.approx(sigma, rel=0.1)
    moving = np.ones(rec.n_samples, dtype=bool)
    moving[static] = False
    # pure rotations keep ||f|| = g during the motions too
    assert np.abs(np.linalg.norm(tr.calibrate_acc(rec.acc[moving]), axis=1) - tr.gravity).max() < 8 * sigma


def test_gyro_motion_maps_one_gravity_direction_onto_the_next(synth):
    rec, tr = synth
    w = tr.calibrate_gyro(rec.gyro)
    a = tr.calibrate_acc(rec.acc)
    b = tr.static_bounds
    errors = []
    for k in range(len(b) - 1):
        i0, i1 = b[k, 1] - 1, b[k + 1, 0] + 1  # last static sample of pose k to first of pose k+1
        R = integrate(w[i0:i1], rec.t[i0:i1])
        u_k = a[b[k, 0] : b[k, 1]].mean(axis=0)
        u_next = a[b[k + 1, 0] : b[k + 1, 1]].mean(axis=0)
        pred = R.inv().apply(u_k / np.linalg.norm(u_k))
        errors.append(np.degrees(np.arccos(np.clip(pred @ (u_next / np.linalg.norm(u_next)), -1, 1))))
        assert np.degrees(R.magnitude()) > 20  # every motion is a real rotation
    assert max(errors) < 0.5, errors


def test_static_detection_finds_every_pose(synth):
    rec, tr = synth
    iv = detect_static(rec.t, rec.acc, t_init=20.0)
    assert len(iv) == 12 + 1
    assert np.all(iv.starts >= tr.static_bounds[:, 0]) and np.all(iv.stops <= tr.static_bounds[:, 1])


def test_determinism_and_seeding():
    a, ta = make_synthetic(7, n_poses=3, t_init=5.0)
    b, tb = make_synthetic(7, n_poses=3, t_init=5.0)
    c, _ = make_synthetic(8, n_poses=3, t_init=5.0)
    np.testing.assert_array_equal(a.acc, b.acc)
    np.testing.assert_array_equal(a.gyro, b.gyro)
    np.testing.assert_array_equal(ta.static_bounds, tb.static_bounds)
    assert a.source == "synthetic(seed=7)"
    assert a.n_samples != c.n_samples or not np.array_equal(a.acc, c.acc)
    g1, _ = make_synthetic(np.random.default_rng(7), n_poses=3, t_init=5.0)
    np.testing.assert_array_equal(g1.acc, a.acc)  # an int seed is default_rng(seed)
    assert g1.source == "synthetic(rng)"


def test_quantised_counts_and_protocol_shape():
    rec, tr = make_synthetic(4, n_poses=5, t_init=10.0, static_duration=(3, 4), motion_duration=(2, 2.5))
    assert rec.acc_units == rec.gyro_units == "counts"
    assert np.all(rec.acc == np.rint(rec.acc)) and np.all((rec.acc >= 0) & (rec.acc <= 65535))
    assert tr.static_bounds[0].tolist() == [0, 1000]
    lengths = np.diff(tr.static_bounds, axis=1).ravel()[1:]
    assert np.all((lengths >= 299) & (lengths <= 401))
    gaps = tr.static_bounds[1:, 0] - tr.static_bounds[:-1, 1]
    assert np.all((gaps >= 199) & (gaps <= 251))
    assert rec.duration == pytest.approx(rec.t[-1]) and np.all(np.diff(rec.t) > 0)


def test_dynamic_acceleration_only_moves_the_motion_samples():
    kw = {"n_poses": 4, "t_init": 5.0, "acc_noise": 0.0, "gyro_noise": 0.0, "quantize": False}
    still, tr = make_synthetic(9, **kw)
    shaken, _ = make_synthetic(9, dynamic_acc=0.5, **kw)
    static = np.zeros(still.n_samples, dtype=bool)
    for a, b in tr.static_bounds:
        static[a:b] = True
    np.testing.assert_allclose(shaken.acc[static], still.acc[static], rtol=1e-12)
    np.testing.assert_array_equal(shaken.gyro, still.gyro)
    dev = np.abs(np.linalg.norm(tr.calibrate_acc(shaken.acc[~static]), axis=1) - tr.gravity)
    assert 0.2 < dev.max() <= 0.5 + 1e-9


def test_pose_gravity_directions_are_spread_on_the_sphere():
    R, rotvecs = pose_sequence(np.random.default_rng(0), 400)
    u = R.inv().apply([0.0, 0.0, 1.0])
    assert np.abs(u.mean(axis=0)).max() < 4 / np.sqrt(3 * len(u))  # uniform: each mean ~ N(0, 1/(3n))
    tilt = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", u[1:], u[:-1]), -1, 1)))
    assert tilt.min() >= 30 - 1e-6 and tilt.max() <= 150 + 1e-6
    chained = R[:-1] * Rotation.from_rotvec(rotvecs)
    np.testing.assert_allclose(chained.as_quat(canonical=True), R[1:].as_quat(canonical=True), atol=1e-12)


def test_smootherstep_profile():
    tau = np.linspace(0, 1, 1001)
    s, ds = smootherstep(tau)
    assert s[0] == 0 and s[-1] == 1 and ds[0] == 0 and ds[-1] == 0 and np.all(np.diff(s) >= 0)
    np.testing.assert_allclose(np.gradient(s, tau)[1:-1], ds[1:-1], atol=1e-3)


def test_bad_arguments():
    with pytest.raises(MetaoptError, match="n_poses >= 1"):
        make_synthetic(0, n_poses=0)
    with pytest.raises(MetaoptError, match="time_jitter"):
        make_synthetic(0, time_jitter=0.01)
    rec, _ = make_synthetic(0, n_poses=2, t_init=5.0, time_jitter=0.001)
    assert np.all(np.diff(rec.t) > 0) and not np.allclose(np.diff(rec.t), 0.01)
