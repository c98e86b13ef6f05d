"""The IMU calibration file, the calibration.yaml artifact and the apply command (run as a user runs it, or by
the function it runs where what apply writes or refuses is the subject)."""

import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from metaopt import RunRecord, get_problem, minimize
from metaopt.errors import MetaoptError
from problems.imu.data.recording import load_recording
from problems.imu.data.synthetic import make_synthetic
from problems.imu.output.artifacts import save_calibration_artifacts
from problems.imu.output.calibration import (
    Calibration,
    SensorCalibration,
    apply_calibration,
    load_calibration,
    nominal_accelerometer,
    save_calibration,
)

REPO = Path(__file__).resolve().parents[1]


def run_apply(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-m", "problems.imu.apply", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def apply_in_process(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """What :func:`run_apply` returns, from ``problems.imu.apply.main`` in this process (the function the
    command runs): for the tests whose subject is what apply writes or refuses, not the process."""
    from problems.imu.apply import main

    out, err, code, here = io.StringIO(), io.StringIO(), 0, os.getcwd()
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            main(list(args))
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["apply", *args], code, out.getvalue(), err.getvalue())


def write_recording(path: Path, seed: int, *, gyro: bool = True) -> None:
    """A synthetic recording (raw counts) as a CSV file with a t,ax,...,gz header."""
    rec, _ = make_synthetic(seed=seed, t_init=50.0)
    assert rec.gyro is not None
    cols = [rec.t[:, None], rec.acc] + ([rec.gyro] if gyro else [])
    names = "t,ax,ay,az" + (",gx,gy,gz" if gyro else "")
    np.savetxt(
        path, np.hstack(cols), fmt=["%.4f"] + ["%d"] * (6 if gyro else 3), delimiter=",", header=names, comments=""
    )


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """calibration.yaml files of a tri9 accelerometer fit, a paper12 fit and a gravity gyro fit, on synthetic seed 0."""
    root = tmp_path_factory.mktemp("fits")
    out = {}
    for label, name, kw, opt in (
        ("tri9", "imu_accel", {"model": "tri9", "cost": "moments"}, "lm"),
        ("paper12", "imu_accel", {}, "pso"),
        ("gyro_paper", "imu_gyro", {}, "pso"),
        ("gravity", "imu_gyro", {"method": "gravity"}, "lm"),
    ):
        problem = get_problem(name, **kw)
        res = minimize(problem, opt, budget=300, seed=1)
        job = root / label
        job.mkdir()
        # the Python API: the run's record carries the optimiser, seed and budget to the hook
        paths = problem.save_artifacts(RunRecord.from_run(problem, res), job)
        assert [p.name for p in paths] == ["calibration.yaml", "allan.png"]
        out[label] = (paths[0], problem, res)
    return out


# -- the file ----------------------------------------------------------------------------------
def test_round_trip_keeps_K_and_b_exactly(fitted, tmp_path):
    for path, _, _ in fitted.values():
        cal = load_calibration(path)
        again = load_calibration(save_calibration(cal, tmp_path / "again.yaml"))
        for a, b in zip(cal.sensors, again.sensors, strict=True):
            assert np.array_equal(a.K, b.K) and np.array_equal(a.b, b.b)
            assert a.to_dict() == b.to_dict()


def test_json_is_accepted_on_load(fitted, tmp_path):
    cal = load_calibration(fitted["gravity"][0])
    (tmp_path / "cal.json").write_text(json.dumps(cal.to_dict()))
    back = load_calibration(tmp_path / "cal.json")
    assert back.gyroscope and cal.gyroscope and back.accelerometer and cal.accelerometer
    assert np.array_equal(back.gyroscope.K, cal.gyroscope.K)
    assert np.array_equal(back.accelerometer.b, cal.accelerometer.b)


def test_file_records_units_data_residuals_and_fit(fitted):
    path, problem, res = fitted["tri9"]
    doc = yaml.safe_load(path.read_text())
    acc = doc["accelerometer"]
    assert acc["model"] == "tri9" and acc["input_units"] == "counts" and acc["output_units"] == "m/s^2"
    assert acc["parameters"]["b_x"]["unit"] == "counts"
    assert acc["parameters"]["s_y"]["unit"] == "(m/s^2)/count"
    assert acc["parameters"]["alpha_zx"]["unit"] == "1"
    assert acc["data"]["synthetic_seed"] == 0 and acc["data"]["gravity_m_s2"] == problem.gravity
    r = acc["residuals"]
    assert r["after"] == pytest.approx(problem.static_norm_rms(res.x))
    assert r["before"] > 5 * r["after"]  # no fit (mid-range bias, isotropic scale) is far worse than the fit
    assert "mid-range" in r["before_method"]
    fit = acc["fit"]
    assert fit["metaopt_version"] and fit["date"] and fit["evaluations"] == res.n_evals < 300  # lm converged
    assert fit["optimizer"] == "lm" and fit["seed"] == 1 and fit["best_f"] == pytest.approx(res.f)
    K = np.array(acc["K"])
    assert np.allclose(K[[1, 2, 2], [0, 0, 1]], 0.0)  # tri9 gauge: upper triangular


def test_paper12_has_the_identifiability_note_and_invariants(fitted):
    doc = yaml.safe_load(fitted["paper12"][0].read_text())["accelerometer"]
    assert any("NOT identifiable" in n for n in doc["notes"])
    K = np.array(doc["K"])
    assert np.allclose(np.array(doc["invariants"]["KtK"]), K.T @ K)


def test_gyro_files_carry_warnings_and_the_accelerometer_frame(fitted):
    paper = yaml.safe_load(fitted["gyro_paper"][0].read_text())
    assert "accelerometer" not in paper and any("degenerate" in n for n in paper["gyroscope"]["notes"])
    grav = load_calibration(fitted["gravity"][0])
    assert grav.accelerometer is not None and grav.gyroscope is not None and grav.gyroscope.model == "gravity"
    r = grav.gyroscope.residuals
    assert r["after_rms_deg"] < 0.5 < r["before_rms_deg"] and r["transitions"] == 30


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["accelerometer"].pop("K"), "missing key(s) K"),
        (lambda d: d["accelerometer"].update(K=[[1, 0], [0, 1]]), "shape (3, 3)"),
        (lambda d: d["accelerometer"].update(b=[1.0, "x", 2.0]), "b must be numbers"),
        (lambda d: d["accelerometer"].update(model="cubic"), "model 'cubic'"),
        (lambda d: d["accelerometer"].update(sensor="gyroscope"), "holds a gyroscope calibration"),
        (lambda d: d.pop("accelerometer"), "no accelerometer or gyroscope section"),
    ],
)
def test_load_validates_and_names_the_file(fitted, tmp_path, edit, message):
    doc = yaml.safe_load(fitted["tri9"][0].read_text())
    edit(doc)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(MetaoptError, match=r"bad\.yaml") as info:
        load_calibration(bad)
    assert message in str(info.value)


def test_apply_kernel_and_nominal_before():
    rng = np.random.default_rng(0)
    K, b, Y = rng.normal(size=(3, 3)), rng.normal(size=3), rng.normal(size=(5, 3))
    assert np.allclose(apply_calibration(K, b, Y), [K @ (y - b) for y in Y])
    Ys = np.array([[0.0, 10.0, 20.0], [4.0, 14.0, 24.0]])
    K0, b0 = nominal_accelerometer(Ys, 2.0)
    assert np.allclose(b0, [2.0, 12.0, 22.0]) and np.allclose(K0, np.eye(3))  # span 4 = 2 G
    sc = SensorCalibration("gyroscope", "gravity", K, b, "counts")
    with pytest.raises(MetaoptError, match="accelerometer or a gyroscope"):
        Calibration()
    assert Calibration(gyroscope=sc).sensors == (sc,)


# -- the apply command ----------------------------------------------------------------------
def test_apply_recovers_gravity_norm_on_an_independent_recording(fitted, tmp_path):
    rec_path = tmp_path / "rec.csv"
    write_recording(rec_path, seed=5)  # same synthetic IMU, other poses and noise than the fit's seed 0
    out = tmp_path / "out" / "calibrated.csv"
    p = run_apply(str(fitted["gravity"][0]), str(rec_path), "--out", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("||a|| - g"))
    before, after = float(line.split("before ")[1].split()[0]), float(line.split("after ")[1].split()[0])
    assert after < 0.012 < 0.1 < before  # noise floor of the synthetic sensor is 0.008 m/s^2
    assert "gravity-direction residual" in p.stdout
    assert out.read_text().splitlines()[0] == "t [s],ax [m/s^2],ay [m/s^2],az [m/s^2],gx [rad/s],gy [rad/s],gz [rad/s]"
    back = load_recording(out)  # the header's units make the file load back as SI
    assert back.acc_units == "m/s^2" and back.gyro_units == "rad/s" and back.n_samples == len(load_recording(rec_path))
    _, truth = make_synthetic(seed=5, t_init=50.0)
    st = truth.static_bounds
    assert st is not None
    norms = np.linalg.norm(back.acc[st[0, 0] : st[0, 1]], axis=1)
    assert abs(np.mean(norms) - truth.gravity) < 0.01


def test_apply_with_an_accelerometer_only_calibration(fitted, tmp_path):
    rec_path = tmp_path / "rec.csv"
    write_recording(rec_path, seed=6, gyro=False)
    out = tmp_path / "acc.csv"
    p = apply_in_process(str(fitted["tri9"][0]), str(rec_path), "--out", str(out), "--gravity", "9.81744", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert out.read_text().splitlines()[0] == "t [s],ax [m/s^2],ay [m/s^2],az [m/s^2]"


@pytest.mark.parametrize("case", ["missing_K", "no_calibration", "no_recording", "units", "no_gyro", "bad_gravity"])
def test_apply_bad_input_is_one_line_exit_2_nothing_written(fitted, tmp_path, case):
    cal = fitted["gravity"][0]
    rec = tmp_path / "rec.csv"
    write_recording(rec, seed=7, gyro=case != "no_gyro")
    extra: list[str] = []
    if case == "missing_K":
        doc = yaml.safe_load(cal.read_text())
        del doc["gyroscope"]["K"]
        cal = tmp_path / "broken.yaml"
        cal.write_text(yaml.safe_dump(doc))
    elif case == "no_calibration":
        cal = tmp_path / "absent.yaml"
    elif case == "no_recording":
        rec = tmp_path / "absent.csv"
    elif case == "units":
        doc = yaml.safe_load(cal.read_text())
        doc["accelerometer"]["input_units"] = "m/s^2"
        cal = tmp_path / "si.yaml"
        cal.write_text(yaml.safe_dump(doc))
    elif case == "bad_gravity":
        extra = ["--gravity", "-3"]
    out = tmp_path / "calibrated.csv"
    run = run_apply if case == "no_calibration" else apply_in_process  # one as the user's process ends
    p = run(str(cal), str(rec), "--out", str(out), *extra, cwd=tmp_path)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in p.stderr
    assert not out.exists() and not list(tmp_path.glob(".calibrated.csv*"))
    expected = {
        "missing_K": "broken.yaml: gyroscope: missing key(s) K",
        "no_calibration": "absent.yaml: calibration file not found",
        "no_recording": "absent.csv",
        "units": "calibration expects m/s^2",
        "no_gyro": "no gyroscope samples",
        "bad_gravity": "--gravity",
    }[case]
    assert expected in lines[0]


def test_apply_on_the_shared_xsens_recording(xsens, tmp_path):
    acc, gyro = xsens / "xsens_acc.mat", xsens / "xsens_gyro.mat"
    problem = get_problem("imu_accel", data=str(acc), model="tri9", cost="moments", gravity=9.81744)
    res = minimize(problem, "lm", budget=300, seed=0)
    cal, _ = save_calibration_artifacts(problem, RunRecord.from_run(problem, res), tmp_path)
    out = tmp_path / "xsens_calibrated.csv"
    p = apply_in_process(str(cal), str(acc), "--gyro", str(gyro), "--out", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("||a|| - g"))
    after = float(line.split("after ")[1].split()[0])
    assert after < 0.009  # IMU-TK reaches 0.0082 m/s^2 on this recording (docs/IMU.md section 5)
    assert "not in the calibration" in p.stdout  # the gyro columns are left out: the file has no gyro section
    assert out.read_text().splitlines()[0] == "t [s],ax [m/s^2],ay [m/s^2],az [m/s^2]"
