"""g-sensitivity of the gyroscope: no false alarms, detection of a known G, and the model that fits it.

The recordings are synthetic; the noise scale, the pose durations and the g-sensitivity matrix
reach ``imu_gyro`` through the dataset's generator (benchmarks/bench_imu_gsensitivity.py
measures the rates over many seeds).
"""

import dataclasses
import functools

import numpy as np
import pytest

import problems.imu.data.dataset as dataset_module
from metaopt import RunRecord, get_problem, minimize
from problems.imu.apply import apply_to_recording
from problems.imu.constants import EARTH_RATE
from problems.imu.data.synthetic import LATITUDE_DEG, default_truth, make_synthetic
from problems.imu.judge.gyro import G_SENSITIVITY_P, g_sensitivity_test
from problems.imu.output.calibration import Calibration, SensorCalibration, load_calibration, save_calibration

G_PHYS = 2e-4 * np.array([[0.3, -1.2, 0.5], [1.1, 0.2, -0.8], [-0.4, 0.9, 1.3]])  # rad/s per m/s^2


def _problem(monkeypatch, seed, method="gravity", noise=1.0, **options):
    base = default_truth()
    levels = {"acc_noise": base.acc_noise * noise, "gyro_noise": base.gyro_noise * noise}
    make = functools.partial(make_synthetic, **(levels | options))
    with monkeypatch.context() as m:
        m.setattr(dataset_module, "make_synthetic", make)
        return get_problem("imu_gyro", method=method, data_seed=seed)


def _expected_G(p):
    """The model's G of a recording made with G_PHYS: raw K_g^-1 (G_PHYS + Earth rate's vertical part) R0^T."""
    truth = p.dataset.truth
    U, _, Vt = np.linalg.svd(p._K_acc @ np.linalg.inv(truth.acc_K()))
    earth = EARTH_RATE * np.sin(np.radians(LATITUDE_DEG)) / truth.gravity
    return np.linalg.inv(truth.gyro_K()) @ (G_PHYS + earth * np.eye(3)) @ (U @ Vt).T


@pytest.mark.parametrize("seed", [0, 36])  # the former test alarmed on these (p = 1.3e-5, 4.2e-8)
def test_no_false_alarm_on_noisy_short_poses_where_the_former_test_alarmed(monkeypatch, seed):
    # three times the shared recording's noise in counts, short poses: the detector lets motion into the poses
    p = _problem(monkeypatch, seed, acc_noise=9.9, gyro_noise=81.0, static_duration=(1.5, 3.0))
    ev = p.evidence()
    former = g_sensitivity_test(dataclasses.replace(ev, static=p.dataset.static), "chi2")
    assert former.pvalue < G_SENSITIVITY_P  # the recording has no g-sensitivity
    assert g_sensitivity_test(ev).pvalue >= G_SENSITIVITY_P
    v = p.verdict(minimize(p, "lm", budget=500, seed=0).x)
    assert v.floor_g_sensitivity is None and v.verdict == "at the noise floor", v.headline()


@pytest.fixture(scope="module")
def with_G():
    """method=gravity_gsens fitted by LM on a recording with G_PHYS, and the gravity method on the same data."""
    mp = pytest.MonkeyPatch()
    try:
        gs = _problem(mp, 1, method="gravity_gsens", gyro_g_sensitivity=G_PHYS)
        gr = _problem(mp, 1, method="gravity", gyro_g_sensitivity=G_PHYS)
    finally:
        mp.undo()
    return gs, minimize(gs, "lm", budget=3000, seed=0), gr


def test_a_known_G_is_detected_and_named(with_G):
    _, _, gr = with_G
    assert g_sensitivity_test(gr.evidence()).pvalue < 1e-12
    v = gr.verdict(minimize(gr, "lm", budget=500, seed=0).x)
    assert v.floor_g_sensitivity is not None and v.floor_g_sensitivity > v.floor_still_period, v.headline()
    assert "g-sensitivity" in v.note and "gravity_gsens" in v.note


