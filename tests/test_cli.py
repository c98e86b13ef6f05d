"""The command line, run as a user runs it: ``python -m metaopt`` in a subprocess (its refusals of bad
input mostly in this process, through the function ``python -m metaopt`` calls: two of them in a subprocess)."""

import json

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from conftest import run_cli, run_cli_in_process
from metaopt import FunctionProblem, Problem, register_problem
from metaopt.cli.generated import register_generated_configs
from metaopt.configs import config_dir
from metaopt.errors import MetaoptError
from metaopt.job import run_job_guarded


def test_single_run_prints_summary_and_writes_result_and_history(tmp_path):
    out = tmp_path / "run"
    p = run_cli(
        "problem=sphere", "optimizer=hod", "budget=777", "seed=3", "problem.dim=4", f"hydra.run.dir={out}", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    for fragment in (
        "problem    sphere (dim 4)",
        "optimizer  hod",
        "seed       3",
        "best f",
        "error",
        "evals      777",
    ):
        assert fragment in p.stdout
    record = json.loads((out / "result.json").read_text())
    assert record["status"] == "ok" and record["n_evals"] == 777 and record["seed"] == 3
    assert record["config"]["problem"] == {
        "name": "sphere",
        "dim": 4,
        "instance": 1,
        "shift": True,
        "rotate": False,
        "lower": None,
        "upper": None,
    }
    assert record["budget"] == 777 and record["problem_info"]["dim"] == 4
    assert record["config"]["job_timeout"] is None  # a single run stays in-process
    history = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1)
    # the improvements only, ending at the last evaluation; result.json does not repeat them
    assert history.shape[1] == 2 and 1 < history.shape[0] < 777 and history[-1, 0] == 777
    assert np.all(np.diff(history[:-1, 1]) < 0) and history[-1, 1] == pytest.approx(record["f"])
    assert "history" not in record
    assert "Traceback" not in p.stderr and "eval/s" not in p.stderr  # no progress bar off a terminal


# a run's refusal and a sweep's, as the user's process ends: exit code, stderr
IN_A_SUBPROCESS = (["problem=rastrign"], ["-m", "optimizer=choice(pso,hdo)"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["problem=rastrign"], "unknown problem 'rastrign'. Did you mean rastrigin?"),
        (["optimizer=hdo"], "unknown optimizer 'hdo'. Did you mean hod?"),
        (["optimizer.popsze=3"], "optimizer 'pso' has no parameter 'popsze'. Did you mean popsize?"),
        (["problem=sphere", "problem.dimm=3"], "Did you mean dim?"),
        (["seeed=3"], "unknown setting 'seeed'. Did you mean seed?"),
        (["budget=-5"], "budget must be a positive integer"),
        (["problem.dim=0"], "dim must be an integer >= 1"),
        (["seed=abc"], "seed must be a non-negative integer"),
        # Hydra's own override grammar, refused before anything is written
        (["seed=range(abc)"], "TypeError while evaluating 'range(abc)'"),
        (["budget=[1,2"], "no viable alternative at input '[1,2'"),
        (["seed=0,1"], "seed=0,1 is a sweep: add -m (--multirun)"),
        (["-m", "problem=glob(nothing*)"], "problem=glob(nothing*) matches no problem"),
        (["-m", "problem=glob(imu_*)", "problem.modle=tri9"], "problem 'imu_accel' has no parameter 'modle'."),
        (["-m", "optimizer=choice(pso,hdo)"], "unknown optimizer 'hdo'. Did you mean hod?"),
        (["~problem.dimm"], "problem 'rastrigin' has no parameter 'dimm'. Did you mean dim?"),
        (["+experiment=paper_comparisn"], "unknown experiment 'paper_comparisn'. Did you mean paper_comparison"),
        (["hydra/launcher=slrum"], "unknown hydra/launcher 'slrum'. Did you mean slurm?"),
        # an experiment's sweep chooses the plugins (here through the defaults lists of its swept cells)
        (["-m", "+experiment=paper_tables", "optimizer.popsze=3"], "optimizer 'hod' has no parameter 'popsze'"),
        (["-m", "+experiment=paper_comparison", "problem.dim=3"], "problem 'imu_accel' has no parameter 'dim'"),
    ],
)
def test_bad_input_is_one_clear_line_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "run"
    run = run_cli if args in IN_A_SUBPROCESS else run_cli_in_process
    p = run(*args, f"hydra.run.dir={out}", cwd=tmp_path)
    assert p.returncode == 2
    assert message in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not out.exists()


