"""Standard deviations that hold with few poses (issue 17, section 2).

The accelerometer's small-sample correction against the CR1 sandwich it replaces, at 12 poses;
the synthetic generator's pose-count and noise options; the gyroscope's still-period bias sd
against a Monte Carlo of the still-period mean. The full measurement (12, 20, 30 poses, 1x and
3x noise, 24 seeds, both sensors) is benchmarks/bench_imu_sd_coverage.py.
"""

import itertools

import numpy as np
import pytest
import yaml

from metaopt import RunRecord, minimize
from metaopt.errors import MetaoptError
from metaopt.optimizers.lm import LevenbergMarquardt
from problems.imu import ImuGyro
from problems.imu.data.static import detect_static
from problems.imu.data.synthetic import default_truth, make_synthetic
from problems.imu.fit.moments import calibrate_accelerometer
from problems.imu.judge import accel as accel_judge
from problems.imu.judge.gyro import still_bias
from problems.imu.model.triad import TRI9, gram, gram_to_tri9


# -- the generator ---------------------------------------------------------------------------------
def test_noise_scale_one_is_the_default_recording_bit_for_bit():
    a, ta = make_synthetic(3, n_poses=4)
    b, tb = make_synthetic(3, n_poses=4, noise_scale=1.0)
    for key in ("t", "acc", "gyro"):
        assert np.array_equal(getattr(a, key), getattr(b, key))
    assert (ta.acc_noise, ta.gyro_noise) == (tb.acc_noise, tb.gyro_noise)


def test_noise_scale_multiplies_both_noise_levels_on_the_same_random_stream():
    base = default_truth()
    a, ta = make_synthetic(5, n_poses=3, noise_scale=3.0)
    b, _ = make_synthetic(5, n_poses=3, acc_noise=3 * base.acc_noise, gyro_noise=3 * base.gyro_noise)
    assert np.array_equal(a.acc, b.acc) and np.array_equal(a.gyro, b.gyro)
    assert ta.acc_noise == pytest.approx(3 * base.acc_noise) and ta.gyro_noise == pytest.approx(3 * base.gyro_noise)
    # the still period shows it: 3 x 1.35 counts (plus rounding) and 3 x 28 counts per axis
    n = int(np.searchsorted(a.t, a.t[0] + 40.0))
    np.testing.assert_allclose(a.acc[:n].std(axis=0), np.sqrt((3 * base.acc_noise) ** 2 + 1 / 12), rtol=0.05)
    np.testing.assert_allclose(a.gyro[:n].std(axis=0), 3 * base.gyro_noise, rtol=0.05)
    with pytest.raises(MetaoptError, match="noise_scale"):
        make_synthetic(0, noise_scale=-1.0)


def test_pose_count_sets_the_static_intervals_found():
    rec, truth = make_synthetic(2, n_poses=12, t_init=50.0)
    assert truth.static_bounds.shape == (13, 2) and truth.gravity_directions.shape == (13, 3)
    assert len(detect_static(rec.t, rec.acc, k=6.0)) == 13  # the still period and the 12 poses


# -- the accelerometer at 12 poses -----------------------------------------------------------------
@pytest.fixture(scope="module")
def twelve_poses():
    """z of the CR1 sandwich (the previous default) and of the reported sd on 8 recordings with 12 poses."""
    z: dict[str, list[np.ndarray]] = {"cr1": [], "robust": [], "white": []}
    for seed in range(8):
        rec, truth = make_synthetic(seed, n_poses=12, t_init=50.0)
        st = detect_static(rec.t, rec.acc, k=6.0)
        x = calibrate_accelerometer(rec.acc[st.mask(rec.acc.shape[0])], truth.gravity)[0]
        ev = accel_judge.AccelEvidence(rec, st, None, 50.0, truth.gravity, TRI9, "model=tri9", True)
        x_true = gram_to_tri9(gram(truth.acc_K()[None]), truth.acc_bias[None])[0]
        for errors in z:
            z[errors].append(accel_judge.uncertainty(ev, x, errors).z_scores(x_true))
    return {k: np.array(v) for k, v in z.items()}


def test_reported_accelerometer_sd_holds_at_12_poses_where_cr1_did_not(twelve_poses):
    def stats(z):
        return float(np.sqrt(np.mean(z**2))), float(np.abs(z).max())

    rms, top = stats(twelve_poses["robust"])
    assert 0.6 <= rms <= 1.3 and top < 4.0, (rms, top)
    rms1, top1 = stats(twelve_poses["cr1"])  # measured: 1.56 and 5.96 on these seeds
    assert rms1 > 1.4 and top1 > 5.0, (rms1, top1)


def test_reported_accelerometer_sd_is_never_below_the_white_sd_nor_the_shrunk_cr2():
    rec, truth = make_synthetic(6, n_poses=12, t_init=50.0)
    st = detect_static(rec.t, rec.acc, k=6.0)
    x = calibrate_accelerometer(rec.acc[st.mask(rec.acc.shape[0])], truth.gravity)[0]
    ev = accel_judge.AccelEvidence(rec, st, None, 50.0, truth.gravity, TRI9, "model=tri9", True)
    u = {e: accel_judge.uncertainty(ev, x, e) for e in accel_judge.ERRORS}
    w = (st.starts.size - 9) / st.starts.size  # the sandwich's weight: its degrees of freedom over the intervals
    shrunk = (1 - w) * u["white"].cov + w * u["cr2"].cov
    d = u["robust"].sd
    # in the Loewner order: cov - white and cov - shrunk have no negative eigenvalue (relative to the sd)
    for other in (u["white"].cov, shrunk):
        assert np.linalg.eigvalsh((u["robust"].cov - other) / np.outer(d, d)).min() > -1e-9
    # and no larger: the Loewner maximum of the two, computed here from the sandwiches themselves
    np.testing.assert_allclose(u["robust"].cov, accel_judge.loewner_max(u["white"].cov, shrunk), rtol=1e-9)
    assert u["robust"].method.startswith("robust: the larger") and "CR2" in u["robust"].method
    assert u["cr1"].method.startswith("cr1:") and u["cr2"].method.startswith("cr2:")
    with pytest.raises(MetaoptError, match="errors"):
        accel_judge.uncertainty(ev, x, "cr4")


