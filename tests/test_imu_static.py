"""Static-interval detection (Tedaldi et al. 2014): kernels, synthetic truth, the shared recording."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.lib.stride_tricks import sliding_window_view

from conftest import xsens_dir
from metaopt.errors import MetaoptError
from problems.imu.data.recording import load_recording
from problems.imu.data.static import (
    StaticIntervals,
    detect_static,
    detect_static_sweep,
    initial_variance_norm,
    rolling_variance_norm,
    runs,
)
from problems.imu.data.synthetic import make_synthetic


@pytest.fixture(scope="module")
def synth():
    return make_synthetic(11, n_poses=14, t_init=20.0)


def test_rolling_variance_matches_direct_windows():
    rng = np.random.default_rng(0)
    x = 32768 + rng.normal(0, 3.3, (700, 3)).cumsum(axis=0) * 0.1 + rng.normal(0, 3, (700, 3))
    s = rolling_variance_norm(x, 11)
    direct = np.linalg.norm(sliding_window_view(x, 11, axis=0).var(axis=-1), axis=1)
    assert np.all(np.isnan(s[:5])) and np.all(np.isnan(s[-5:]))
    np.testing.assert_allclose(s[5:-5], direct, rtol=1e-9)


def test_runs_and_interval_helpers():
    mask = np.array([0, 1, 1, 1, 0, 0, 1, 1, 0, 1, 1, 1, 1], dtype=bool)
    starts, stops = runs(mask)
    assert starts.tolist() == [1, 6, 9] and stops.tolist() == [4, 8, 13]
    starts, stops = runs(mask, min_length=3)
    assert starts.tolist() == [1, 9] and stops.tolist() == [4, 13]
    iv = StaticIntervals(starts=starts, stops=stops, k=6.0, s_init=2.0)
    assert len(iv) == 2 and iv.threshold == 12.0 and iv.lengths.tolist() == [3, 4]
    np.testing.assert_array_equal(iv.mask(13), [0, 1, 1, 1, 0, 0, 0, 0, 0, 1, 1, 1, 1])
    assert iv.labels(13).tolist() == [-1, 0, 0, 0, -1, -1, -1, -1, -1, 1, 1, 1, 1]
    x = np.arange(39, dtype=float).reshape(13, 3)
    np.testing.assert_allclose(iv.means(x), [x[1:4].mean(axis=0), x[9:13].mean(axis=0)])
    assert iv.samples(x).shape == (7, 3)
    assert iv.motions().tolist() == [[4, 9]]
    with pytest.raises(MetaoptError, match="overlap"):
        StaticIntervals(starts=np.array([0, 3]), stops=np.array([5, 8]), k=1.0, s_init=1.0)


def test_detects_every_true_pose(synth):
    rec, truth = synth
    iv = detect_static(rec.t, rec.acc, t_init=20.0)
    bounds = truth.static_bounds
    assert len(iv) == len(bounds) == 15
    # each detected interval lies inside its true static period, losing at most about one window
    assert np.all(iv.starts >= bounds[:, 0]) and np.all(iv.stops <= bounds[:, 1])
    assert np.all(iv.starts - bounds[:, 0] <= 60) and np.all(bounds[:, 1] - iv.stops <= 60)
    assert iv.s_init == pytest.approx(initial_variance_norm(rec.t, rec.acc, 20.0))
    # the per-axis variance over the still period is the noise plus 1/12 count^2 of quantisation
    assert iv.s_init == pytest.approx(np.sqrt(3) * (truth.acc_noise**2 + 1 / 12), rel=0.15)


def test_sweep_returns_every_good_k(synth):
    rec, _ = synth
    found = detect_static_sweep(rec.t, rec.acc, ks=[2, 4, 6, 8], t_init=20.0)
    assert [f.k for f in found] == [2.0, 4.0, 6.0, 8.0]
    assert all(len(f) == 15 for f in found)
    assert all(f.s_init == found[0].s_init for f in found)
    # a larger k widens the intervals (the threshold only grows)
    assert np.all(found[-1].lengths >= found[0].lengths)
    assert detect_static_sweep(rec.t, rec.acc, ks=[6], t_init=20.0, min_intervals=15)[0].k == 6.0
    with pytest.raises(MetaoptError, match=r"k=2: 15, k=6: 15.*t_init = 20 s"):
        detect_static_sweep(rec.t, rec.acc, ks=[2, 6], t_init=20.0, min_intervals=16)
    with pytest.raises(TypeError, match="unexpected keyword"):
        detect_static_sweep(rec.t, rec.acc, thresh=3)


def test_too_few_intervals_is_a_clear_error(synth):
    rec, _ = synth
    msg = r"found 15 static interval\(s\) with k = 6.*20 are needed.*s_init = .*larger k"
    with pytest.raises(MetaoptError, match=msg):
        detect_static(rec.t, rec.acc, t_init=20.0, min_intervals=20)
    # a t_init reaching into the motions inflates s_init until everything looks static
    with pytest.raises(MetaoptError, match=r"found 1 static interval.*t_init = 60 s.*smaller t_init"):
        detect_static(rec.t, rec.acc, t_init=60.0)


def test_bad_parameters(synth):
    rec, _ = synth
    with pytest.raises(MetaoptError, match="window=100 must be an odd"):
        detect_static(rec.t, rec.acc, window=100)
    with pytest.raises(MetaoptError, match=r"t_init=1000.0 s must be positive and shorter than the recording"):
        detect_static(rec.t, rec.acc, t_init=1000.0)
    with pytest.raises(MetaoptError, match="acc"):
        detect_static(rec.t, rec.acc[:, :2])
    flat = np.full_like(rec.acc, 33000.0)
    with pytest.raises(MetaoptError, match="noise-free"):
        detect_static(rec.t, flat, t_init=20.0)


def test_shared_recording_has_38_intervals_at_k6():
    d = xsens_dir()
    if not (d / "xsens_acc.mat").exists():
        pytest.skip(f"shared Xsens recording not found in {d} (set METAOPT_XSENS_DIR)")
    rec = load_recording(d / "xsens_acc.mat")
    iv = detect_static(rec.t, rec.acc, t_init=50.0, k=6.0)
    assert len(iv) == 38  # IMU-TK finds 38 (docs/IMU.md section 5)
    assert iv.starts[0] == 50 and rec.t[iv.stops[0]] > 45.0  # the initial still period comes first
    assert np.all(iv.lengths >= 100)
    # the per-interval mean norm of the raw counts stays near 415 counts/(m/s^2) * g
    norms = np.linalg.norm(iv.means(rec.acc) - 32768.0, axis=1)
    assert np.all((norms > 3000) & (norms < 5000))
    ks = [f.k for f in detect_static_sweep(rec.t, rec.acc)]
    assert ks == [float(k) for k in range(2, 11)]
