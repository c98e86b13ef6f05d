"""imu_ferraris on imucal's own example session: the loader, missing sections, imucal both ways, the norm refusal.

The session is imucal's ``example_ferraris_session.csv`` (MIT, shipped in
problems/imu/ferraris/data/); imucal itself (a test dependency) is the reference.
"""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from imucal import CalibrationInfo, FerrarisCalibration, ferraris_regions_from_section_list

from conftest import REPO, run_cli
from metaopt import minimize
from metaopt.errors import MetaoptError
from problems.imu.ferraris import ImuFerraris, find_sections, load_session
from problems.imu.ferraris.interchange import read_calibration
from problems.imu.ferraris.model import parameters_of
from problems.imu.ferraris.session import EXAMPLE_RATE, EXAMPLE_SECTIONS, EXAMPLE_SESSION, FACES, SECTIONS, TURNS
from problems.imu.output.calibration import load_calibration

ACC, GYR = ["acc_x", "acc_y", "acc_z"], ["gyr_x", "gyr_y", "gyr_z"]


@pytest.fixture(scope="module")
def frame():
    return pd.read_csv(EXAMPLE_SESSION, header=0, index_col=0)


@pytest.fixture(scope="module")
def imucal_info(frame):
    """imucal's own closed-form calibration of the session, as its example computes it."""
    regions = ferraris_regions_from_section_list(frame, pd.read_json(EXAMPLE_SECTIONS).T)
    return FerrarisCalibration().compute(
        regions, sampling_rate_hz=EXAMPLE_RATE, from_acc_unit="m/s^2", from_gyr_unit="deg/s"
    )


@pytest.fixture(scope="module")
def lm_run(tmp_path_factory):
    """``python -m metaopt problem=imu_ferraris optimizer=lm`` on imucal's recording, run once."""
    out = tmp_path_factory.mktemp("ferraris_lm")
    p = run_cli("problem=imu_ferraris", "optimizer=lm", f"hydra.run.dir={out}", cwd=REPO)
    assert p.returncode == 0, p.stderr
    return out, p


def test_loader_reads_imucal_csv_and_section_list(frame):
    s = load_session(EXAMPLE_SESSION, EXAMPLE_SECTIONS)
    listed = json.loads(EXAMPLE_SECTIONS.read_text())
    assert s.sections == {k: (v["start"], v["end"]) for k, v in listed.items()}
    assert s.n_samples == len(frame) == 10376 and s.rate == 102.4
    np.testing.assert_allclose(s.acc, frame[ACC].to_numpy())
    np.testing.assert_allclose(s.gyr, np.radians(frame[GYR].to_numpy()))  # deg/s in, rad/s inside
    assert s.recording().gyro_units == "rad/s"


def test_sections_found_without_a_list_match_imucal_annotation():
    found = load_session(EXAMPLE_SESSION)  # no list: static detector for the faces, integrated rate for the turns
    listed = load_session(EXAMPLE_SESSION, EXAMPLE_SECTIONS).sections
    assert set(found.sections) == set(SECTIONS) and found.found_by.startswith("found in the data")
    for name in TURNS:  # each turn found contains the annotated one
        (a, b), (c, d) = found.sections[name], listed[name]
        assert a <= c and d <= b, name
    s = found
    for face in FACES:  # every face found reads the face's gravity direction
        mean = s.part(face, s.acc).mean(axis=0)
        axis, sign = "xyz".index(face[0]), 1 if face.endswith("p") else -1
        assert sign * mean[axis] > 9.0, face
    # the fit on the found sections agrees with the fit on imucal's annotation
    xs = [_lm(ImuFerraris(sections=sec)) for sec in ("auto", None)]
    p = ImuFerraris()
    z = (xs[0] - xs[1]) / p.uncertainty(xs[1]).sd
    assert np.all(np.abs(z[:12]) < 3), z[:12]


def _lm(p):
    return minimize(p, "lm", budget=2000, seed=0).x


def test_missing_section_in_the_list_is_one_line(tmp_path):
    listed = json.loads(EXAMPLE_SECTIONS.read_text())
    del listed["z_rot"]
    path = tmp_path / "list.json"
    path.write_text(json.dumps(listed))
    with pytest.raises(MetaoptError, match=r"the Ferraris turn z_rot is missing") as err:
        load_session(EXAMPLE_SESSION, path)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(("cut", "name"), [("y_a", "face y_a"), ("y_rot", "turn y_rot")])
def test_missing_face_or_turn_in_the_data_is_one_line(cut, name):
    s = load_session(EXAMPLE_SESSION, EXAMPLE_SECTIONS)
    start, end = s.sections[cut]
    keep = np.r_[0 : start - 150, end + 150 : s.n_samples]  # the section and its edges taken out of the recording
    with pytest.raises(MetaoptError, match=f"the Ferraris {name} .*was not found") as err:
        find_sections(s.acc[keep], s.gyr[keep], s.rate, source="cut")
    assert "\n" not in str(err.value) and "section list" in str(err.value)


def test_bad_session_inputs_are_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("n,acc_x,acc_y\n0,1,2\n")
    with pytest.raises(MetaoptError, match="columns acc_z, gyr_x, gyr_y, gyr_z missing"):
        load_session(bad)
    with pytest.raises(MetaoptError, match=r"reads -3\d\d deg .* pass problem.turn_angle_deg=-360"):
        ImuFerraris(turn_angle_deg=360.0)


