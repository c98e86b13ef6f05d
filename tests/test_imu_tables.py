"""The paper's Tables 2 and 3: a real Hydra multirun of the paper_tables experiment, its rebuild, the data override."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from metaopt.cli.check import check_arguments
from metaopt.configs import config_dir
from problems.imu.data.synthetic import make_synthetic
from problems.imu.tables import ROWS

REPO = Path(__file__).resolve().parents[1]
CELLS = sorted(p.stem for p in (config_dir() / "experiment" / "paper_cell").glob("*.yaml"))
PAPER_ORDER = ["b_x", "b_y", "b_z", "s_x", "s_y", "s_z", "a_yz", "a_zy", "a_xz", "a_zx", "a_xy", "a_yx"]


def run(module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env["PYTHONPATH"] = str(REPO)
    cmd = [sys.executable, "-m", module, *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


def records(sweep: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(sweep.rglob("result.json"))]


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The whole experiment (10 cells) on the built-in synthetic data, 2 seeds, a small budget."""
    root = tmp_path_factory.mktemp("paper")
    out = root / "sweep"
    p = run("metaopt", "-m", "+experiment=paper_tables", "budget=100", "seed=0,1", f"hydra.sweep.dir={out}", cwd=root)
    assert p.returncode == 0, p.stderr[-3000:]
    return out


def test_the_sweep_runs_every_cell_and_seed(sweep):
    recs = records(sweep)
    assert len(recs) == 2 * len(CELLS) == 20
    assert all(r["status"] == "ok" for r in recs), [r.get("message") for r in recs]
    cells = {(r["config"]["problem"]["name"], r["optimizer"]) for r in recs}
    assert ("imu_accel", "lm") in cells and ("imu_gyro", "hod") in cells
    lm_problems = {json.dumps(r["config"]["problem"], sort_keys=True) for r in recs if r["optimizer"] == "lm"}
    assert all('"model": "tri9"' in p or '"method": "gravity"' in p for p in lm_problems)  # lm only where residuals
    assert (sweep / "report" / "report.md").is_file()  # the generic benchmark report still runs beside


@pytest.mark.parametrize(
    "stem", ["table2_pso", "table3_hod", "identifiable_pso", "identifiable_hod", "identifiable_lm"]
)
def test_tables_have_12_rows_in_the_paper_order_with_truth_and_error(sweep, stem):
    rows = read_csv(sweep / "paper_tables" / f"{stem}.csv")
    assert [r["parameter"] for r in rows] == PAPER_ORDER == list(ROWS)
    for sensor in ("accelerometer", "gyroscope"):
        for r in rows:
            med, truth, err = (float(r[f"{sensor}_{k}"]) for k in ("median", "truth", "error"))
            assert err == pytest.approx(med - truth)
            assert float(r[f"{sensor}_spread"]) >= 0
    md = (sweep / "paper_tables" / f"{stem}.md").read_text().splitlines()
    assert sum(1 for ln in md if ln.startswith("| ") and ln.split("|")[1].strip() in PAPER_ORDER) == 12


def test_cells_are_the_median_over_seeds_of_the_jobs(sweep):
    recs = [
        r
        for r in records(sweep)
        if r["config"]["problem"]["name"] == "imu_accel"
        and r["config"]["problem"]["model"] == "paper12"
        and r["optimizer"] == "pso"
    ]
    X = np.array([r["x"] for r in recs])
    rows = read_csv(sweep / "paper_tables" / "table2_pso.csv")
    assert [float(r["accelerometer_median"]) for r in rows] == pytest.approx(np.median(X, axis=0).tolist())
    assert [float(r["accelerometer_spread"]) for r in rows] == pytest.approx(np.ptp(X, axis=0).tolist())


def test_identifiable_lm_recovers_the_truth_and_the_paper_text_explains(sweep):
    rows = {r["parameter"]: r for r in read_csv(sweep / "paper_tables" / "identifiable_lm.csv")}
    for name in ("b_x", "b_y", "b_z"):
        assert abs(float(rows[name]["accelerometer_error"])) < 1.0  # counts; noise 1.35 counts, 20000 samples
    for name in ("s_x", "s_y", "s_z"):
        assert abs(float(rows[name]["accelerometer_error"])) < 1e-3 * float(rows[name]["accelerometer_truth"])
    for name in ("a_xz", "a_xy", "a_yx"):  # the tri9 gauge
        assert float(rows[name]["accelerometer_median"]) == 0.0
    doc = (sweep / "paper_tables" / "paper_tables.md").read_text()
    assert "Table 2 (PSO)" in doc and "Table 3 (HOD)" in doc
    assert "3 of the 12 directions are exactly flat" in doc and "degenerate" in doc


def test_tables_command_rebuilds_the_same_tables(sweep, tmp_path):
    p = run("problems.imu.tables", str(sweep), "--out", str(tmp_path / "again"), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    for name in ("table2_pso.csv", "table3_hod.csv", "identifiable_lm.csv", "summary.csv"):
        assert (tmp_path / "again" / name).read_text() == (sweep / "paper_tables" / name).read_text()
    bad = run("problems.imu.tables", str(tmp_path / "empty_dir_that_is_absent"), cwd=tmp_path)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr


# -- one override reaches every IMU job -----------------------------------------------------------
@pytest.mark.parametrize("key", ["data", "problem.data"])
def test_data_override_reaches_every_cell_when_composed(key, tmp_path):
    path = str(tmp_path / "rec.csv")
    check_arguments(["-m", "+experiment=paper_tables", f"{key}={path}"])  # the command line accepts both forms
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        for cell in CELLS:
            cfg = compose(
                "config", overrides=["+experiment=paper_tables", f"+experiment/paper_cell={cell}", f"{key}={path}"]
            )
            assert cfg.problem.name in ("imu_accel", "imu_gyro")
            assert cfg.problem.data == path, cell
    GlobalHydra.instance().clear()


def test_a_recording_named_once_reaches_every_job_and_has_no_truth(tmp_path):
    rec, _ = make_synthetic(seed=1, t_init=50.0)
    assert rec.gyro is not None
    path = tmp_path / "recording.csv"
    np.savetxt(
        path,
        np.hstack([rec.t[:, None], rec.acc, rec.gyro]),
        fmt=["%.4f"] + ["%d"] * 6,
        delimiter=",",
        header="t,ax,ay,az,gx,gy,gz",
        comments="",
    )
    out = tmp_path / "sweep"
    cells = "+experiment/paper_cell=paper_accel_pso,paper_gyro_pso,tri9_accel_lm,gravity_gyro_lm"
    p = run(
        "metaopt",
        "-m",
        "+experiment=paper_tables",
        f"data={path}",
        "budget=30",
        "seed=0",
        cells,
        f"hydra.sweep.dir={out}",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    recs = records(out)
    assert len(recs) == 4 and all(r["status"] == "ok" for r in recs), [r.get("message") for r in recs]
    assert {r["config"]["problem"]["data"] for r in recs} == {str(path)}
    assert all(not any(k.startswith("truth") for k in r["solution"]) for r in recs)
    assert all(Path(r).parent.parent.parent == out for r in map(str, out.rglob("result.json")))  # no path in dir names
    header = (out / "paper_tables" / "table2_pso.csv").read_text().splitlines()[0]
    assert header == "parameter,unit,accelerometer_median,accelerometer_spread,gyroscope_median,gyroscope_spread"
