"""Tuning (metaopt/tuning.py): one job scores an optimiser over a problem set, for metaopt's optuna sweeper
(hydra_plugins/metaopt_optuna): a study in sqlite that resumes after a kill, with study-level limits."""

import json
import math
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import yaml

from conftest import run_cli, run_cli_in_process
from metaopt.errors import MetaoptError
from metaopt.record import RunRecord
from metaopt.tuning import (
    TRIAL_FILE,
    Instance,
    instances,
    read_trial,
    require_optuna,
    run_trial,
    score,
    score_definition,
)


def test_the_score_is_the_mean_log10_error_with_its_floor():
    assert score([1.0, 100.0, 0.0], floor=1e-8) == pytest.approx((0.0 + 2.0 + math.log10(1e-8)) / 3)
    assert score([1e-30, 1e-12], floor=1e-8) == pytest.approx(math.log10(1e-8), abs=1e-4)  # solved is solved
    assert score([10.0], floor=1.0) == pytest.approx(math.log10(11.0))
    assert math.isnan(score([1.0, math.nan]))  # a failed run fails the trial
    assert math.isnan(score([1.0, -0.5]))
    with pytest.raises(MetaoptError, match="at least one"):
        score([])


def test_the_problem_set_is_every_problem_instance_and_seed():
    runs = instances(
        {
            "problems": ["sphere", {"name": "rastrigin", "dim": 3}],
            "params": {"dim": 2},
            "instances": [1, 4],
            "seeds": [0, 7],
        }
    )
    assert len(runs) == 8
    assert runs[0] == Instance({"name": "sphere", "dim": 2, "instance": 1}, 0)
    assert {r.problem["dim"] for r in runs if r.problem["name"] == "rastrigin"} == {3}  # the entry's own value wins
    assert sorted({r.seed for r in runs}) == [0, 7]
    assert runs[0].dirname == "sphere_dim=2_instance=1_s0"
    assert instances({"problems": ["sphere"]}, default_seed=5) == [Instance({"name": "sphere"}, 5)]
    variant = instances({"problems": ["imu_accel_tri9"]})[0].problem  # a conf/problem YAML variant
    assert variant["name"] == "imu_accel" and variant["model"] == "tri9"


@pytest.mark.parametrize(
    ("tune", "message"),
    [
        ({"problems": ["sphere", "rastrign"]}, r"unknown problem 'rastrign'\. Did you mean rastrigin\?"),
        ({"problems": []}, r"tune\.problems must be a non-empty list"),
        ({"problems": ["sphere"], "seeds": [-1]}, r"tune\.seeds must be a non-empty list of integers >= 0"),
        ({"problems": ["sphere"], "params": {"dimm": 2}}, r"'sphere' has no parameter 'dimm'\. Did you mean dim\?"),
        ({"problems": ["sphere"], "params": {"dim": "x"}}, r"parameter dim must be an integer, got 'x'"),
        ({"problems": ["imu_accel"], "instances": [1]}, r"'imu_accel' has no parameter 'instance'"),
        ({"problems": ["sphere"], "floor": 0}, r"tune\.floor must be a positive number"),
        ({"problems": ["sphere"], "seed": [1]}, r"tune has no field 'seed'\. Did you mean seeds\?"),
        ({"problems": ["sphere", "sphere"]}, r"in the problem set twice"),
        ({"problems": [{"dim": 2}]}, r"a mapping needs the problem's name"),
    ],
)
def test_a_bad_problem_set_is_refused_with_one_line(tune, message):
    with pytest.raises(MetaoptError, match=message):
        instances(tune)


