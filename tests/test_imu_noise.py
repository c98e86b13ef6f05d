"""problems/imu/model/noise.py: Allan deviation, white noise, bias instability, rate random walk of the still period."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from conftest import xsens_dir
from metaopt.errors import MetaoptError
from problems.imu.constants import STANDARD_GRAVITY
from problems.imu.data.recording import ImuRecording, load_recording
from problems.imu.data.static import detect_static
from problems.imu.data.synthetic import make_synthetic
from problems.imu.fit.moments import calibrate_accelerometer
from problems.imu.model.allan import allan_deviation, octave_taus
from problems.imu.model.noise import BIAS_INSTABILITY_FACTOR, axis_noise, noise_model, sensor_noise
from problems.imu.model.triad import params_to_Kb
from problems.imu.output.allan_plot import save_allan_plot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def white_recording(
    acc_density: np.ndarray, gyro_density: np.ndarray, *, rate: float = 100.0, duration: float = 300.0, seed: int = 1
) -> ImuRecording:
    """An all-still SI recording with white noise of the given densities: sigma per sample = density * sqrt(rate)."""
    rng = np.random.default_rng(seed)
    n = int(duration * rate)
    t = np.arange(n) / rate
    acc = np.array([0.3, -0.2, STANDARD_GRAVITY]) + rng.normal(size=(n, 3)) * (acc_density * np.sqrt(rate))
    gyro = np.array([1e-3, -2e-3, 5e-4]) + rng.normal(size=(n, 3)) * (gyro_density * np.sqrt(rate))
    return ImuRecording(t=t, acc=acc, gyro=gyro, acc_units="m/s^2", gyro_units="rad/s", source="white")


ACC_DENSITY = np.array([8e-4, 1.2e-3, 2e-3])  # m/s/sqrt(s)
GYRO_DENSITY = np.array([5e-4, 3e-4, 1e-3])  # rad/sqrt(s)


@pytest.fixture(scope="module")
def white_model():
    return noise_model(white_recording(ACC_DENSITY, GYRO_DENSITY), None)


def test_octave_taus_run_to_a_ninth_of_the_period():
    taus = octave_taus(5000, 100.0)
    assert taus[0] == pytest.approx(0.01)
    assert np.allclose(taus[1:] / taus[:-1], 2.0)
    assert taus[-1] <= 50.0 / 9 < 2 * taus[-1]


# (1) white noise of a set density is recovered on every axis of both sensors
def test_white_noise_density_recovered_within_10_percent(white_model):
    for sensor, density in ((white_model.accelerometer, ACC_DENSITY), (white_model.gyroscope, GYRO_DENSITY)):
        assert sensor is not None
        got = np.array(sensor.white_density, dtype=float)
        assert np.all(np.abs(got / density - 1) < 0.10), (sensor.sensor, got, density)
        for a, n in zip(sensor.axes, density, strict=True):
            # the curve is the -1/2 line: sigma(tau) = N / sqrt(tau), here at the shortest tau
            assert a.adev[0] == pytest.approx(n / np.sqrt(a.tau[0]), rel=0.05)
            # pure white noise falls all the way: no floor, no +1/2 slope, and both are said
            assert a.bias_instability_tau >= a.tau[-3]
            assert a.rate_random_walk is None and "not seen" in (a.rate_random_walk_note or "")
            assert a.bias_instability == pytest.approx(a.adev.min() / BIAS_INSTABILITY_FACTOR)


def test_to_dict_is_plain_yaml(white_model):
    d = white_model.to_dict()
    text = yaml.safe_dump(d, sort_keys=False)
    back = yaml.safe_load(text)
    acc_x = back["accelerometer"]["x"]
    assert acc_x["velocity_random_walk"]["unit"] == "m/s/sqrt(s)"
    assert acc_x["velocity_random_walk"]["value"] == pytest.approx(white_model.accelerometer.axes[0].white_density)
    assert back["gyroscope"]["y"]["angle_random_walk"]["unit"] == "rad/sqrt(s)"
    assert back["gyroscope"]["z"]["rate_random_walk"]["value"] is None
    assert back["gyroscope"]["z"]["rate_random_walk"]["reason"]
    assert len(back["gyroscope"]["allan_deviation"]["tau_s"]) == len(back["gyroscope"]["allan_deviation"]["x"])
    assert "allan_deviation" not in white_model.to_dict(curve=False)["accelerometer"]


# (2) a random walk series: +1/2 slope and its rate random walk
def test_random_walk_gives_plus_half_slope_and_rate_random_walk():
    rate, K = 100.0, 1e-3  # K in (unit)/sqrt(s): steps of K / sqrt(rate) per sample
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(0.0, K / np.sqrt(rate), int(600 * rate)))
    a = axis_noise(x, rate)
    slope = np.polyfit(np.log10(a.tau), np.log10(a.adev), 1)[0]
    assert slope == pytest.approx(0.5, abs=0.1)
    assert a.rate_random_walk is not None
    assert a.rate_random_walk == pytest.approx(K, rel=0.20)  # 100 seeds: std 4 %, worst 13 %
    assert a.rrw_fit_tau is not None and a.rrw_fit_tau[1] == a.tau[-1]
    assert a.white_density is None and "no -1/2 slope" in (a.white_note or "")


def test_white_plus_random_walk_gives_both_figures():
    rate, N, K = 10.0, 1e-3, 1e-3
    rng = np.random.default_rng(4)
    n = int(3600 * rate)
    x = np.cumsum(rng.normal(0.0, K / np.sqrt(rate), n)) + rng.normal(0.0, N * np.sqrt(rate), n)
    a = axis_noise(x, rate)
    assert a.white_density == pytest.approx(N, rel=0.10)
    assert a.rate_random_walk == pytest.approx(K, rel=0.25)  # 60 seeds: std 6 %, worst 20 %
    # the minimum lies near the crossover sqrt(3) N / K = 1.7 s, between the two fitted parts
    assert a.white_fit_tau is not None and a.rrw_fit_tau is not None
    assert a.white_fit_tau[1] <= a.bias_instability_tau < a.rrw_fit_tau[0]
    assert 0.4 < a.bias_instability_tau < 8.0


# (3) the synthetic recording: its still period, truth noise in counts through the truth K
@pytest.mark.parametrize("preset_seed", [0, 7])
def test_synthetic_still_period_densities_match_truth(preset_seed):
    rec, truth = make_synthetic(seed=preset_seed, t_init=60.0)
    model = noise_model(rec, 60.0, acc_K=truth.acc_K(), gyro_K=truth.gyro_K())
    for sensor, K, sigma in (
        (model.accelerometer, truth.acc_K(), truth.acc_noise),
        (model.gyroscope, truth.gyro_K(), truth.gyro_noise),
    ):
        assert sensor is not None and sensor.converted_with_K and sensor.input_units == "counts"
        # K n with n white, sigma counts per axis: SI axis i has sigma ||K_i|| per sample
        expected = sigma * np.linalg.norm(K, axis=1) / np.sqrt(rec.rate)
        got = np.array(sensor.white_density, dtype=float)
        assert np.all(np.abs(got / expected - 1) < 0.10), (sensor.sensor, got, expected)
        assert sensor.n_samples == pytest.approx(60.0 * rec.rate, abs=1)


# (4) the shared Xsens recording
def test_xsens_figures_are_finite_and_plausible():
    d = xsens_dir()
    if not (d / "xsens_acc.mat").is_file():
        pytest.skip(f"shared Xsens recording not found at {d} (set METAOPT_XSENS_DIR to its folder)")
    rec = load_recording(d / "xsens_acc.mat", d / "xsens_gyro.mat")
    gravity = 9.81744
    static = detect_static(rec.t, rec.acc, t_init=50.0)
    x, _ = calibrate_accelerometer(rec.acc[static.mask(rec.n_samples)], gravity)
    acc_K = params_to_Kb(x[None, :], "tri9")[0][0]
    gyro_K = np.eye(3) / 4770.0  # the recording's nominal gyro scale (shared/data/xsens/README.md)
    model = noise_model(rec, 50.0, acc_K=acc_K, gyro_K=gyro_K)
    acc, gyro = model.accelerometer, model.gyroscope
    assert acc is not None and gyro is not None
    assert acc.tau[-1] <= 50.0 / 9
    for s in (acc, gyro):  # captured: pytest shows these lines when an assertion below fails (or with -s)
        for a in s.axes:
            rrw = "None" if a.rate_random_walk is None else f"{a.rate_random_walk:.3g}"
            print(
                f"xsens {s.sensor} {a.axis}: N={a.white_density:.4g} B={a.bias_instability:.4g} "
                f"at {a.bias_instability_tau:.3g} s{' (bound)' if a.bias_instability_is_bound else ''} K={rrw}"
            )
    for s, n_range, b_max in ((acc, (1e-4, 1e-2), 1e-2), (gyro, (1e-5, 5e-3), 5e-3)):
        for a in s.axes:
            assert np.all(np.isfinite(a.adev)) and np.all(a.adev > 0)
            assert a.white_density is not None and n_range[0] < a.white_density < n_range[1], (s.sensor, a)
            assert np.isfinite(a.bias_instability) and 0 < a.bias_instability < b_max
            assert a.rate_random_walk is None or np.isfinite(a.rate_random_walk)
            assert a.rate_random_walk is not None or a.rate_random_walk_note
    # the white level in counts agrees with the README's per-sample noise (3.3 and 27 counts at 100 Hz)
    acc_counts = np.array(acc.white_density) / np.linalg.norm(acc_K, axis=1) * np.sqrt(rec.rate)
    gyro_counts = np.array(gyro.white_density) * 4770.0 * np.sqrt(rec.rate)
    assert np.all((2.0 < acc_counts) & (acc_counts < 5.0)), acc_counts
    assert np.all((18.0 < gyro_counts) & (gyro_counts < 40.0)), gyro_counts


# (5) the plot
def test_allan_plot_is_a_png(white_model, tmp_path):
    out = save_allan_plot(white_model, tmp_path / "plots" / "allan.png")
    assert out == tmp_path / "plots" / "allan.png"
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    assert [p.name for p in out.parent.iterdir()] == ["allan.png"]  # no temporary file left


def test_allan_plot_of_one_sensor_with_rate_random_walk(tmp_path):
    rate = 10.0
    rng = np.random.default_rng(5)
    n = int(2000 * rate)
    acc = np.array([0.0, 0.0, STANDARD_GRAVITY]) + np.cumsum(rng.normal(0, 2e-3 / np.sqrt(rate), (n, 3)), axis=0)
    acc += rng.normal(0, 1e-3 * np.sqrt(rate), (n, 3))
    rec = ImuRecording(t=np.arange(n) / rate, acc=acc, gyro=None, acc_units="m/s^2", gyro_units=None, source="rw")
    model = noise_model(rec, None)
    assert model.gyroscope is None and model.accelerometer is not None
    assert all(k is not None for k in model.accelerometer.rate_random_walk)
    out = save_allan_plot(model, tmp_path / "allan.png")
    assert out.read_bytes().startswith(PNG_MAGIC)


# (6) bad input
def test_still_period_too_short_raises():
    rec, truth = make_synthetic(seed=0, t_init=40.0)
    with pytest.raises(MetaoptError, match="too short for an Allan deviation"):
        noise_model(rec, 0.2, acc_K=truth.acc_K(), gyro_K=truth.gyro_K())  # 20 samples: taus 0.01, 0.02 s only
    with pytest.raises(MetaoptError, match="too short"):
        allan_deviation(np.arange(8.0), 100.0)


def test_nan_samples_raise():
    rec = white_recording(ACC_DENSITY, GYRO_DENSITY, duration=20.0)
    assert rec.gyro is not None
    gyro = rec.gyro.copy()
    gyro[123, 1] = np.nan
    bad = ImuRecording(t=rec.t, acc=rec.acc, gyro=gyro, acc_units="m/s^2", gyro_units="rad/s", source="nan")
    with pytest.raises(MetaoptError, match=r"gyroscope still period has 1 row\(s\) with NaN.*row 123"):
        noise_model(bad, 10.0)
    assert noise_model(bad, 1.0).gyroscope is not None  # the NaN lies after a 1 s still period
    with pytest.raises(MetaoptError, match="NaN"):
        axis_noise(np.r_[np.zeros(100), np.nan], 100.0)


def test_other_bad_input_raises():
    rec, truth = make_synthetic(seed=0, t_init=40.0)
    with pytest.raises(MetaoptError, match=r"in counts.*pass its calibration matrix K"):
        noise_model(rec, 40.0, acc_K=truth.acc_K())  # the gyro is in counts and has no K
    assert noise_model(rec, 40.0, acc_K=truth.acc_K(), sensors=("accelerometer",)).gyroscope is None
    with pytest.raises(MetaoptError, match="longer than the recording"):
        noise_model(rec, 1e6, acc_K=truth.acc_K(), gyro_K=truth.gyro_K())
    with pytest.raises(MetaoptError, match="t_init must be a positive number"):
        noise_model(rec, -1.0, acc_K=truth.acc_K(), gyro_K=truth.gyro_K())
    with pytest.raises(MetaoptError, match=r"finite \(3, 3\) matrix"):
        sensor_noise(rec.acc[:4000], 100.0, sensor="accelerometer", units="counts", K=np.eye(2))
    with pytest.raises(MetaoptError, match="constant"):
        axis_noise(np.full(1000, 3.0), 100.0)
    with pytest.raises(MetaoptError, match="not one of"):
        noise_model(rec, 40.0, sensors=("magnetometer",))
    t = np.r_[np.arange(1000), np.arange(1010, 2000)] / 100.0  # 0.1 s of dropped samples
    gap = ImuRecording(t=t, acc=np.ones((t.size, 3)), gyro=None, acc_units="m/s^2", gyro_units=None, source="gap")
    with pytest.raises(MetaoptError, match=r"gap of 0\.11 s"):
        noise_model(gap, None)


def test_the_allan_deviation_equals_allantools_oadev():
    """The estimator written in problems/imu/model/allan.py gives allantools' numbers to rounding."""
    allantools = pytest.importorskip("allantools", reason="allantools is a test dependency ([test] extra)")
    from problems.imu.model.allan import octave_taus, overlapping_adev

    rng = np.random.default_rng(3)
    y = rng.normal(size=6000) + 0.02 * np.cumsum(rng.normal(size=6000))  # white noise and a random walk
    taus = octave_taus(y.size, 100.0)
    tau, ref, _, _ = allantools.oadev(y - y.mean(), rate=100.0, data_type="freq", taus=taus)
    ours = overlapping_adev(y - y.mean(), 100.0, np.rint(taus * 100.0).astype(np.int64))
    np.testing.assert_allclose(tau, taus)
    np.testing.assert_allclose(ours, ref, rtol=1e-12)