def test_gsens_by_lm_recovers_G_within_its_sds(with_G):
    p, res, gr = with_G
    assert p.dim == 18 and p.param_names[9:] == tuple(f"G_{i}{j}" for i in "xyz" for j in "xyz")
    sd = p.uncertainty(res.x).sd[9:]
    z = (res.x[9:] - _expected_G(p).ravel()) / sd
    assert np.all(np.abs(z) < 4), z
    v = p.verdict(res.x)
    assert v.verdict == "at the noise floor" and v.floor_g_sensitivity is None, v.headline()
    assert v.residual < 0.5 * gr.verdict(minimize(gr, "lm", budget=500, seed=0).x).residual


def test_gsens_calibration_round_trips_and_apply_subtracts_G_a(with_G, tmp_path):
    p, res, _ = with_G
    path = p.save_artifacts(RunRecord.from_run(p, res), tmp_path)[0]
    cal = load_calibration(path)
    gyro = cal.gyroscope
    assert gyro is not None and gyro.model == "gravity_gsens" and gyro.G is not None
    np.testing.assert_array_equal(gyro.G, res.x[9:].reshape(3, 3))
    np.testing.assert_allclose(gyro.b, p.gyro_bias0 - gyro.G @ p.specific_force0)
    assert gyro.parameters["G_xy"]["unit"] == "counts/(m/s^2)" and "sd" in gyro.parameters["G_xy"]
    again = load_calibration(save_calibration(cal, tmp_path / "again.yaml"))
    assert again.gyroscope is not None and again.gyroscope.G is not None
    np.testing.assert_array_equal(again.gyroscope.G, gyro.G)
    np.testing.assert_array_equal(again.gyroscope.b, gyro.b)
    # applied to the recording it was fitted on: the fit's residual, which needs G a subtracted
    applied = apply_to_recording(cal, p.dataset.recording, gravity=p.gravity, t_init=50.0)
    ang = p.direction_residuals_deg(res.x)
    assert applied.gyro_direction_rms_deg == pytest.approx(float(np.sqrt(np.mean(ang**2))), rel=1e-6)
    no_g = dataclasses.replace(gyro, model="gravity", G=None)
    plain = apply_to_recording(Calibration(cal.accelerometer, no_g), p.dataset.recording, gravity=p.gravity, t_init=50)
    assert plain.gyro_direction_rms_deg > 2 * applied.gyro_direction_rms_deg


def test_apply_kernel_subtracts_G_a_and_needs_the_accelerometer():
    rng = np.random.default_rng(0)
    K, b, G = np.eye(3) * 2e-4 + 1e-6, np.array([32000.0, 32100.0, 32200.0]), rng.normal(size=(3, 3))
    sc = SensorCalibration(sensor="gyroscope", model="gravity_gsens", K=K, b=b, input_units="counts", G=G)
    raw, a = rng.normal(32000, 50, (5, 3)), rng.normal(0, 9.8, (5, 3))
    np.testing.assert_allclose(sc.apply(raw, a), (raw - b - a @ G.T) @ K.T)
    with pytest.raises(Exception, match="needs the calibrated accelerometer"):
        sc.apply(raw)
    with pytest.raises(Exception, match="belongs to model gravity_gsens"):
        SensorCalibration(sensor="gyroscope", model="gravity", K=K, b=b, input_units="counts", G=G)
    with pytest.raises(Exception, match="belongs to model gravity_gsens"):
        SensorCalibration(sensor="gyroscope", model="gravity_gsens", K=K, b=b, input_units="counts")
    rec, _ = make_synthetic(seed=0, t_init=50.0)
    with pytest.raises(Exception, match="no accelerometer section"):
        apply_to_recording(Calibration(gyroscope=sc), rec, gravity=9.81, t_init=50.0)
