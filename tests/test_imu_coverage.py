"""What a recording cannot tell: pose coverage, the gravity's own uncertainty, periodic disturbances, the Allan plot."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from conftest import run_cli, run_cli_in_process
from metaopt import get_problem
from metaopt.errors import MetaoptError
from problems.imu.data.dataset import (
    STANDARD_GRAVITY_SD,
    WGS84_SD,
    DataOptions,
    Dataset,
    gravity_uncertainty,
    load_dataset,
)
from problems.imu.data.recording import ImuRecording
from problems.imu.data.static import detect_static
from problems.imu.data.subset import keep_poses, kept_poses
from problems.imu.data.synthetic import make_synthetic
from problems.imu.fit.accel import ImuAccel
from problems.imu.fit.moments import calibrate_accelerometer
from problems.imu.judge.coverage import MIN_POSES, check_gyro_poses, coverage, interval_means
from problems.imu.judge.verdict import AT_FLOOR, UNDETERMINED
from problems.imu.model.noise import axis_noise, noise_model
from problems.imu.model.periodic import periodic_components
from problems.imu.model.triad import TRI9
from problems.imu.output.allan_plot import AXIS_COLOURS, allan_figure

G = 9.81744


def _subset(full: Dataset, keep: list[int]) -> Dataset:
    assert full.static is not None
    rec, st = kept_poses(full.recording, full.static, keep, full.options.t_init)
    return Dataset(rec, None, full.gravity, st, None, full.options)


def _directions(ds: Dataset) -> np.ndarray:
    """True gravity directions of the detected intervals (the synthetic truth's calibration)."""
    assert ds.static is not None and ds.truth is not None
    m = interval_means(ds.static.samples(ds.recording.acc), ds.static.lengths)
    a = (m - ds.truth.acc_bias) @ np.asarray(ds.truth.acc_K()).T
    return np.asarray(a / np.linalg.norm(a, axis=1, keepdims=True))


def _lsq(ds: Dataset, x0: np.ndarray) -> np.ndarray:
    """tri9 by least squares on ||K (y - b)||^2 - g^2 over the static samples, from ``x0``, unbounded."""
    from scipy.optimize import least_squares

    assert ds.static is not None
    Y = ds.static.samples(ds.recording.acc)
    scale = np.abs(x0) + 1e-3

    def r(z: np.ndarray) -> np.ndarray:
        K, b = TRI9.Kb((z * scale)[None, :])
        a = (Y - b[0]) @ K[0].T
        return np.einsum("ni,ni->n", a, a) - G**2

    return np.asarray(least_squares(r, x0 / scale, xtol=1e-12, ftol=1e-12).x * scale)


def _write_csv(rec: ImuRecording, path) -> None:
    assert rec.gyro is not None
    np.savetxt(path, np.hstack([rec.t[:, None], rec.acc, rec.gyro]), fmt=["%.4f"] + ["%d"] * 6, delimiter=",",
               header="t,ax,ay,az,gx,gy,gz", comments="")  # fmt: skip


@pytest.fixture(scope="module")
def wide():
    """A synthetic recording of 60 poses (seed 3), with its true interval directions."""
    ds = load_dataset(DataOptions(data_seed=3), require_static=True)
    rec, truth = make_synthetic(seed=3, n_poses=60, t_init=50.0)
    st = detect_static(rec.t, rec.acc, k=6.0, t_init=50.0)
    full = Dataset(rec, truth, G, st, None, ds.options)
    return full, _directions(full)


# -- poses -------------------------------------------------------------------------------------------
def test_a_missing_direction_is_named_with_the_pose_that_would_fill_it(wide):
    full, u = wide
    axis = int(np.argmin(np.abs(u[0])))  # the sensor axis the still period is least aligned with
    keep = [k for k in range(1, len(u)) if abs(u[k, axis]) < 0.35]  # no pose with gravity near that axis
    assert len(keep) >= 12
    sub = _subset(full, keep)
    assert sub.static is not None
    xf, _ = calibrate_accelerometer(full.static.samples(full.recording.acc), G)
    prob = ImuAccel.from_dataset(sub, model="tri9", cost="moments")
    # least squares from the full recording's answer, without a box: the data box of a recording that never
    # points an axis along gravity does not hold that axis's scale (its span is not 2 g)
    x9 = _lsq(sub, xf)
    cov = coverage(interval_means(sub.static.samples(sub.recording.acc), sub.static.lengths), x9, G)
    assert cov.poorly_covered and abs(cov.weakest_direction[axis]) > 0.9, cov.summary()
    assert abs(cov.next_pose[axis]) > 0.7, cov.summary()  # add a pose along the missing axis
    assert "xyz"[axis] in cov.summary()
    # the fit explains its own poses, but the verdict does not say "at the noise floor"
    v = prob.verdict(x9)
    assert v.ratio is not None and v.ratio < 1.05 and v.verdict == UNDETERMINED, v.headline()
    assert "add a pose reading +g along" in v.next_step and v.note and "poorly covered" in v.note
    # the full recording covers it: at the floor, and its own coverage is not poor
    assert ImuAccel.from_dataset(full, model="tri9", cost="moments").verdict(xf).verdict == AT_FLOOR
    # computed, not guessed: adding the full recording's interval nearest the pose named cuts the sd it names
    name, predicted = min(cov.next_pose_sd_ratio.items(), key=lambda kv: kv[1])
    nearest = int(np.argmax(u[1:] @ np.asarray(cov.next_pose))) + 1
    more = _subset(full, sorted({*keep, nearest}))
    p_more = ImuAccel.from_dataset(more, model="tri9", cost="moments")
    x_more = _lsq(more, xf)
    before = prob.uncertainty(x9, errors="white").sd_by_name()[name]
    after = p_more.uncertainty(x_more, errors="white").sd_by_name()
    assert after[name] / before < 0.5 * (1 + predicted), (name, predicted, after[name] / before)


@pytest.mark.slow
def test_fewer_poses_than_parameters_is_refused_and_few_poses_warned(tmp_path, wide):
    full, _ = wide
    assert full.static is not None
    few = keep_poses(full.recording, full.static, [3, 9, 15, 21, 27, 33, 39], 50.0)  # 8 intervals with the still one
    _write_csv(few, tmp_path / "few.csv")
    args = ("problem=imu_accel_tri9", "optimizer=lm", "problem.gravity=9.81744", "problem.min_intervals=3")
    p = run_cli_in_process(*args, "problem.data=few.csv", "hydra.run.dir=few", cwd=tmp_path)  # the job's refusal
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "distinct static poses for the 9 parameters" in lines[0], p.stderr
    assert not (tmp_path / "few").exists() or not any((tmp_path / "few").iterdir())
    some = keep_poses(full.recording, full.static, list(range(2, 2 + MIN_POSES - 3)), 50.0)
    _write_csv(some, tmp_path / "some.csv")
    q = run_cli(*args, "problem.data=some.csv", "hydra.run.dir=some", cwd=tmp_path)
    assert q.returncode == 0, q.stderr
    warning = [line for line in q.stdout.splitlines() if line.startswith("warning")]
    assert warning and f"fewer than the {MIN_POSES} recommended" in warning[0], q.stdout[:2000]
    cal = yaml.safe_load((tmp_path / "some" / "calibration.yaml").read_text())["accelerometer"]
    assert any(f"fewer than the {MIN_POSES} recommended" in n for n in cal["notes"])


# -- gravity -------------------------------------------------------------------------------------------
def test_the_gravity_sd_enters_the_scale_sd_as_s_sd_g_over_g():
    exact = get_problem("imu_accel_tri9", gravity=G)
    given = get_problem("imu_accel_tri9", gravity=G, gravity_sd=0.01)
    assert (exact.dataset.gravity_sd, given.dataset.gravity_sd) == (0.0, 0.01)
    x9, _ = calibrate_accelerometer(exact._Y_static, G)
    a, b = exact.uncertainty(x9), given.uncertainty(x9)
    for i, name in enumerate(a.names):
        extra = (a.values[i] * 0.01 / G) ** 2 if name.startswith("s_") else 0.0
        assert b.sd[i] ** 2 == pytest.approx(a.sd[i] ** 2 + extra, rel=1e-9), name
    assert b.sd_by_name()["s_x"] > 3 * a.sd_by_name()["s_x"]  # 0.1 % of g dominates the recording's own sd
    assert "gravity's sd 0.01" in b.method
    wgs = get_problem("imu_accel_tri9", latitude=45.0, height=100.0)
    assert wgs.dataset.gravity_sd == WGS84_SD and "WGS84" in wgs.dataset.gravity_source
    sd, how = gravity_uncertainty(DataOptions(data="rec.csv"), None)  # a recording, no gravity given
    assert sd == STANDARD_GRAVITY_SD > WGS84_SD > 0 and "standard gravity" in how
    with pytest.raises(Exception, match="gravity_sd is the standard deviation of a given gravity"):
        get_problem("imu_accel_tri9", gravity_sd=0.01)


def test_check_gravity_false_says_the_scales_are_only_as_good_as_the_gravity():
    wrong = G * 1.005
    p = get_problem("imu_accel_tri9", gravity=wrong, check_gravity=False)
    x9, _ = calibrate_accelerometer(p._Y_static, wrong)
    v = p.verdict(x9)
    assert v.verdict == AT_FLOOR  # a 0.5 % gravity error is invisible to the residual ...
    assert "only as good as the gravity given" in v.headline()  # ... so the verdict line says so
    checked = get_problem("imu_accel_tri9", gravity=G)
    assert "only as good" not in checked.verdict(calibrate_accelerometer(checked._Y_static, G)[0]).headline()


# -- the Allan model -----------------------------------------------------------------------------------
def test_a_periodic_component_is_named_not_called_a_flicker_floor():
    rate, n = 100.0, 5000
    rng = np.random.default_rng(4)
    t = np.arange(n) / rate
    white = rng.normal(0, 0.008, n)
    assert periodic_components(white, rate) == ()
    bumped = white + 0.005 * np.sin(2 * np.pi * 0.08 * t + 1.0)
    found = periodic_components(bumped, rate)
    assert len(found) == 1 and found[0].frequency_hz == pytest.approx(0.08, abs=0.021)
    assert found[0].amplitude == pytest.approx(0.005, rel=0.3)
    a = axis_noise(bumped, rate)
    assert a.periodic and a.bias_instability_note and "not a flicker floor" in a.bias_instability_note
    assert "0.08 Hz" in a.bias_instability_note
    assert axis_noise(white, rate).periodic == ()


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_allan_plot_palette_ticks_and_a_legend_of_what_is_drawn():
    rate, n = 100.0, 6000
    rng = np.random.default_rng(2)
    acc = np.array([0.1, 0.2, 9.8]) + rng.normal(0, 0.008, (n, 3))
    rec = ImuRecording(t=np.arange(n) / rate, acc=acc, gyro=None, acc_units="m/s^2", gyro_units=None, source="w")
    fig = allan_figure(noise_model(rec, None))
    ax = fig.axes[0]
    labels = _legend(ax)
    assert not any("random walk" in s and s.startswith("K") for s in labels)  # no +1/2 line drawn: no K entry
    assert not any("periodic" in s for s in labels)
    assert any(s.startswith("N ") for s in labels) and any(s.startswith("B ") for s in labels)
    colours = {line.get_color() for line in ax.get_lines() if line.get_color() not in ("0.3",)}
    assert colours <= set(AXIS_COLOURS) and "tab:red" not in colours and "tab:green" not in colours
    fig.canvas.draw()
    ticks = [t.get_text() for t in ax.get_yticklabels() if t.get_text() and t.get_visible()]
    lo, hi = ax.get_ylim()
    assert len([v for v in ax.get_yticks() if lo <= v <= hi]) >= 2 and ticks, ticks  # numbers on the y axis
    # a periodic component drawn is listed, with its mark
    t = np.arange(n) / rate
    acc[:, 2] += 0.006 * np.sin(2 * np.pi * 0.08 * t)
    rec2 = ImuRecording(t=t, acc=acc, gyro=None, acc_units="m/s^2", gyro_units=None, source="p")
    labels2 = _legend(allan_figure(noise_model(rec2, None)).axes[0])
    assert any(s.startswith("periodic component") for s in labels2) and any("periodic 0.08" in s for s in labels2)


def test_the_gyroscope_refuses_a_recording_with_fewer_poses_than_its_reference_needs(tmp_path, wide):
    full, _ = wide
    assert full.static is not None
    _write_csv(keep_poses(full.recording, full.static, [3, 9, 15, 21, 27, 33, 39], 50.0), tmp_path / "few.csv")
    with pytest.raises(MetaoptError, match="distinct static poses for the 9 parameters of the accelerometer"):
        get_problem("imu_gyro_gravity", data=str(tmp_path / "few.csv"), gravity=G, min_intervals=3)
    with pytest.raises(MetaoptError, match="transitions between static intervals for the 12 parameters"):
        check_gyro_poses(10, 6, 12, "rec")
    check_gyro_poses(10, 7, 12, "rec")  # 6 transitions, 12 numbers: enough
