"""Input that would give a wrong calibration is refused before a fit: gravity, swapped files, units, singular K."""

import re
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, run_cli, run_cli_in_process
from metaopt.errors import MetaoptError
from problems.imu.constants import STANDARD_GRAVITY
from problems.imu.data.dataset import DataOptions, load_dataset
from problems.imu.data.plausibility import EARTH_GRAVITY_RANGE, normal_gravity
from problems.imu.data.synthetic import make_synthetic
from problems.imu.output.calibration import SensorCalibration


def write_txt(path: Path, t, acc, gyro=None, fmt: str = "%.6f", header: bool = True) -> Path:
    """A txt recording; without ``header``, IMU-TK's layout (t x y z, the sensor known only from its place)."""
    cols = [t[:, None], acc] + ([gyro] if gyro is not None else [])
    names = "t ax ay az" + (" gx gy gz" if gyro is not None else "")
    np.savetxt(path, np.hstack(cols), fmt=fmt, header=names if header else "", comments="")
    return path


# -- gravity ------------------------------------------------------------------------------------
@pytest.mark.parametrize(("lat", "h", "expected"), [(0.0, 0.0, 9.7803253359), (90.0, 0.0, 9.8321849378)])
def test_normal_gravity_is_wgs84_at_the_equator_and_pole(lat, h, expected):
    assert normal_gravity(lat, h) == pytest.approx(expected, abs=1e-9)


def test_normal_gravity_falls_with_height_by_the_free_air_gradient():
    assert normal_gravity(45.0, 0.0) == pytest.approx(9.806199, abs=2e-6)
    assert (normal_gravity(45.0, 0.0) - normal_gravity(45.0, 1000.0)) == pytest.approx(3.086e-3, rel=2e-3)


@pytest.mark.parametrize("g", [98.1, 1.0, 9.5, 10.0])
def test_a_gravity_not_found_on_earth_is_refused(g):
    with pytest.raises(MetaoptError, match="not a value found on Earth"):
        load_dataset(DataOptions(gravity=g), require_static=True)


def test_check_gravity_false_lets_a_deliberate_value_through():
    assert load_dataset(DataOptions(gravity=9.5, check_gravity=False), require_static=True).gravity == 9.5


def test_latitude_gives_local_gravity_and_excludes_gravity():
    ds = load_dataset(DataOptions(latitude=52.0, height=100.0), require_static=True)
    assert ds.gravity == pytest.approx(normal_gravity(52.0, 100.0))
    assert EARTH_GRAVITY_RANGE[0] < ds.gravity < EARTH_GRAVITY_RANGE[1]
    with pytest.raises(MetaoptError, match="not both"):
        load_dataset(DataOptions(gravity=9.81, latitude=52.0), require_static=True)


# -- the wrong file in the wrong place ---------------------------------------------------------------
@pytest.fixture(scope="module")
def synthetic_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    rec, truth = make_synthetic(seed=0, t_init=50.0)
    assert rec.gyro is not None
    acc = write_txt(d / "acc.txt", rec.t, rec.acc, fmt="%.4f", header=False)
    gyro = write_txt(d / "gyro.txt", rec.t, rec.gyro, fmt="%.4f", header=False)
    return {"dir": d, "acc": acc, "gyro": gyro, "rec": rec, "truth": truth}


def test_a_gyro_file_given_as_the_accelerometer_is_refused(synthetic_files):
    f = synthetic_files
    with pytest.raises(MetaoptError, match="looks like a gyroscope recording") as exc:
        load_dataset(DataOptions(data=str(f["gyro"]), gyro_data=str(f["acc"]), gravity=9.81744), require_static=True)
    assert str(f["gyro"]) in str(exc.value)


def test_swapped_xsens_files_are_refused(xsens):
    with pytest.raises(MetaoptError, match="looks like a gyroscope recording"):
        load_dataset(
            DataOptions(data=str(xsens / "xsens_gyro.mat"), gyro_data=str(xsens / "xsens_acc.mat"), gravity=9.81744),
            require_static=True,
        )


def test_an_accelerometer_file_given_as_the_gyroscope_is_refused(synthetic_files):
    f = synthetic_files
    rec = f["rec"]
    both = write_txt(f["dir"] / "acc_twice.txt", rec.t, rec.acc, rec.acc, fmt="%.4f")
    with pytest.raises(MetaoptError, match="looks like an accelerometer recording"):
        load_dataset(DataOptions(data=str(both), gravity=9.81744), require_static=True)