def test_a_trial_writes_every_run_and_scores_them_from_their_results(tmp_path, capsys):
    tune = {"problems": ["sphere", "rastrigin"], "params": {"dim": 2}, "instances": [1, 2], "seeds": [0], "floor": 1e-6}
    config = {
        "problem": {"name": "sphere"},
        "optimizer": {"name": "hod", "strength": 0.05},
        "seed": 0,
        "budget": 300,
        "tune": tune,
        "job_timeout": None,
        "progress": False,
    }
    value = run_trial(config, tmp_path, raise_user_errors=True)
    records = sorted(tmp_path.glob("*/result.json"))
    assert [p.parent.name for p in records] == [
        "rastrigin_dim=2_instance=1_s0",
        "rastrigin_dim=2_instance=2_s0",
        "sphere_dim=2_instance=1_s0",
        "sphere_dim=2_instance=2_s0",
    ]
    errors = [RunRecord.load(p).result.error for p in records]
    assert value == pytest.approx(sum(math.log10(e + 1e-6) for e in errors) / 4)  # from the runs' own files
    trial = read_trial(tmp_path)
    assert trial["kind"] == "tuning_trial" and trial["status"] == "ok" and trial["score"] == value
    assert trial["optimizer"]["strength"] == 0.05 and len(trial["runs"]) == 4
    run = RunRecord.load(records[0])
    assert run.config["problem"] == {"name": "rastrigin", "dim": 2, "instance": 1} and "tune" not in run.config
    assert run.config["optimizer"]["strength"] == 0.05
    capsys.readouterr()
    assert run_trial(config, tmp_path, raise_user_errors=True) == value  # done runs are read, not run again
    assert "done:" not in capsys.readouterr().out


def test_a_trial_with_a_failed_run_scores_nan_and_says_which(tmp_path):
    config = {
        "problem": {"name": "sphere"},
        "optimizer": {"name": "hod", "popsize": 1},  # refused by hod when it starts
        "seed": 0,
        "budget": 100,
        "tune": {"problems": ["sphere"], "params": {"dim": 2}},
        "job_timeout": None,
        "progress": False,
    }
    assert math.isnan(run_trial(config, tmp_path, raise_user_errors=False))
    trial = json.loads((tmp_path / TRIAL_FILE).read_text())
    assert trial["status"] == "failed" and trial["score"] is None and trial["failed"] == ["sphere_dim=2_s0"]


def _optuna_ok() -> bool:
    try:
        require_optuna()
    except MetaoptError:
        return False
    return True


# CI installs the test extra, which holds optuna >= 4; an environment with an older one (or none) cannot run a study
needs_optuna = pytest.mark.skipif(not _optuna_ok(), reason='needs optuna >= 4: pip install "metaopt[tune]"')

# a tiny tune_hod: 2 problems x 2 instances in 2-D, so a trial is 4 short runs
TINY = (
    "experiment=tune_hod",
    "budget=200",
    "tune.problems=[sphere,rastrigin]",
    "tune.params={dim:2}",
    "tune.instances=[1,2]",
    "job_timeout=null",
    "hydra.sweeper.sampler.n_startup_trials=2",
    "~hydra/callbacks",
)


def _study(sweep):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.load_study(study_name="tune_hod", storage=f"sqlite:///{sweep / 'study.db'}")


def _complete(sweep) -> dict[int, tuple[dict, float]]:
    from optuna.trial import TrialState

    return {t.number: (t.params, t.value) for t in _study(sweep).get_trials(states=(TrialState.COMPLETE,))}


def _in_db(db, state: str) -> int:
    """Trials of ``state`` (with their parameters set) in the study's sqlite file, read without optuna (the
    study is being written)."""
    import sqlite3

    if not db.is_file():
        return 0
    query = "SELECT count(DISTINCT t.trial_id) FROM trials t JOIN trial_params p USING (trial_id) WHERE t.state = ?"
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1) as con:
            return int(con.execute(query, (state,)).fetchone()[0])
    except sqlite3.Error:  # the tables are not there yet
        return 0


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """A real (tiny) study of the tune_hod experiment: 4 trials, 2 per batch in parallel (joblib, 2 workers)."""
    tmp = tmp_path_factory.mktemp("tuned")
    sweep = tmp / "sweep"
    p = run_cli(*TINY, "hydra.sweeper.n_trials=4", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}", cwd=tmp)
    return sweep, p