def test_cr2_is_the_cr1_sandwich_with_leverage_corrected_scores():
    """On a linear model with few clusters CR2 equals the (I - H_gg)^-1/2 formula written out in n x n."""
    rng = np.random.default_rng(0)
    lengths = np.array([7, 5, 9, 6, 8, 7])
    J = rng.standard_normal((lengths.sum(), 3)) * np.array([1.0, 1e3, 1e-3])
    r = rng.standard_normal(lengths.sum())
    r -= J @ np.linalg.lstsq(J, r, rcond=None)[0]  # residuals of a least-squares fit
    cr1, cr2, cr3 = accel_judge.cluster_sandwiches(J, r, lengths)
    B = np.linalg.inv(J.T @ J)
    H = J @ B @ J.T
    edges = np.concatenate([[0], np.cumsum(lengths)])
    s1, s2 = [], []
    for a, b in itertools.pairwise(edges):
        w, V = np.linalg.eigh(np.eye(b - a) - H[a:b, a:b])
        s1.append(J[a:b].T @ r[a:b])
        s2.append(J[a:b].T @ (V @ np.diag(w**-0.5) @ V.T) @ r[a:b])
    G, p = lengths.size, 3
    np.testing.assert_allclose(cr1, G / (G - p) * B @ np.cov(np.array(s1).T, bias=True) * G @ B, rtol=1e-8)
    S2 = np.array(s2)
    np.testing.assert_allclose(cr2, B @ S2.T @ S2 @ B, rtol=1e-8)
    # CR3: the jackknife, each cluster's one-step change of the fit, (J^T J - J_k^T J_k)^-1 J_k^T r_k
    D = [np.linalg.solve(J.T @ J - J[a:b].T @ J[a:b], J[a:b].T @ r[a:b]) for a, b in itertools.pairwise(edges)]
    D = np.array(D)
    np.testing.assert_allclose(cr3, (G - 1) / G * D.T @ D, rtol=1e-8)


# -- the gyroscope's still-period bias ------------------------------------------------------------
def test_still_period_bias_sd_matches_a_monte_carlo_of_the_still_period_mean():
    """Over 200 recordings (random orientation, so random Earth-rate direction) z = error / sd is unit normal."""
    truth = default_truth()
    z = []
    for seed in range(200):
        rec, tr = make_synthetic(seed, n_poses=1, t_init=50.0, static_duration=(1.0, 1.0), motion_duration=(1.0, 1.0))
        mean, sd = still_bias(rec, 50.0, tr.gyro_K())
        z.append((mean - truth.gyro_bias) / sd)
    z = np.array(z)
    rms = np.sqrt(np.mean(z**2, axis=0))  # the RMS of n unit normals is 1 +- 1 / sqrt(2 n)
    assert np.all((rms > 0.85) & (rms < 1.15)), rms  # 200 per axis: +- 0.05
    assert 0.9 < np.sqrt(np.mean(z**2)) < 1.1, rms  # 600: +- 0.03
    assert np.abs(z.mean(axis=0)).max() < 0.2
    # without the Earth-rate part the sd would be too small by a visible margin
    n = int(np.searchsorted(rec.t, rec.t[0] + 50.0))
    noise_only = np.sqrt(truth.gyro_noise**2 + 1 / 12) / np.sqrt(n)
    assert np.all(sd > 1.08 * noise_only), sd / noise_only


def test_gravity_method_reports_the_still_period_bias_with_its_sd(tmp_path):
    p = ImuGyro(method="gravity", data_seed=0)
    res = minimize(p, LevenbergMarquardt(restarts=False), budget=400, seed=0, x0=p.initial_guess())
    unc = p.uncertainty(res.x)
    assert unc.fixed_names == ("b_x", "b_y", "b_z")
    np.testing.assert_allclose(unc.fixed_values, p.gyro_bias0)
    assert np.all(unc.fixed_sd > 0) and "still-period bias" in unc.method
    plain = unc.to_dict()
    assert set(plain["fixed"]) == {"b_x", "b_y", "b_z"} and "b_x" not in plain["parameters"]
    back = type(unc).from_dict(plain)
    np.testing.assert_allclose(back.fixed_sd, unc.fixed_sd)
    shown = p.solution_report(res.x).printable()["uncertainty (1 sd)"]
    assert shown["b_x (not fitted)"].endswith(f"+- {unc.fixed_sd[0]:.2g}")
    path = p.save_artifacts(RunRecord.from_run(p, res), tmp_path)[0]
    gyro = yaml.safe_load(path.read_text())["gyroscope"]["parameters"]
    assert gyro["b_x"]["fitted"] is False and gyro["b_x"]["sd"] == pytest.approx(unc.fixed_sd[0])
    assert gyro["s_x"]["sd"] == pytest.approx(unc.sd[0])