def test_a_file_that_mixes_units_is_refused(synthetic_files, tmp_path):
    f = synthetic_files
    rec, truth = f["rec"], f["truth"]
    acc = rec.acc.copy()
    half = rec.t > rec.t[0] + 0.5 * (rec.t[-1] - rec.t[0])
    acc[half] = (acc[half] - truth.acc_bias) @ truth.acc_K().T  # the second half in m/s^2
    mixed = write_txt(tmp_path / "mixed.txt", rec.t, acc)
    with pytest.raises(MetaoptError) as exc:
        load_dataset(DataOptions(data=str(mixed), gravity=9.81744), require_static=True)
    assert str(mixed) in str(exc.value)


# -- units from the options ------------------------------------------------------------------------
@pytest.mark.parametrize(("unit", "factor"), [("g", STANDARD_GRAVITY), ("mg", STANDARD_GRAVITY / 1000.0)])
def test_acc_units_g_and_mg_are_units_of_standard_gravity(synthetic_files, tmp_path, unit, factor):
    f = synthetic_files
    rec, truth = f["rec"], f["truth"]
    si = (rec.acc - truth.acc_bias) @ truth.acc_K().T
    deg = np.degrees((rec.gyro - truth.gyro_bias) @ truth.gyro_K().T)
    path = write_txt(tmp_path / f"si_{unit}.txt", rec.t, si / factor, deg, fmt="%.10g")
    # the local gravity of the fit (9.81744) is not the unit g: the data convert with 9.80665
    ds = load_dataset(
        DataOptions(data=str(path), acc_units=unit, gyro_units="deg/s", gravity=9.81744), require_static=True
    )
    assert ds.recording.acc_units == "m/s^2" and ds.recording.gyro_units == "rad/s"
    np.testing.assert_allclose(ds.recording.acc, si, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(ds.recording.gyro, np.radians(deg), rtol=1e-8, atol=1e-12)


def test_columns_and_units_reach_the_loader_from_the_problem(synthetic_files, tmp_path):
    from metaopt import get_problem

    f = synthetic_files
    rec = f["rec"]
    path = tmp_path / "named.csv"
    cols = np.hstack([rec.acc, rec.t[:, None]])
    np.savetxt(path, cols, fmt="%.4f", delimiter=",", header="A,B,C,time", comments="")
    p = get_problem(
        "imu_accel",
        data=str(path),
        columns={"t": "time", "ax": "A", "ay": "B", "az": "C"},
        acc_units="counts",
        gravity=9.81744,
        model="tri9",
        cost="moments",
    )
    assert p.dataset.recording.n_samples == rec.n_samples and p.dataset.options.columns == {
        "t": "time",
        "ax": "A",
        "ay": "B",
        "az": "C",
    }


def test_every_option_a_message_recommends_exists():
    """Each ``pass NAME=`` / ``NAME=<...>`` an IMU error message suggests is an option a user can set."""
    import dataclasses
    import inspect

    from problems.imu.ferraris.problem import ImuFerraris
    from problems.imu.fit.accel import ImuAccel
    from problems.imu.fit.gyro import ImuGyro

    options = {f.name for f in dataclasses.fields(DataOptions)}
    for problem in (ImuAccel, ImuGyro, ImuFerraris):
        options |= set(inspect.signature(problem).parameters)
    recommended: set[str] = set()
    for path in sorted((REPO / "problems" / "imu").rglob("*.py")):
        text = path.read_text()
        recommended |= set(re.findall(r"pass (\w+)=", text))
        recommended |= set(re.findall(r"\b(\w+)=<", text))
        recommended |= set(re.findall(r"or (\w+)=false", text))
    recommended -= {"gyro_path"}  # the Python loader's argument, named with its function
    assert recommended, "no recommendations found: the pattern is wrong"
    assert recommended <= options, f"messages recommend options that do not exist: {sorted(recommended - options)}"


# -- the calibration itself ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "K", [np.zeros((3, 3)), np.diag([1.0, 1.0, 0.0]), np.array([[1, 2, 3], [2, 4, 6], [0, 0, 1.0]])]
)
def test_a_singular_K_is_refused(K):
    with pytest.raises(MetaoptError, match="K is singular"):
        SensorCalibration(sensor="accelerometer", model="tri9", K=K, b=np.zeros(3), input_units="counts")