@needs_optuna
def test_the_optuna_sweeper_tunes_through_the_command_line(tuned):
    """Best parameters written, every run kept, the study in study.db, as optuna itself reads it."""
    sweep, p = tuned
    assert p.returncode == 0, p.stderr
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert set(best["best_params"]) == {"optimizer.strength"}
    assert 1e-4 <= best["best_params"]["optimizer.strength"] <= 100
    trials = [read_trial(t) for t in sorted(sweep.glob(f"*/{TRIAL_FILE}"))]
    assert len(trials) == 4
    assert best["best_value"] == pytest.approx(min(t["score"] for t in trials))
    for t in trials:
        assert t["optimizer"]["name"] == "hod" and t["budget"] == 200 and t["n_runs"] == 4
    runs = sorted(sweep.glob("*/*/result.json"))
    assert len(runs) == 16 and all(RunRecord.load(r).ok for r in runs)
    study = _study(sweep)
    assert len(study.trials) == 4 and study.direction.name == "MINIMIZE"
    assert study.best_trial.number == best["best_trial"] and study.best_value == best["best_value"]
    assert "tuning: trial 4/4" in p.stdout and "tuning: study tune_hod: 4 of 4 trials" in p.stdout
    # two trials per batch, each batch launched at once: the trials' job numbers are 0..3 over two launches
    launched = [line for line in p.stdout.splitlines() if line.startswith("tuning: trial")]
    assert len(launched) == 4


@needs_optuna
def test_the_report_says_what_optuna_optimised_and_ranks_its_best_trial_first(tuned):
    from metaopt.analysis.build import build_report

    sweep, p = tuned
    assert p.returncode == 0, p.stderr
    report = build_report(sweep, sweep / "report", formats=["svg"], tidy=False)
    text = report.markdown.read_text()
    section = text.split("## Tuning study `tune_hod`", 1)[1].split("\n## ", 1)[0]
    assert score_definition(1e-8) in section  # what optuna minimised, in the words of tuning.score_definition
    study = _study(sweep)
    rows = [r for r in section.splitlines() if r.startswith("| ") and not r.startswith("| rank")]
    first = [c.strip() for c in rows[0].strip("|").split("|")]
    assert first[:2] == ["1", str(study.best_trial.number)]
    assert len(rows) == 4
    table = pd.read_csv(sweep / "report" / "tuning_trials.csv")
    assert table["trial"].iloc[0] == study.best_trial.number
    assert table["score"].iloc[0] == pytest.approx(study.best_value)
    assert list(table["score"]) == sorted(table["score"])  # no tie here: best first is lowest first


