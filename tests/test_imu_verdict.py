"""Every IMU run says how good it is: the verdict first on the console and in calibration.yaml, sd per parameter."""

import json
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
import yaml

from conftest import run_cli
from metaopt import get_problem, minimize
from metaopt.errors import MetaoptError
from problems.imu.calibrate import calibrate, find_calibration, save_to_folder


@pytest.mark.slow
def test_hod_alone_opens_with_a_verdict_that_says_it_did_not_converge(hod_alone_run):
    run, p = hod_alone_run  # problem=imu_accel optimizer=hod polish=null, run once for the tests that read it
    assert p.returncode == 0, p.stderr
    first = p.stdout.splitlines()[0]
    assert first.startswith("verdict") and ("NOT CONVERGED" in first or "WORSE THAN NO CALIBRATION" in first), first
    assert "Next:" in first
    cal = yaml.safe_load((run / "calibration.yaml").read_text())["accelerometer"]
    assert list(cal)[:3] == ["sensor", "model", "verdict"]  # the verdict before everything else of the section
    assert cal["verdict"]["verdict"] in ("not converged", "worse than no calibration")
    assert cal["verdict"]["ratio"] > 2 and cal["verdict"]["residual"] > cal["verdict"]["predicted_floor"]
    # paper12: only the invariants are identifiable, so they carry the uncertainties
    assert "tri9_equivalent_sd" in cal["invariants"] and all("sd" not in p for p in cal["parameters"].values())


@pytest.mark.slow
def test_strict_exits_3_after_writing_when_the_verdict_is_not_at_the_floor(tmp_path):
    p = run_cli(
        "problem=imu_accel", "optimizer=pso", "budget=500", "polish=null", "strict=true", "hydra.run.dir=run",
        cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 3, p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith("error: the solution failed imu_accel's quality check")
    assert (tmp_path / "run" / "result.json").is_file() and (tmp_path / "run" / "calibration.yaml").is_file()
    ok = run_cli("problem=imu_accel_tri9", "optimizer=lm", "strict=true", "hydra.run.dir=ok", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.splitlines()[0].startswith("verdict    AT THE NOISE FLOOR")
    rec = json.loads((tmp_path / "ok" / "result.json").read_text())
    assert rec["solution"]["verdict"]["verdict"] == "at the noise floor"
    assert rec["n_evals"] < 300  # lm stopped at convergence instead of restarting until the budget


def test_identifiable_parameters_carry_a_standard_deviation(tmp_path):
    fit = calibrate("synthetic", data_seed=2)
    assert fit.verdicts == {"accelerometer": "at the noise floor", "gyroscope": "at the noise floor"}
    for section in fit.sensors:
        fitted = {n: p for n, p in section.parameters.items() if p.get("fitted", True)}
        assert all(p["sd"] > 0 for p in fitted.values()), section.sensor
    acc = fit.calibration.accelerometer
    assert acc is not None and acc.verdict is not None and acc.verdict.ratio < 1.05
    assert acc.noise is not None and "x" in acc.noise  # the stochastic model rides along


def test_get_problem_takes_config_variant_names():
    p = get_problem("imu_accel_tri9")
    assert (p.model, p.cost) == ("tri9", "moments")
    assert get_problem("imu_accel_tri9", cost="squared").cost == "squared"  # keywords override the variant
    with pytest.raises(MetaoptError, match="Did you mean imu_accel"):
        get_problem("imu_acel")


def test_calibrations_are_found_by_sensor_and_date(tmp_path):
    fit = calibrate("synthetic", data_seed=0)
    t0 = datetime(2026, 1, 5, 12, 0, tzinfo=UTC)
    old = save_to_folder(fit.calibration, tmp_path, sensor_id="imu-1", when=t0)
    new = save_to_folder(fit.calibration, tmp_path, sensor_id="imu-1", when=t0 + timedelta(days=30))
    save_to_folder(fit.calibration, tmp_path, sensor_id="imu-2", when=t0 + timedelta(days=60))
    assert old.name == "imu-1_20260105T120000Z.yaml" and new.exists()
    newest = find_calibration(tmp_path, sensor_id="imu-1")
    before = find_calibration(tmp_path, sensor_id="imu-1", before=t0 + timedelta(days=1))
    assert newest.accelerometer is not None and before.accelerometer is not None
    with pytest.raises(MetaoptError, match="no calibration of sensor 'imu-1' made at or before"):
        find_calibration(tmp_path, sensor_id="imu-1", before=t0 - timedelta(days=1))
    with pytest.raises(MetaoptError, match="sensor_id"):
        save_to_folder(fit.calibration, tmp_path, sensor_id="../evil")


def test_the_verdict_judges_a_poor_fit_from_python_too():
    p = get_problem("imu_accel")
    rep = p.solution_report(minimize(p, "hod", budget=3000, seed=1).x)
    assert rep.acceptable() is False and rep.verdict is not None
    assert rep.headline() is not None and rep.headline().split(":")[0] in ("NOT CONVERGED", "WORSE THAN NO CALIBRATION")


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [["optimizer=hod", "polish=lm"], ["optimizer=hod_adaptive"]],
    ids=["hod+polish", "hod_adaptive"],
)
def test_the_readme_commands_that_reach_the_floor_do(tmp_path, args):
    p = run_cli("problem=imu_accel", *args, "hydra.run.dir=run", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    verdicts = [line for line in p.stdout.splitlines() if line.startswith("verdict")]
    assert "AT THE NOISE FLOOR" in verdicts[-1], verdicts  # the final stage (after the polish, when there is one)
    if args == ["optimizer=hod_adaptive"]:  # HOD made to converge: at the floor before any polish
        assert "hod_adaptive alone: AT THE NOISE FLOOR" in verdicts[0], verdicts


def test_a_reflected_calibration_is_never_called_good():
    """A norm cost cannot tell K from -K: the mirrored solution has the same residual, and the verdict
    says it reverses the axes (det K < 0) instead of "at the noise floor"."""
    import metaopt
    from problems.imu.judge.verdict import AT_FLOOR, REFLECTED
    from problems.imu.model.triad import TRI9

    p = metaopt.get_problem("imu_accel_tri9")
    x = metaopt.minimize(p, "lm", budget=3000, seed=0).x
    mirrored = x.copy()
    mirrored[3:6] *= -1  # every scale negated: K -> -K
    K, _ = TRI9.Kb(mirrored[None])
    assert np.linalg.det(K[0]) < 0
    good, bad = p.verdict(x), p.verdict(mirrored)
    assert good.verdict == AT_FLOOR and bad.verdict == REFLECTED
    assert bad.residual == pytest.approx(good.residual, rel=1e-12)
    assert "det K < 0" in bad.headline() and not bad.acceptable