# -- the command line -------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["problem.gravity=98.1"], "not a value found on Earth"),
        (["problem.gravity=abc"], "gravity"),
    ],
)
def test_bad_imu_input_on_the_command_line_is_one_line_and_writes_nothing(tmp_path, args, expected):
    run = run_cli if args == ["problem.gravity=98.1"] else run_cli_in_process  # one as the user's process ends
    p = run("problem=imu_accel", "optimizer=pso", "budget=100", *args, "hydra.run.dir=run", cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and expected in lines[0], p.stderr
    assert not (tmp_path / "run" / "result.json").exists()


@pytest.mark.slow
def test_polish_lm_after_the_paper_cost_polishes_its_squared_form(tmp_path):
    p = run_cli(
        "problem=imu_accel", "optimizer=pso", "budget=2000", "polish=lm", "polish_budget=300", "hydra.run.dir=run",
        cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "polish=lm on the squared cost of the same samples" in p.stdout
    import json

    rec = json.loads((tmp_path / "run" / "result.json").read_text())
    assert rec["solution"]["static_norm_rms_m_s2"] < 0.012  # the noise floor of the synthetic sensor
    # the books hold the polish's evaluations and the re-evaluation of its point on the paper's cost
    assert 2000 < rec["n_evals"] <= 2000 + 300 + 1
    history = np.loadtxt(tmp_path / "run" / "history.csv", delimiter=",", skiprows=1)
    assert history[-1, 0] == rec["n_evals"]


# -- apply -----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def acc_calibration(tmp_path_factory):
    from metaopt import RunRecord, get_problem, minimize

    d = tmp_path_factory.mktemp("cal")
    p = get_problem("imu_accel", model="tri9", cost="moments")
    res = minimize(p, "lm", budget=300, seed=0)
    cal, _ = p.save_artifacts(RunRecord.from_run(p, res), d)
    return cal


def test_apply_refuses_a_gyroscope_recording_for_an_accelerometer_calibration(
    acc_calibration, synthetic_files, tmp_path
):
    from problems.imu.apply import run

    out = tmp_path / "out.csv"
    with pytest.raises(MetaoptError, match="looks like a gyroscope recording"):
        run([str(acc_calibration), str(synthetic_files["gyro"]), "--out", str(out)])
    assert not out.exists()


def test_apply_refuses_a_calibration_that_makes_the_residual_worse_unless_forced(
    acc_calibration, synthetic_files, tmp_path
):
    import yaml

    from problems.imu.apply import run

    doc = yaml.safe_load(acc_calibration.read_text())
    doc["accelerometer"]["K"] = (1.3 * np.asarray(doc["accelerometer"]["K"])).tolist()  # a wrong calibration
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out.csv"
    with pytest.raises(MetaoptError, match="worse than the raw one"):
        run([str(bad), str(synthetic_files["acc"]), "--out", str(out)])
    assert not out.exists()
    report = run([str(bad), str(synthetic_files["acc"]), "--out", str(out), "--force"])
    assert out.exists() and "written" in report


def test_slow_gyro_data_in_deg_s_are_not_taken_for_rad_s(tmp_path):
    rec, truth = make_synthetic(seed=0, t_init=50.0, motion_duration=(7.0, 10.0))  # slow, gentle motions
    si = (rec.acc - truth.acc_bias) @ truth.acc_K().T
    deg = np.degrees((rec.gyro - truth.gyro_bias) @ truth.gyro_K().T)
    assert np.abs(deg).max() < 35.0  # slow enough to pass as rad/s by magnitude alone
    path = write_txt(tmp_path / "deg.txt", rec.t, si, deg, fmt="%.10g")
    from metaopt import get_problem

    with pytest.raises(MetaoptError, match="look like deg/s"):
        get_problem("imu_gyro_gravity", data=str(path), acc_units="m/s^2", gyro_units="rad/s", gravity=9.81744)
    p = get_problem("imu_gyro_gravity", data=str(path), acc_units="m/s^2", gyro_units="deg/s", gravity=9.81744)
    assert abs(p.nominal_scale - 1.0) < 0.05