def test_list_shows_problems_and_optimizers(tmp_path):
    p = run_cli("list", cwd=tmp_path)
    assert p.returncode == 0
    assert "pso" in p.stdout and "hod" in p.stdout and "rastrigin" in p.stdout


def test_multirun_sweep_writes_every_job_and_resumes(tmp_path):
    sweep = tmp_path / "sweep"
    args = [
        "-m",
        "optimizer=pso,random_search",
        "problem=sphere",
        "seed=0,1",
        "budget=300",
        "problem.dim=3",
        f"hydra.sweep.dir={sweep}",
        "~hydra/callbacks",  # the report is tested in test_sweeper.py; here the jobs and the resume
    ]
    p = run_cli(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    results = sorted(sweep.glob("*/result.json"))
    assert len(results) == 4
    records = [json.loads(r.read_text()) for r in results]
    assert {(r["optimizer"], r["seed"]) for r in records} == {
        ("pso", 0),
        ("pso", 1),
        ("random_search", 0),
        ("random_search", 1),
    }
    assert all(r["status"] == "ok" and r["n_evals"] == 300 for r in records)
    assert all(r["config"]["job_timeout"] == 3600 for r in records)  # sweep jobs run isolated, with a timeout
    # delete one job: a re-run does exactly that one and skips the rest
    (results[0]).unlink()
    p = run_cli(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("skipped:") == 3 and p.stdout.count("done:") == 1
    assert len(list(sweep.glob("*/result.json"))) == 4


def test_failed_job_in_a_sweep_is_recorded_and_the_sweep_goes_on(tmp_path):
    sweep = tmp_path / "sweep"
    p = run_cli("-m", "problem=sphere", "problem.dim=0,2", "budget=100", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert p.returncode == 1, p.stderr  # the sweep ran every job, and says that one failed
    assert p.stderr.strip().splitlines()[-1].startswith("1 of 2 jobs failed")
    records = {r.parent.name: json.loads(r.read_text()) for r in sweep.glob("*/result.json")}
    statuses = sorted(r["status"] for r in records.values())
    assert statuses == ["failed", "ok"]
    failed = next(r for r in records.values() if r["status"] == "failed")
    assert "dim must be an integer >= 1" in failed["message"]


# -- job isolation, in-process (the forked child inherits this process's registry) --------------
@register_problem("test_sleepy")
class Sleepy(Problem):
    def __init__(self, seconds: float = 30.0) -> None:
        super().__init__([0.0], [1.0])
        self.seconds = seconds

    def _evaluate(self, X):
        import time

        time.sleep(self.seconds)
        return X[:, 0]


@register_problem("test_crashy")
class Crashy(Problem):
    def __init__(self) -> None:
        super().__init__([0.0], [1.0])

    def _evaluate(self, X):
        raise ZeroDivisionError("boom")


def _config(problem, **kw):
    return {
        "problem": {"name": problem},
        "optimizer": {"name": "random_search", "popsize": 5},
        "seed": 0,
        "budget": 10,
        "progress": False,
        **kw,
    }


def test_a_hanging_job_is_cut_by_the_timeout(tmp_path):
    record = run_job_guarded(_config("test_sleepy", job_timeout=1.0), tmp_path, raise_user_errors=False)
    assert record.status == "failed" and "timed out after 1 s" in (record.message or "")
    assert json.loads((tmp_path / "result.json").read_text())["status"] == "failed"


@pytest.mark.parametrize("timeout", [None, 30.0])
def test_a_crashing_job_is_recorded_with_its_error(tmp_path, timeout):
    record = run_job_guarded(_config("test_crashy", job_timeout=timeout), tmp_path, raise_user_errors=False)
    assert record.status == "failed" and "ZeroDivisionError: boom" in (record.message or "")
    assert "Traceback" in (record.traceback or "")


def test_isolated_job_gives_the_same_result_as_in_process(tmp_path):
    a = run_job_guarded(_config("sphere", job_timeout=30.0), tmp_path / "a", raise_user_errors=True)
    b = run_job_guarded(_config("sphere"), tmp_path / "b", raise_user_errors=True)
    assert a.result is not None and b.result is not None
    assert a.result.f == b.result.f and np.array_equal(a.result.history, b.result.history)


# -- plugins without YAML get a generated config -------------------------------------------------
@register_problem("test_noyaml")
class NoYaml(FunctionProblem):
    """A plugin problem with no YAML file."""

    def __init__(self, dim: int = 2, offset: float = 0.5) -> None:
        super().__init__(lambda X: np.sum((X - offset) ** 2, axis=1), np.zeros(dim), np.ones(dim))


def test_hydra_override_syntax_is_understood(tmp_path):
    """Packages, deletions, globs and sweep functions reach Hydra untouched once they are checked."""
    from metaopt.cli.check import check_arguments

    check_arguments(["problem=imu_accel", "problem.model=tri9", "~problem.gyro_data"])
    check_arguments(["-m", "problem=glob(imu_*,exclude=imu_gyro*)", "seed=range(0,4,2)", "budget=choice(10,20)"])
    check_arguments(["-m", "optimizer=pso", "optimizer.w_max=interval(0.5,1.0)"])  # for an optimizing sweeper
    check_arguments(["-m", "+experiment=paper_tables", "data=rec.csv", "problem.t_init=40"])
    check_arguments(["-m", "+experiment=standard_suite", "problem.dim=2"])
    sweep = tmp_path / "sweep"
    p = run_cli(
        "-m",
        "problem=glob(sph*)",
        "seed=range(2)",
        "budget=50",
        "problem.dim=2",
        "~hydra/callbacks",
        f"hydra.sweep.dir={sweep}",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert sorted(r.parent.name for r in sweep.glob("*/result.json")) == [
        "budget=50,problem.dim=2,problem=sphere,seed=0",
        "budget=50,problem.dim=2,problem=sphere,seed=1",
    ]


def test_an_optimizing_sweepers_search_space_is_checked_by_its_keys():
    """optuna's params are override grammar, nevergrad's lists (choices) and mappings (a range)."""
    from hydra.core.override_parser.types import ValueType

    from metaopt.cli.command_line import CommandLine

    register_generated_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        line = CommandLine(GlobalHydra.instance().config_loader(), ["optimizer=pso"], multirun=True)
        line.add_sweep({"optimizer.w_max": "interval(0.5, 1.0)", "problem": ["sphere", "rastrigin"]})
        line.add_sweep({"optimizer.popsize": {"lower": 10, "upper": 100, "integer": True}})
        line.check_options()
        line.check_keys({"seed", "problem", "optimizer"})
        assert line.overrides["optimizer.popsize"].value_type is ValueType.INTERVAL_SWEEP
        line.add_sweep({"optimizer.popsze": {"lower": 10, "upper": 100}})
        with pytest.raises(MetaoptError, match=r"'pso' has no parameter 'popsze'\. Did you mean popsize\?"):
            line.check_keys({"seed", "problem", "optimizer"})
        line = CommandLine(GlobalHydra.instance().config_loader(), [], multirun=True)
        line.add_sweep({"problem": ["sphere", "spher"]})
        with pytest.raises(MetaoptError, match=r"unknown problem 'spher'\. Did you mean sphere\?"):
            line.check_options()
    GlobalHydra.instance().clear()


def test_the_task_function_returns_the_best_f_to_the_sweeper(tmp_path, monkeypatch):
    """Hydra's optimizing sweepers read the job's return value: the best f (nan for a failed job)."""
    import math

    from metaopt.cli.hydra_door import create_app
    from metaopt.cli.task import task

    monkeypatch.chdir(tmp_path)
    register_generated_configs()
    sweep = tmp_path / "sweep"
    overrides = [
        "problem=sphere",
        "problem.dim=0,2,3",
        "budget=60",
        "job_timeout=null",
        "progress=false",
        "hydra/launcher=basic",
        "hydra.mode=MULTIRUN",  # what hydra.main adds for -m
        "~hydra/callbacks",
        f"hydra.sweep.dir={sweep}",
    ]

    def sweep_returns():
        GlobalHydra.instance().clear()
        hydra = create_app(str(config_dir()), None, None)
        try:
            batches = hydra.multirun(config_name="config", task_function=task, overrides=overrides)
        finally:
            GlobalHydra.instance().clear()
        return {tuple(r.overrides)[1]: r.return_value for batch in batches for r in batch}

    returns = sweep_returns()
    assert math.isnan(returns["problem.dim=0"])  # dim 0 is refused: a failed job, no value
    for dim in (2, 3):
        record = json.loads(next(sweep.glob(f"*problem.dim={dim}*/result.json")).read_text())
        assert isinstance(returns[f"problem.dim={dim}"], float)
        assert returns[f"problem.dim={dim}"] == record["f"]
    again = sweep_returns()  # finished jobs are skipped and still report their value
    assert again["problem.dim=2"] == returns["problem.dim=2"] and again["problem.dim=3"] == returns["problem.dim=3"]


def test_plugin_without_yaml_is_composable_with_its_defaults():
    register_generated_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["problem=test_noyaml", "problem.offset=0.25"])
    assert dict(cfg.problem) == {"name": "test_noyaml", "dim": 2, "offset": 0.25}


@pytest.mark.parametrize(
    ("launcher", "target"),
    [
        ("local", "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"),
        ("slurm", "hydra_plugins.metaopt_slurm._launcher.MetaoptSlurmLauncher"),
    ],
)
def test_launcher_presets_compose(launcher, target):
    """The sweep launchers: joblib by default, SLURM (submitit) by one override."""
    register_generated_configs()
    GlobalHydra.instance().clear()
    overrides = [] if launcher == "local" else [f"hydra/launcher={launcher}"]
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    assert cfg.hydra.launcher._target_ == target
    assert "report" in cfg.hydra.callbacks


BLAS_SEEN: list[int] = []


@register_problem("test_blas_threads")
class BlasThreads(FunctionProblem):
    """Records the BLAS thread limit in force while it is evaluated."""

    def __init__(self) -> None:
        def f(X):
            from threadpoolctl import threadpool_info

            BLAS_SEEN.extend(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")
            return np.sum(X**2, axis=1)

        super().__init__(f, np.zeros(2), np.ones(2))


@pytest.mark.parametrize("threads", [1, 2])
def test_the_jobs_blas_threads_setting_reaches_the_run_and_the_polish(tmp_path, threads):
    from threadpoolctl import threadpool_info

    if not any(i["user_api"] == "blas" for i in threadpool_info()):
        pytest.skip("no BLAS library loaded by numpy here")
    BLAS_SEEN.clear()
    record = run_job_guarded(_config("test_blas_threads", blas_threads=threads), tmp_path, raise_user_errors=True)
    assert record.ok and BLAS_SEEN and set(BLAS_SEEN) == {threads}