def _popen(args, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "metaopt", *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _wait_for_a_complete_and_a_running_trial(proc, db, timeout=120.0):
    deadline = time.monotonic() + timeout
    while _in_db(db, "COMPLETE") < 1 or _in_db(db, "RUNNING") < 1:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no trial completed"
        time.sleep(0.05)


# trials slow enough (about a second each) that the study is cut between its first and its last
SLOW = (*TINY, "budget=3000", "hydra/launcher=basic", "hydra.sweeper.n_trials=4", "hydra.sweeper.n_jobs=1")


@needs_optuna
@pytest.mark.slow
def test_a_study_killed_with_kill_9_resumes_with_the_same_command(tmp_path):
    args = (*SLOW, f"hydra.sweep.dir={tmp_path / 'sweep'}")
    sweep, db = tmp_path / "sweep", tmp_path / "sweep" / "study.db"
    proc = _popen(args, tmp_path)
    _wait_for_a_complete_and_a_running_trial(proc, db)
    proc.kill()  # kill -9: the trial running stays "running" in the study
    proc.communicate()
    before = _complete(sweep)
    assert 1 <= len(before) < 4
    stamps = {d: (sweep / d / TRIAL_FILE).stat().st_mtime_ns for d in _trial_dirs(sweep)}
    p = run_cli(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    resumed = f"resuming study tune_hod ({db}): {len(before)} of 4 trials done; 1 cut trial(s) asked again first"
    assert resumed in p.stdout
    after = _complete(sweep)
    assert len(after) == 4 and all(after[n] == before[n] for n in before)  # kept as they were
    assert f"this run: {4 - len(before)}" in p.stdout  # only the missing trials ran
    for d, stamp in stamps.items():  # no finished trial was run again
        assert (sweep / d / TRIAL_FILE).stat().st_mtime_ns == stamp
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert best["n_trials"] == 4 and best["best_value"] == min(v for _, v in after.values())


def _trial_dirs(sweep):
    return sorted(p.parent.name for p in sweep.glob(f"*/{TRIAL_FILE}"))


@needs_optuna
@pytest.mark.slow
def test_ctrl_c_ends_a_study_in_one_line_exit_130_and_the_same_command_resumes_it(tmp_path):
    args = (*SLOW, f"hydra.sweep.dir={tmp_path / 'sweep'}")
    sweep, db = tmp_path / "sweep", tmp_path / "sweep" / "study.db"
    proc = _popen(args, tmp_path)
    _wait_for_a_complete_and_a_running_trial(proc, db)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    kept = len(_complete(sweep))
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines == [
        f"interrupted (Ctrl-C): {kept} of 4 trials of study tune_hod are saved in {db}; the same command resumes it"
    ]
    from optuna.trial import TrialState

    assert not _study(sweep).get_trials(states=(TrialState.RUNNING,))  # the cut trial is marked, to be redone
    p = run_cli(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert len(_complete(sweep)) == 4 and f"this run: {4 - kept}" in p.stdout
    assert f"{kept} of 4 trials done; 1 cut trial(s) asked again first" in p.stdout  # its parameters, again
    redone = [t for t in _study(sweep).trials if "redo_of" in t.user_attrs]
    assert len(redone) == 1 and redone[0].params == _study(sweep).trials[redone[0].user_attrs["redo_of"]].params


@needs_optuna
def test_n_trials_is_the_study_total_and_timeout_stops_asking(tmp_path):
    sweep = tmp_path / "sweep"
    common = (*TINY, "hydra/launcher=basic", "hydra.sweeper.n_jobs=1", f"hydra.sweep.dir={sweep}")
    p = run_cli(*common, "hydra.sweeper.n_trials=3", "hydra.sweeper.timeout=0.001", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "tuning: hydra.sweeper.timeout=0.001 s reached with 1 of 3 trials; the same command goes on" in p.stdout
    assert len(_complete(sweep)) == 1  # the clock is read after each batch (of one trial here)
    p = run_cli(*common, "hydra.sweeper.n_trials=2", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert len(_complete(sweep)) == 2 and "this run: 1" in p.stdout
    p = run_cli(*common, "hydra.sweeper.n_trials=2", cwd=tmp_path)  # the study is complete: nothing runs
    assert p.returncode == 0, p.stderr
    assert len(_complete(sweep)) == 2 and "this run: 0" in p.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["hydra.sweeper.timeout=-1"], "hydra.sweeper.timeout must be a positive number of seconds or null, got -1"),
        (["hydra.sweeper.n_jobs=0"], "hydra.sweeper.n_jobs must be a positive integer, got 0"),
    ],
)
@needs_optuna
def test_bad_study_limits_are_one_line_and_exit_2(tmp_path, args, message):
    run = run_cli if args == ["hydra.sweeper.timeout=-1"] else run_cli_in_process  # one as the user's process ends
    p = run(*TINY, "hydra/launcher=basic", *args, f"hydra.sweep.dir={tmp_path / 'sweep'}", cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert p.stderr.strip() == f"error: {message}"
    assert not (tmp_path / "sweep").exists()  # refused before Hydra starts


def test_without_optuna_a_tuning_experiment_says_how_to_install_it_in_one_line(tmp_path):
    code = "import sys; sys.modules['optuna'] = None; from metaopt.cli import main; sys.argv[0] = 'metaopt'; main()"
    p = subprocess.run(
        [sys.executable, "-c", code, "+experiment=tune_hod", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert p.stderr.strip() == 'error: tuning needs optuna (>= 4), which is not installed: pip install "metaopt[tune]"'
    assert not (tmp_path / "sweep").exists()


@needs_optuna
def test_the_search_space_grammar_becomes_optuna_distributions():
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    from hydra_plugins.metaopt_optuna._sweeper import search_space

    space, fixed = search_space(
        [
            "optimizer.strength=tag(log, interval(1e-4, 100))",
            "optimizer.tau=interval(0, 1)",
            "optimizer.popsize=int(interval(10, 40))",
            "optimizer.k=range(2, 11, 3)",
            "optimizer.kind=choice(a, b)",
            "budget=200",
            "optimizer.tau=interval(0.1, 0.5)",  # a later override of a key replaces the earlier
        ]
    )
    assert space == {
        "optimizer.strength": FloatDistribution(1e-4, 100.0, log=True),
        "optimizer.tau": FloatDistribution(0.1, 0.5),
        "optimizer.popsize": IntDistribution(10, 40),
        "optimizer.k": IntDistribution(2, 8, step=3),
        "optimizer.kind": CategoricalDistribution(["a", "b"]),
    }
    assert fixed == ["budget=200"]
    with pytest.raises(MetaoptError, match=r"optimizer.strength=tag\(log, interval\(0, 1\)\): .*"):
        search_space(["optimizer.strength=tag(log, interval(0, 1))"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["tune.problems=[sphere,rastrign]"],
            "error: tune.problems: unknown problem 'rastrign'. Did you mean rastrigin?",
        ),
        (["tune.seeds=[-1]"], "error: tune.seeds must be a non-empty list of integers >= 0"),
        (["+tune.params.dimm=2"], "has no parameter 'dimm'. Did you mean dim?"),
        (["optimizer.strenght=1"], "'hod' has no parameter 'strenght'. Did you mean strength?"),
        (["tune=5"], "error: tune must be a mapping or null, got 5"),
    ],
)
def test_bad_tuning_input_on_the_command_line_is_one_line_and_exit_2(tmp_path, args, message):
    run = run_cli if args == ["tune=5"] else run_cli_in_process  # one as the user's process ends
    p = run("experiment=tune_hod", *args, f"hydra.sweep.dir={tmp_path / 'sweep'}", cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "Traceback" not in p.stderr + p.stdout
    assert not (tmp_path / "sweep").exists()


@needs_optuna
def test_the_tuning_experiments_check_as_they_compose():
    from metaopt.cli.check import check_arguments

    for name in ("tune_hod", "tune_hod_adaptive", "tune_hod_annealed"):
        assert check_arguments([f"experiment={name}"]) == [f"+experiment={name}"]


@needs_optuna
def test_the_optuna_search_space_syntax_is_accepted_and_checked_before_hydra_starts():
    from metaopt.cli.check import check_arguments

    tune = "tune={problems:[sphere],params:{dim:2}}"
    space = ["optimizer.strength=tag(log, interval(1e-3, 1))", "optimizer.popsize=choice(20,50)"]
    assert check_arguments(["-m", "hydra/sweeper=metaopt_optuna", "optimizer=hod", *space, tune])[-1] == tune
    assert check_arguments(["experiment=tune_hod_annealed", "optimizer.tau=interval(0.1, 0.5)"])
    with pytest.raises(MetaoptError, match=r"'hod' has no parameter 'tau'"):
        check_arguments(["experiment=tune_hod", "optimizer.tau=interval(0, 1)"])
    with pytest.raises(MetaoptError, match=r"'hod' parameter popsize must be an integer, got 'abc'"):
        check_arguments(["experiment=tune_hod", "optimizer.popsize=choice(20,abc)"])
    with pytest.raises(MetaoptError, match=r"tune\.problems: unknown problem 'sphre'\. Did you mean sphere\?"):
        check_arguments(["-m", "hydra/sweeper=metaopt_optuna", "optimizer=hod", *space, "tune={problems:[sphre]}"])
