"""Issue 9, "nothing lost, nothing half-said": a catalogue of bad inputs.

Each case of :data:`CATALOGUE` gives the arguments, the exit code, a fragment of the one-line
message, and is checked to write nothing and to remove nothing of the user's. Most run in this
process (the command line's checks before Hydra starts, the job's checks before it writes,
``metaopt.report``'s entry point); a few need a real ``python -m metaopt`` (a run directory that
Hydra creates). ``conftest.py`` prints ``bad-input catalogue: N cases, all handled`` at the end.

Issue 18 (a hostile catalogue) added the user's data (a run directory or ``--out`` holding what the run
did not write), fits the data cannot support (a reflected K, no finite value, a wrong rate or time
unit) and faults (a plugin's ``sys.exit``/``os._exit``/segfault, sweeps whose every job failed with the
report off). A failed run (exit 1) may leave its record, in ``Case.leaves``, and nothing else. The
catalogue grows by kinds too: every setting and plugin parameter against hostile values
(``test_hostile_values.py``), and faults at random points of a run and a sweep (``test_faults.py``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from conftest import run_cli, run_cli_in_process
from metaopt.errors import MetaoptError


@dataclass(frozen=True)
class Case:
    id: str
    kind: str  # cli: metaopt.cli before Hydra; job: the job before it writes; api: minimize; report; run: subprocess
    args: tuple[str, ...]
    fragment: str
    code: int = 2
    leaves: str | None = None  # the run or sweep directory a failed run writes its record into (exit 1)
    setup: str | None = None  # "earlier-run": an earlier sphere run in work/earlier


# -- recordings the cases read (written into the test's directory) ----------------------------
def _synthetic_rows() -> np.ndarray:
    from problems.imu.data.synthetic import make_synthetic

    rec, _ = make_synthetic(seed=0, t_init=50.0)
    return np.column_stack([rec.t, rec.acc])


def _write_csv(path: Path, rows: np.ndarray, *, header: str = "t,ax,ay,az", bom: bool = False) -> Path:
    body = "\n".join(",".join(f"{v:.10g}" for v in r) for r in rows)
    path.write_text(header + "\n" + body + ("\n" if body else ""), encoding="utf-8-sig" if bom else "utf-8")
    return path


def _make_files(d: Path) -> None:
    rows = _synthetic_rows()
    _write_csv(d / "good.csv", rows)
    _write_csv(d / "bom.csv", rows, bom=True)
    _write_csv(d / "header.csv", rows[:0])
    short = rows.copy()
    short[:, 0] = short[:, 0] * 1.0
    out = rows.copy()
    out[6000, 2] = 1e300
    _write_csv(d / "outlier.csv", out)
    inf = rows.copy()
    inf[700, 3] = np.inf
    _write_csv(d / "inf.csv", inf)
    _write_csv(d / "nostatic.csv", rows[: 60 * 100])  # the still period and a few poses only
    ms = rows.copy()
    ms[:, 0] *= 1000.0  # milliseconds in a column named t
    _write_csv(d / "ms.csv", ms)
    import pandas as pd

    pd.DataFrame(columns=["t", "ax", "ay", "az"]).to_excel(d / "header.xlsx", index=False)
    (d / "header_xsens.txt").write_text("// Update Rate: 100.0Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\n")


IMU = ("problem=imu_accel", "budget=50")
SPHERE = ("problem=sphere", "budget=30", "progress=false")
FAULT = ("problem=fault", "budget=30", "progress=false")  # tests/fault_plugin, on PYTHONPATH for these cases
QUIET_SWEEP = ("seed=0,1", "~hydra/callbacks", "hydra/launcher=basic", "hydra.sweep.dir=sw")
FAULT_PLUGIN = Path(__file__).parent / "fault_plugin"
CATALOGUE = [
    # values of the wrong type, caught before Hydra starts (types from the constructors' signatures)
    Case("gravity-text", "cli", (*IMU, "problem.gravity=abc"), "parameter gravity must be a number or null, got 'abc'"),
    Case("lower-text", "cli", ("problem.lower=abc",), "parameter lower must be a number, a list of numbers or null"),
    Case("target-text", "cli", ("target=abc",), "target must be a number or null, got 'abc'"),
    Case("time-limit-text", "cli", ("time_limit=abc",), "time_limit must be a number or null"),
    Case("stagnation-text", "cli", ("stagnation=abc",), "stagnation must be an integer or null"),
    Case("stagnation-float", "cli", ("stagnation=2.5",), "stagnation must be an integer or null, got 2.5"),
    Case("job-timeout-text", "cli", ("job_timeout=abc",), "job_timeout must be a number, 'auto' or null"),
    Case("w-max-text", "cli", ("optimizer=pso", "optimizer.w_max=abc"), "'pso' parameter w_max must be a number"),
    Case("dim-float", "cli", ("problem.dim=2.5",), "parameter dim must be an integer, got 2.5"),
    Case("progress-text", "cli", ("progress=maybe",), "progress must be true or false"),
    Case("swept-seed-text", "cli", ("-m", "seed=0,abc"), "seed must be a non-negative integer, got 'abc'"),
    Case("columns-list", "cli", (*IMU, "problem.columns=[0,0,0]"), "parameter columns must be a mapping or null"),
    Case("topology-choice", "cli", ("optimizer=hod", "optimizer.topology=ring"), "one of 'full', 'lattice'"),
    # accepted without a word before
    Case("unknown-added-key", "cli", ("+bogus=1",), "unknown setting 'bogus'"),
    Case("job-timeout-zero", "cli", ("job_timeout=0",), "job_timeout must be a positive number of seconds"),
    Case("job-timeout-negative", "cli", ("job_timeout=-5",), "job_timeout must be a positive number of seconds"),
    Case("n-jobs-zero", "cli", ("-m", "hydra.launcher.n_jobs=0"), "hydra.launcher.n_jobs must be a non-zero integer"),
    Case("experiment-bogus", "cli", ("+experiment=bogus",), "unknown experiment 'bogus'"),
    Case("experiment-bogus-m", "cli", ("-m", "+experiment=bogus"), "unknown experiment 'bogus'"),
    # the job's own checks, before it writes anything
    Case("header-only-csv", "job", ("data=header.csv",), "header.csv: no data rows"),
    Case("header-only-xlsx", "job", ("data=header.xlsx",), "header.xlsx: no data rows"),
    Case("header-only-xsens", "job", ("data=header_xsens.txt", "format=xsens"), "header_xsens.txt: no data rows"),
    Case(
        "same-column-3-axes",
        "job",
        ("data=good.csv", "columns=ax:ax,ay:ax,az:ax"),
        "maps ax, ay, az to the same column",
    ),
    Case("outlier-1e300", "job", ("data=outlier.csv",), "outlier.csv: 1 outlier sample(s), the first at data row 6001"),
    Case("inf-is-not-nan", "job", ("data=inf.csv",), "inf.csv: 1 row(s) contain infinite values (inf)"),
    Case("static-names-file", "job", ("data=nostatic.csv",), "nostatic.csv: static-interval detection found"),
    Case("columns-without-file", "job", ("columns=ax:1",), "is for a recording file, but data='synthetic'"),
    Case("seed-negative", "job", ("seed=-1",), "seed must be a non-negative integer, got -1"),
    # found by hand after the catalogue was written: a plausible-looking number that cannot be right
    Case("gravity-off-earth", "run", (*IMU, "problem.gravity=98.1"), "is not a value found on Earth"),
    Case("latitude-off-earth", "run", (*IMU, "problem.latitude=200"), "must be in degrees between -90 and 90"),
    Case("t-init-negative", "run", (*IMU, "problem.t_init=-3"), "must be the length in seconds (> 0)"),
    # python -m problems.imu.apply: a header-only recording was a traceback
    Case("apply-header-only-csv", "apply", ("header.csv",), "header.csv: no data rows"),
    Case("apply-header-only-xsens", "apply", ("header_xsens.txt",), "header_xsens.txt: no data rows"),
    # python -m metaopt.report with a well-formed result.json of the wrong types
    Case("report-n-evals", "report", ("n_evals=abc",), "field 'n_evals' must be an integer, got 'abc'"),
    Case("report-seed", "report", ("seed=x",), "field 'seed' must be an integer or null, got 'x'"),
    Case("report-wall-time", "report", ("wall_time=x",), "field 'wall_time' must be a number or null"),
    Case("report-budget", "report", ("budget=b",), "field 'budget' must be an integer or null"),
    # metaopt.minimize from Python (already refused on main; kept in the catalogue)
    Case("complex-objective", "api", ("complex",), "returned complex objective values"),
    Case("x0-nan", "api", ("x0-nan",), "x0 must be finite"),
    Case("native-out-of-box", "api", ("out-of-box",), "asked 1 coordinate"),
    # real runs: Hydra made the run directory; after the error only what this run created is gone
    Case("run-dir-is-cwd", "run", ("seed=-1", "hydra.run.dir=."), "already holds files this run did not write"),
    Case("run-default-dir", "run", (*IMU, "problem.data=header.csv"), "header.csv: no data rows"),
    Case("run-named-dir", "run", (*IMU, "problem.data=header.csv", "hydra.run.dir=new/run"), "no data rows"),
    # an experiment's plugin parameters reaching a problem that has none of them: refused before any job
    # runs (every job of the sweep failed, one by one)
    Case(
        "optuna-no-trials",
        "cli",
        ("experiment=tune_hod", "hydra.sweeper.n_trials=0"),
        "hydra.sweeper.n_trials must be a positive integer (the trials the sweeper runs), got 0",
    ),
    Case("optuna-trials-text", "cli", ("experiment=tune_hod", "hydra.sweeper.n_trials=x"), "got 'x'"),
    # issue 18: a study without end; the limit is hydra.sweeper.timeout (and n_trials), checked before any trial
    Case(
        "optuna-timeout-negative",
        "cli",
        ("experiment=tune_hod", "hydra.sweeper.timeout=-5"),
        "hydra.sweeper.timeout must be a positive number of seconds or null, got -5",
    ),
    Case(
        "experiment-params-wrong-problem",
        "cli",
        ("problem=sphere", "+experiment=paper_tables"),
        "problem 'sphere' has no parameter 'data'",
    ),
    # issue 18, a hostile catalogue. The user's data first: nothing of theirs is written over
    Case("apply-out-is-the-recording", "apply", ("good.csv", "--out", "good.csv"), "is one of the input files"),
    Case("apply-out-is-a-foreign-file", "apply", ("good.csv", "--out", "mine/a.log"), "not a calibrated CSV"),
    Case("run-dir-holds-user-files", "run", (*SPHERE, "hydra.run.dir=mine"), "already holds files this run did not"),
    Case(
        "run-dir-holds-another-run",
        "run",
        (*SPHERE, "hydra.run.dir=earlier"),
        "holds the result of another run",
        setup="earlier-run",
    ),
    Case(
        "sweep-dir-holds-user-files",
        "run",
        ("-m", *SPHERE, "seed=0,1", "hydra.sweep.dir=mine"),
        "already holds files no sweep of metaopt wrote",
    ),
    Case("run-dir-file-in-the-way", "run", (*SPHERE, "hydra.run.dir=good.csv/run"), "is a file in the way", code=5),
    # fits the data cannot support
    Case("apply-reflected-k", "apply", ("good.csv", "--calibration=reflected"), "det K = -"),
    Case(
        "nan-objective-is-a-failed-run",
        "run",
        (*FAULT, "problem.mode=nans", "hydra.run.dir=out"),
        "the objective returned no finite value",
        code=1,
        leaves="out",
    ),
    Case("rate-negative", "run", (*IMU, "problem.data=good.csv", "problem.rate=-5"), "positive sampling rate in Hz"),
    Case(
        "rate-contradicts-timestamps",
        "run",
        (*IMU, "problem.data=good.csv", "problem.rate=50"),
        "rate=50 Hz contradicts the file's timestamps",
    ),
    Case("timestamps-in-milliseconds", "job", ("data=ms.csv",), "they look like milliseconds or microseconds"),
    # faults and exit codes
    Case(
        "plugin-sys-exit-0",
        "run",
        (*FAULT, "problem.mode=exit0", "hydra.run.dir=out"),
        "called sys.exit(0)",
        code=1,
        leaves="out",
    ),
    Case(
        "plugin-os-exit-0",
        "run",
        (*FAULT, "problem.mode=os_exit0", "hydra.run.dir=out"),
        "ended with exit code 0 without writing its result",
        code=1,
        leaves="out",
    ),
    Case(
        "plugin-segfault-single-run",
        "run",
        (*FAULT, "problem.mode=segfault", "hydra.run.dir=out"),
        "killed by SIGSEGV",
        code=1,
        leaves="out",
    ),
    Case(
        "sweep-all-failed-report-off",
        "run",
        ("-m", *FAULT, "problem.mode=raise", *QUIET_SWEEP),
        "2 of 2 jobs failed",
        code=1,
        leaves="sw",
    ),
    Case(
        "sweep-all-timed-out-report-off",
        "run",
        ("-m", *FAULT, "problem.mode=sleep", "problem.seconds=60", "job_timeout=1", *QUIET_SWEEP),
        "2 of 2 jobs failed",
        code=1,
        leaves="sw",
    ),
    Case(
        "sweep-all-crashed-report-off",
        "run",
        ("-m", *FAULT, "problem.mode=segfault", *QUIET_SWEEP),
        "2 of 2 jobs failed",
        code=1,
        leaves="sw",
    ),
    Case("report-newer-failed-duplicate", "report-dup", (), "kept ", code=0),
    Case("range-step-zero", "cli", ("-m", "seed=range(0,10,0)"), "give a range with a non-zero step"),
    Case(
        "max-batch-size-zero",
        "cli",
        ("-m", "seed=0,1", "hydra.sweeper.max_batch_size=0"),
        "hydra.sweeper.max_batch_size must be a positive integer",
    ),
    Case(
        "acc-units-unquoted",
        "run",
        ("problem=imu_accel", "problem.acc_units=m/s^2", "budget=50"),
        "acc_units='m/s^2' is for a recording file",
    ),
]


# "run" cases whose subject is the job's refusal inside Hydra's run, not the process: run by metaopt.cli.main in
# this process (conftest.run_cli_in_process). A plugin's exit or crash, a sweep, and one run refusal of each exit
# code stay in a real ``python -m metaopt``.
IN_THIS_PROCESS = {
    "gravity-off-earth",
    "latitude-off-earth",
    "t-init-negative",
    "run-default-dir",
    "run-named-dir",
    "run-dir-holds-user-files",
    "run-dir-holds-another-run",
    "rate-negative",
    "rate-contradicts-timestamps",
    "acc-units-unquoted",
}
assert IN_THIS_PROCESS <= {c.id for c in CATALOGUE}, IN_THIS_PROCESS - {c.id for c in CATALOGUE}


def _job_config(args: tuple[str, ...], d: Path) -> dict:
    problem: dict = {"name": "imu_accel"}
    top: dict = {"seed": 0}
    for a in args:
        key, _, value = a.partition("=")
        if key == "seed":
            top["seed"] = int(value)
        elif key == "columns":
            problem["columns"] = dict(kv.split(":") for kv in value.split(","))
            problem["columns"] = {k: (int(v) if v.isdigit() else v) for k, v in problem["columns"].items()}
        elif key == "data":
            problem["data"] = str(d / value)
        else:
            problem[key] = value
    return {"problem": problem, "optimizer": {"name": "random_search"}, "budget": 50, "progress": False, **top}


def _snapshot(d: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None) for p in sorted(d.rglob("*"))}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    _make_files(d)
    return d


@pytest.mark.parametrize("case", CATALOGUE, ids=[c.id for c in CATALOGUE])
def test_catalogue(case, files, tmp_path, monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    for f in files.iterdir():
        (work / f.name).symlink_to(f)
    user = work / "mine"  # something of the user's that must survive
    user.mkdir()
    (user / "a.log").write_text("x")
    (user / "s.log").mkdir()
    (user / "s.log" / "data.csv").write_text("keep")
    before = _snapshot(work)
    if case.kind == "cli":
        from metaopt.cli.check import check_arguments

        monkeypatch.chdir(work)
        with pytest.raises(MetaoptError) as err:
            check_arguments([*case.args, f"hydra.run.dir={work / 'out'}", f"hydra.sweep.dir={work / 'out'}"])
        message, code = str(err.value), 2  # main() prints it as one line "error: ..." and exits 2
    elif case.kind == "job":
        from metaopt.config_types import check_job_config
        from metaopt.job import run_job

        config = _job_config(case.args, work)
        with pytest.raises(MetaoptError) as err:
            check_job_config(config)
            run_job(config, work / "out")
        message, code = str(err.value), 2
    elif case.kind == "api":
        from test_run_validation import Counting, Leaky

        from metaopt import minimize

        what = case.args[0]
        prob = Counting(out=(lambda f: f + 1e-3j) if what == "complex" else None)
        opt = Leaky() if what == "out-of-box" else "random_search"
        x0 = [0.0, np.nan, 0.0] if what == "x0-nan" else None
        with pytest.raises(MetaoptError) as err:
            minimize(prob, opt, budget=50, seed=0, space="native", x0=x0)
        message, code = str(err.value), 2
    elif case.kind == "apply":
        from problems.imu.apply import main as apply_main

        monkeypatch.chdir(work)
        cal = _calibration(files)
        extra = [a for a in case.args[1:] if not a.startswith("--calibration=")]
        if "--calibration=reflected" in case.args:
            cal = _reflected(cal, tmp_path)
        with pytest.raises(SystemExit) as exit_:
            apply_main([str(cal), case.args[0], *(extra or ["--out", "calibrated.csv"])])
        code = int(exit_.value.code or 0)
        message = capsys.readouterr().err
        assert message.startswith("error: ") and len(message.strip().splitlines()) == 1, message
    elif case.kind == "report-dup":  # the same job twice in a report: the older good run over the newer failed one
        from metaopt.analysis.load import load_results
        from metaopt.job import run_job
        from metaopt.record import RunRecord

        config = {"problem": {"name": "sphere", "dim": 2}, "optimizer": {"name": "random_search"}, "seed": 0}
        run_job({**config, "budget": 20, "progress": False}, work / "sweep" / "good")
        RunRecord(status="failed", config={**config, "budget": 20}, message="x").save(work / "sweep" / "failed")
        os.utime(work / "sweep" / "good" / "result.json", (1e9, 1e9))  # the good one is older
        before = _snapshot(work)
        loaded = load_results(work / "sweep")
        assert list(loaded.runs["status"]) == ["ok"], loaded.runs
        message, code = " ".join(loaded.notes), 0
    elif case.kind == "report":
        from metaopt import report

        run = work / "sweep" / "job"
        _write_record(run, case.args)
        before = _snapshot(work)
        code = report.main([str(work / "sweep")])
        message = capsys.readouterr().err
        assert message.startswith("error: ") and len(message.strip().splitlines()) == 1, message
    else:
        cwd = user if "hydra.run.dir=." in case.args else work
        if case.setup == "earlier-run":
            from metaopt.job import run_job

            run_job({"problem": {"name": "sphere", "dim": 2}, "optimizer": {"name": "random_search"}, "seed": 0,
                     "budget": 20, "progress": False}, work / "earlier")  # fmt: skip
            before = _snapshot(work)
        if cwd == user:
            before = _snapshot(work)
        if case.id in IN_THIS_PROCESS:
            p = run_cli_in_process(*case.args, cwd=cwd)
        else:
            env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(FAULT_PLUGIN), os.environ.get("PYTHONPATH", "")])}
            p = run_cli(*case.args, cwd=cwd, env=env)
        code, message = p.returncode, p.stderr
        assert "Traceback" not in message, message
        if "-m" in case.args and case.leaves:  # a sweep: a line per failed job, then the sweep's own
            message = message.strip().splitlines()[-1]
        assert len(message.strip().splitlines()) == 1, message
    assert code == case.code
    assert case.fragment in message, message
    assert "\n" not in message.strip()
    after = _snapshot(work)
    if case.leaves:  # a failed run: its record (with the message) and nothing else of it, nothing of the user's
        left = {k for k in after if k == case.leaves or k.startswith(case.leaves + os.sep)}
        assert f"{case.leaves}{os.sep}result.json" in left or any(k.endswith("result.json") for k in left), left
        after = {k: v for k, v in after.items() if k not in left}
    assert after == before  # nothing written, nothing of the user's removed


def _calibration(d: Path) -> Path:
    """A calibration file (a tri9 fit of the synthetic recording), made once per module."""
    out = d.parent / (d.name + "-cal")
    if not (out / "calibration.yaml").is_file():
        from metaopt.job import run_job

        config = {"problem": {"name": "imu_accel_tri9"}, "optimizer": {"name": "lm"}, "seed": 0, "budget": 300}
        run_job({**config, "progress": False}, out)
    return out / "calibration.yaml"


def _reflected(cal: Path, d: Path) -> Path:
    """The calibration file with its accelerometer K negated (det K < 0: a reflection, same residual)."""
    import yaml

    data = yaml.safe_load(cal.read_text())
    data["accelerometer"]["K"] = [[-v for v in row] for row in data["accelerometer"]["K"]]
    out = d / "reflected.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def _write_record(run: Path, args: tuple[str, ...]) -> None:
    from metaopt.minimize import minimize
    from metaopt.record import RunRecord
    from metaopt.registry import get_problem

    problem = get_problem("sphere", dim=2)
    result = minimize(problem, "random_search", budget=20, seed=0)
    RunRecord.from_run(problem, result).save(run)
    data = json.loads((run / "result.json").read_text())
    for a in args:
        key, _, value = a.partition("=")
        data[key] = value
    (run / "result.json").write_text(json.dumps(data))


def test_a_bom_csv_loads_like_a_plain_one(files):
    from problems.imu.data.recording import load_recording

    a, b = load_recording(files / "good.csv"), load_recording(files / "bom.csv")
    assert np.array_equal(a.acc, b.acc) and np.array_equal(a.t, b.t)
    txt = files / "bom.txt"
    txt.write_text((files / "good.csv").read_text().split("\n", 1)[1].replace(",", " "), encoding="utf-8-sig")
    assert np.array_equal(load_recording(txt).acc, a.acc)


# -- the rest of issue 9: messages, sweep layout, resume, leftovers ---------------------------
def test_numpy_scalars_are_shown_as_plain_numbers():
    from metaopt.config_types import check_value, shown

    assert shown(np.int64(2)) == "2" and shown(np.float64(0.5)) == "0.5"
    with pytest.raises(MetaoptError, match=r"must be a string, got True$"):
        check_value("x", np.bool_(True).item(), str)


def test_sweep_subdirectories_stay_inside_the_sweep_directory():
    from metaopt.configs import safe_dirname

    name = safe_dirname("problem.data=../../data/acc.txt,seed=0")
    assert "/" not in name and ".." not in name and not name.startswith(".")
    assert name != safe_dirname("problem.data=__/__/data_acc.txt,seed=0")  # a hash tells them apart
    assert safe_dirname("optimizer=pso,seed=0") == "optimizer=pso,seed=0"  # names without paths are kept
    assert len(safe_dirname("x=" + "a" * 400).encode()) <= 200
    assert safe_dirname("x=/abs/acc.txt").startswith("x=_abs_acc.txt-")


def test_write_atomic_syncs_the_file_and_its_directory(tmp_path, monkeypatch):
    from metaopt import result

    synced = []
    real = os.fsync
    monkeypatch.setattr(result.os, "fsync", lambda fd: (synced.append(fd), real(fd)))
    result.write_atomic(tmp_path / "a.txt", "x")
    result.write_atomic(tmp_path / "b.bin", b"\x00\x01")
    assert len(synced) == 4 and (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.bin"]


def test_figures_are_written_atomically(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from metaopt.analysis import plots

    fig, ax = plt.subplots()
    ax.plot([0, 1])
    written = []
    real = plots.save_figure_atomic
    monkeypatch.setattr(plots, "save_figure_atomic", lambda f, p, **kw: written.append(p) or real(f, p, **kw))
    paths = plots.save(fig, tmp_path / "fig", formats=["png", "svg"])
    plt.close(fig)
    assert written == paths and all(p.stat().st_size > 0 for p in paths)
    assert not list(tmp_path.glob(".*.tmp"))
    # a kill during a write leaves a temporary file: the next job there removes it
    from metaopt.job import clean_stale_temporaries

    (tmp_path / ".result.json.x1y2.tmp").write_text("{")
    assert [p.name for p in clean_stale_temporaries(tmp_path)] == [".result.json.x1y2.tmp"]


def test_path_valued_sweep_stays_inside_and_a_changed_input_file_reruns(files, tmp_path):
    """problem.data=../data/acc.csv: the job lies inside the sweep directory; after the file is
    edited the re-run says so and runs the job again; stale temporaries are removed."""
    data = tmp_path / "data"
    data.mkdir()
    acc = data / "acc.csv"
    acc.write_bytes((files / "good.csv").read_bytes())
    cwd = tmp_path / "work"
    cwd.mkdir()
    args = ("-m", "problem=imu_accel", "problem.data=../data/acc.csv", "budget=30", "~hydra/callbacks",
            "hydra.sweep.dir=sweep")  # fmt: skip
    p = run_cli(*args, cwd=cwd)
    assert p.returncode == 0, p.stderr
    (job,) = [r.parent for r in (cwd / "sweep").rglob("result.json")]
    assert (cwd / "sweep") in job.parents and job.parent == cwd / "sweep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "work"]  # nothing beside the sweep
    inputs = json.loads((job / "inputs.json").read_text())
    assert list(inputs) == ["problem.data"] and "sha256:" in inputs["problem.data"]
    p = run_cli(*args, cwd=cwd)
    assert "skipped:" in p.stdout, p.stdout
    acc.write_text(acc.read_text() + "\n")  # another file (the same samples)
    (job / ".history.csv.abc123.tmp").write_text("half")
    p = run_cli(*args, cwd=cwd)
    assert p.returncode == 0, p.stderr
    assert "re-running:" in p.stdout and "problem.data (../data/acc.csv)" in p.stdout and "done:" in p.stdout
    assert not list(job.glob(".*.tmp"))
