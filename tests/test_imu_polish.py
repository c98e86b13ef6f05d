"""The main command calibrates: ``polish=auto`` (the default) polishes an IMU run by LM after a metaheuristic,
and the record keeps both stages (console, result.json, calibration.yaml); ``polish=null`` is the optimiser alone."""

import json
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from conftest import REPO
from metaopt import get_optimizer, get_problem
from metaopt.cli.generated import register_generated_configs
from metaopt.configs import config_dir
from metaopt.polish import resolve_polish


def test_auto_polishes_imu_problems_after_a_metaheuristic_only():
    accel, hod = get_problem("imu_accel"), get_optimizer("hod")
    assert resolve_polish("auto", accel, hod) == "lm"
    assert resolve_polish("auto", get_problem("imu_gyro_gravity"), get_optimizer("pso")) == "lm"
    for local in ("lm", "lbfgsb", "nelder_mead"):  # already a local solver: nothing to add
        assert resolve_polish("auto", accel, get_optimizer(local)) is None, local
    assert resolve_polish("auto", get_problem("rastrigin"), hod) is None  # a problem that does not ask for it
    assert resolve_polish("auto", get_problem("imu_gyro"), hod) is None  # the paper's gyro cost: no least squares
    assert resolve_polish(None, accel, hod) is None and resolve_polish("lm", get_problem("sphere"), hod) == "lm"


@pytest.mark.slow
def test_the_main_command_reaches_the_floor_and_reports_hod_alone_beside_it(main_command_run, hod_alone_run):
    run, p = main_command_run  # problem=imu_accel optimizer=hod, run once for the tests that read it
    assert p.returncode == 0, p.stderr
    first, second = p.stdout.splitlines()[:2]
    assert first.startswith("verdict    hod alone: WORSE THAN NO CALIBRATION") and "Next:" not in first, first
    assert second.startswith("verdict    after the LM polish: AT THE NOISE FLOOR"), second
    rec = json.loads((run / "result.json").read_text())
    before = rec["before_polish"]
    assert before["optimizer"] == "hod" and before["polish"] == "lm" and before["n_evals"] == 10000
    assert before["verdict"]["verdict"] == "worse than no calibration" and before["verdict"]["ratio"] > 50
    assert rec["solution"]["verdict"]["verdict"] == "at the noise floor"
    assert rec["f"] < before["f"] and rec["x"] != before["x"] and len(before["x"]) == 12
    assert rec["n_evals"] > before["n_evals"]  # the polish's evaluations are in the books
    cal = yaml.safe_load((run / "calibration.yaml").read_text())["accelerometer"]
    assert cal["verdict"]["verdict"] == "at the noise floor"  # written from the polished solution
    alone = cal["verdict"]["optimizer_alone"]
    assert alone["optimizer"] == "hod" and alone["verdict"] == "worse than no calibration"
    assert alone["ratio"] == pytest.approx(before["verdict"]["ratio"]) and alone["evaluations"] == 10000
    assert cal["fit"]["polish"] == "auto" and cal["parameters"]["b_x"]["value"] == pytest.approx(rec["x"][0])

    # polish=null: the paper's HOD alone, the same run as the first stage, bit for bit
    alone, q = hod_alone_run  # ... polish=null
    assert q.returncode == 0, q.stderr
    lines = [line for line in q.stdout.splitlines() if line.startswith("verdict")]
    assert len(lines) == 1 and lines[0].startswith("verdict    WORSE THAN NO CALIBRATION"), lines
    paper = json.loads((alone / "result.json").read_text())
    assert "before_polish" not in paper and paper["optimizer"] == "hod"
    assert paper["f"] == before["f"] and paper["x"] == before["x"] and paper["n_evals"] == before["n_evals"]
    cal = yaml.safe_load((alone / "calibration.yaml").read_text())["accelerometer"]
    assert "optimizer_alone" not in cal["verdict"] and cal["verdict"]["verdict"] == "worse than no calibration"


def _experiments() -> list[str]:
    root = config_dir() / "experiment"
    return sorted(str(p.relative_to(root).with_suffix("")) for p in root.rglob("*.yaml"))


def test_the_default_is_auto_and_every_experiment_that_compares_optimisers_sets_null():
    register_generated_configs()  # the /signature/ defaults the command line registers at start-up
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
            assert compose("config").polish == "auto"
            names = _experiments()
            assert {"paper_comparison", "paper_tables", "standard_suite", "tune_hod"} <= set(names)
            for name in names:
                if name.startswith("paper_cell/"):
                    over = ["+experiment=paper_tables", f"+experiment/paper_cell={name.split('/')[1]}"]
                else:
                    over = [f"+experiment={name}"]
                cfg = compose("config", overrides=over)
                assert cfg.polish is None, name  # they compare optimisers, not optimiser + LM
    finally:
        GlobalHydra.instance().clear()
    for cell in (REPO / "conf" / "experiment" / "paper_cell").glob("*.yaml"):  # a cell alone too
        assert yaml.safe_load(Path(cell).read_text())["polish"] is None, cell.name