def test_periodic_prefilter_keeps_every_component_a_median_per_peak_finds():
    """The counting pre-filter only skips peaks that cannot pass: the same components as a median at every peak."""
    import math

    from problems.imu.model.periodic import PERIODIC_MAX, PERIODIC_THRESHOLD, periodic_components

    rng = np.random.default_rng(5)
    rate, n = 100.0, 3000
    t = np.arange(n) / rate
    y = rng.standard_normal(n) + 0.4 * np.sin(2 * np.pi * 7.3 * t) + 0.2 * np.sin(2 * np.pi * 1.7 * t)
    d = y - np.polyval(np.polyfit(np.arange(n), y, 1), np.arange(n))
    w = np.hanning(n)
    P = np.abs(np.fft.rfft(d * w)) ** 2
    brute = []
    for k in range(3, P.size - 2):  # the definition, bin by bin
        if not (P[k] >= P[k - 1] and P[k] > P[k + 1]):
            continue
        lo, hi = max(1, min(k // 2, k - 12)), min(P.size, max(2 * k + 1, k + 16))
        near = np.r_[P[lo : max(lo, k - 3)], P[min(hi, k + 4) : hi]]
        if near.size >= 8 and P[k] / np.median(near) >= PERIODIC_THRESHOLD:
            brute.append((2.0 * math.sqrt(float(np.sum(P[k - 2 : k + 3])) / (n * float(np.sum(w**2)))), k))
    brute.sort(key=lambda c: -c[0])
    found = periodic_components(y, rate)
    assert len(found) == min(len(brute), PERIODIC_MAX) >= 2
    assert [c.frequency_hz for c in found] == [float(np.fft.rfftfreq(n, 1 / rate)[k]) for _, k in brute[:PERIODIC_MAX]]