def test_norm_method_is_refused_in_one_line_saying_what_the_recording_allows():
    with pytest.raises(MetaoptError) as err:  # the command line prints it as one error line, exit code 2
        ImuFerraris(method="norm")
    msg = str(err.value)
    assert "6 distinct static poses for the 9 parameters" in msg and "problem.method=ferraris" in msg
    assert "\n" not in msg


def test_lm_agrees_with_imucal_closed_form(imucal_info):
    """Every parameter within 1.5 sd of imucal's (gyroscope within 0.5), and no larger static norm error."""
    p = ImuFerraris()
    x = _lm(p)
    d = np.pi / 180  # imucal's gyro is in deg/s
    info = imucal_info
    ref = np.concatenate(
        [parameters_of(info.K_a @ info.R_a, info.b_a), parameters_of(info.K_g @ info.R_g, d * info.b_g, d * info.K_ga)]
    )
    z = (x - ref) / p.uncertainty(x).sd
    named = dict(zip(p.param_names or (), z.round(2), strict=True))
    assert np.all(np.abs(z[:12]) < 1.5) and np.all(np.abs(z[12:]) < 0.5), named
    ours, theirs = p.solution_report(x), p.solution_report(ref)
    assert ours.static_norm_rms_m_s2 <= theirs.static_norm_rms_m_s2
    assert ours.turn_error_rms_deg == pytest.approx(theirs.turn_error_rms_deg, rel=0.02)
    assert p.verdicts(x)[0].verdict == "at the noise floor"


def test_cli_calibration_is_read_back_by_imucal_with_the_same_numbers(lm_run, frame):
    out, proc = lm_run
    assert "verdict" in proc.stdout and (out / "calibration.yaml").is_file() and (out / "allan.png").is_file()
    cal = load_calibration(out / "calibration.yaml")
    assert cal.accelerometer.model == cal.gyroscope.model == "ferraris"
    assert "sd" in cal.gyroscope.parameters["k_x"] and cal.accelerometer.noise is not None
    info = CalibrationInfo.from_json_file(out / "imucal_calibration.json")  # imucal loads it
    acc, gyr = info.calibrate(frame[ACC].to_numpy(), frame[GYR].to_numpy(), "m/s^2", "deg/s")
    ours_acc = cal.accelerometer.apply(frame[ACC].to_numpy())
    ours_gyr = cal.gyroscope.apply(np.radians(frame[GYR].to_numpy()), ours_acc)
    np.testing.assert_allclose(acc, ours_acc, atol=1e-12)
    np.testing.assert_allclose(np.radians(gyr), ours_gyr, atol=1e-12)


def test_imucal_json_is_read_into_apply(imucal_info, frame, tmp_path):
    path = tmp_path / "imucal.json"
    imucal_info.to_json_file(path)
    cal = read_calibration(path)  # the reader of python -m problems.imu.apply
    acc, gyr = imucal_info.calibrate(frame[ACC].to_numpy(), frame[GYR].to_numpy(), "m/s^2", "deg/s")
    ours_acc = cal.accelerometer.apply(frame[ACC].to_numpy())
    np.testing.assert_allclose(ours_acc, acc, atol=1e-12)
    np.testing.assert_allclose(cal.gyroscope.apply(np.radians(frame[GYR].to_numpy()), ours_acc), np.radians(gyr))
    # the command line: a recording in the project's CSV layout (t, acc m/s^2, gyro rad/s)
    rec = tmp_path / "rec.csv"
    t = np.arange(len(frame)) / EXAMPLE_RATE
    rows = np.column_stack([t, frame[ACC].to_numpy(), np.radians(frame[GYR].to_numpy())])
    header = "t [s],ax [m/s^2],ay [m/s^2],az [m/s^2],gx [rad/s],gy [rad/s],gz [rad/s]"
    np.savetxt(rec, rows, delimiter=",", header=header, comments="", fmt="%.17g")
    outcsv = tmp_path / "calibrated.csv"
    p = subprocess.run(
        [sys.executable, "-m", "problems.imu.apply", str(path), str(rec), "--out", str(outcsv), "--t-init", "3"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    written = np.loadtxt(outcsv, delimiter=",", skiprows=1)
    np.testing.assert_allclose(written[:, 1:4], acc, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(written[:, 4:7], np.radians(gyr), rtol=1e-8, atol=1e-10)


def test_bad_imucal_json_is_one_line(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"cal_type": "Ferraris", "K_a": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}))
    with pytest.raises(MetaoptError, match="imucal calibration without R_a, b_a, K_g"):
        read_calibration(path)


def test_accelerometer_alone_is_the_first_twelve_of_the_joint_fit():
    alone, joint = ImuFerraris(sensor="accelerometer"), ImuFerraris()
    assert alone.dim == 12 and alone.param_names == joint.param_names[:12]
    x12, x33 = _lm(alone), _lm(joint)
    np.testing.assert_allclose(x12, x33[:12], rtol=0, atol=1e-3 * alone.uncertainty(x12).sd.max())
    acc, gyr = alone.verdicts(x12)
    assert gyr is None and acc.verdict == "at the noise floor"
