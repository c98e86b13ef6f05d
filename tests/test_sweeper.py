"""metaopt's sweeper (hydra_plugins/metaopt_sweeper): a sweep's default, Hydra's basic sweeper whose
job configs are composed once per set of config-group choices (benchmarks/bench_sweep_overhead.py)."""

import json
from pathlib import Path

import pytest
from hydra.core.global_hydra import GlobalHydra
from hydra.types import RunMode
from omegaconf import OmegaConf

from conftest import run_cli, run_cli_in_process
from metaopt.cli.check import METAOPT_SWEEPER, check_command, with_metaopt_sweeper
from metaopt.cli.generated import register_generated_configs
from metaopt.cli.hydra_door import create_app
from metaopt.configs import config_dir

SWEEPER_TARGET = "hydra_plugins.metaopt_sweeper._sweeper.MetaoptSweeper"


JOBS = [
    ["problem=sphere", "seed=3"],
    ["problem=sphere", "seed=4"],  # the same group choices: a copy of the first's composition
    ["problem=sphere", "seed=4", "problem.dim=3", "+problem.extra=1"],
    ["problem.dim=5", "problem=rastrigin"],  # a value before its group: applied after the composition, as Hydra does
    ["optimizer=hod", "~problem.shift", "budget=[1,2]", "polish=lm"],
    ["+experiment/paper_cell=tri9_accel_lm", "seed=1"],
    ["problem=sphere", "problem={dim: 4}"],  # a mapping is a value, not a group choice
    ["seed=1", "hydra.job.config.override_dirname.item_sep=_"],  # a hydra override: part of the composition
    ["seed=2", "~target"],  # refused: 'target' is null
    ["seed=2", "problem=sphere", "problem.dim.x=1"],  # refused: dim is an integer
    ["optimizer=nosuch"],  # refused: no such option
]


def _compose(loader, master, overrides):
    try:
        return OmegaConf.to_container(loader.load_sweep_config(master, overrides), resolve=False)
    except Exception as exc:  # the same error, with the same message
        return (type(exc).__name__, str(exc))


def test_a_jobs_config_is_the_one_hydra_composes(loader):
    """Every job's config (hydra node, overrides, job directory name included) and every error, as Hydra's own."""
    from hydra_plugins.metaopt_sweeper._sweeper import COUNTS

    inner, reusing = loader
    master = inner.load_configuration(
        "config", ["hydra.sweep.dir=/tmp/s", "hydra/launcher=basic", "budget=7"], run_mode=RunMode.MULTIRUN
    )
    before = dict(COUNTS)
    for overrides in JOBS * 2:  # twice: from the cache the second time
        expected = _compose(inner, master, overrides)
        assert _compose(reusing, master, overrides) == expected, overrides
    assert COUNTS["reused"] - before["reused"] > len(JOBS)
    cfg = reusing.load_sweep_config(master, ["problem=sphere", "seed=4", "problem.dim=3"])
    assert cfg.hydra.job.override_dirname == "problem.dim=3,problem=sphere,seed=4"
    assert list(cfg.hydra.overrides.task) == ["problem=sphere", "seed=4", "problem.dim=3"]
    assert cfg.problem.dim == 3 and cfg.seed == 4
    assert cfg.budget == 10000  # the master config's own task overrides are the sweep's, given with each job


def _multirun(overrides, tmp_path, monkeypatch):
    """An in-process multirun with a task that only records its config."""
    monkeypatch.chdir(tmp_path)
    register_generated_configs()
    seen = []
    GlobalHydra.instance().clear()
    hydra = create_app(str(config_dir()), None, None)
    try:
        hydra.multirun(
            config_name="config",
            task_function=lambda cfg: seen.append((cfg.problem.name, cfg.seed)),
            overrides=[*overrides, "hydra/launcher=basic", "hydra.mode=MULTIRUN", "~hydra/callbacks"],
        )
    finally:
        GlobalHydra.instance().clear()
    return seen


def test_each_set_of_group_choices_is_composed_once(tmp_path, monkeypatch):
    from hydra_plugins.metaopt_sweeper._sweeper import COUNTS

    before = dict(COUNTS)
    seen = _multirun(["hydra/sweeper=metaopt", "problem=sphere,rastrigin", "seed=range(3)"], tmp_path, monkeypatch)
    assert sorted(seen) == sorted((p, s) for p in ("sphere", "rastrigin") for s in range(3))
    assert COUNTS["composed"] - before["composed"] == 2  # validation: one per problem; the launcher: none
    assert COUNTS["reused"] - before["reused"] == 2 * 6 - 2
    before = dict(COUNTS)
    seen = _multirun(
        ["hydra/sweeper=metaopt", "hydra.sweeper.reuse_compositions=false", "problem=sphere", "seed=0,1"],
        tmp_path,
        monkeypatch,
    )
    assert sorted(seen) == [("sphere", 0), ("sphere", 1)] and COUNTS == before  # Hydra's own composition


def test_a_sweep_gets_metaopts_sweeper_unless_its_config_or_command_line_chooses_one():
    line = with_metaopt_sweeper(check_command(["-m", "problem=sphere", "seed=0,1", "--cfg", "hydra"])).argv
    assert line == ["-m", METAOPT_SWEEPER, "problem=sphere", "seed=0,1", "--cfg", "hydra"]  # not --cfg's value
    experiment = with_metaopt_sweeper(check_command(["experiment=paper_tables"])).argv  # hydra.mode: MULTIRUN
    assert METAOPT_SWEEPER in experiment
    assert with_metaopt_sweeper(check_command(["problem=sphere"])).argv == ["problem=sphere"]  # a single run
    basic = ["-m", "hydra/sweeper=basic", "seed=0,1"]  # Hydra's own, as asked
    assert with_metaopt_sweeper(check_command(basic)).argv == basic


def _hydra_yaml(job: Path) -> dict:
    return OmegaConf.to_container(OmegaConf.load(job / ".hydra" / "hydra.yaml"))["hydra"]


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["basic", "local"])
def test_a_sweep_through_the_command_line_writes_every_job_and_resumes(tmp_path, launcher):
    sweep = tmp_path / "sweep"
    args = ["-m", "problem=sphere,rastrigin", "optimizer=random_search", "seed=range(3)", "budget=5"]
    args += ["problem.dim=2", "progress=false", f"hydra/launcher={launcher}", f"hydra.sweep.dir={sweep}"]
    p = run_cli(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    jobs = sorted(r.parent for r in sweep.glob("*/result.json"))
    assert len(jobs) == 6
    for job in jobs:
        record = json.loads((job / "result.json").read_text())
        assert record["status"] == "ok" and record["n_evals"] == 5
        assert (
            job.name
            == f"budget=5,optimizer=random_search,problem.dim=2,problem={record['problem']},seed={record['seed']}"
        )
        assert _hydra_yaml(job)["sweeper"]["_target_"] == SWEEPER_TARGET
    assert {(json.loads((j / "result.json").read_text())["problem"]) for j in jobs} == {"sphere", "rastrigin"}
    assert (sweep / "report" / "report.md").is_file()  # the report callback at the sweep's end
    (jobs[0] / "result.json").unlink()
    # resumed into the same directory: only the missing job runs (its report, checked above, left out: a rebuild)
    p = run_cli(*args, "~hydra/callbacks", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("skipped:") == 5 and p.stdout.count("done:") == 1


@pytest.mark.slow
def test_a_bad_sweep_value_is_one_line_before_any_job_runs(tmp_path):
    sweep = tmp_path / "sweep"  # in this process: test_cli.py runs a sweep's refusal in a subprocess
    p = run_cli_in_process("-m", "problem=sphere", "seed=0,abc", "budget=5", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert p.returncode == 2
    assert "seed must be a non-negative integer" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert not sweep.exists()


@pytest.mark.slow
@pytest.mark.parametrize("sweeper", ["metaopt", "basic"])
@pytest.mark.parametrize("bad", [["~target"], ["hydra.job.chdir=false,maybe"]])
def test_what_only_hydras_composition_refuses_still_stops_the_sweep_before_any_job(tmp_path, sweeper, bad):
    """metaopt's check passes these; the sweeper's validation of every job refuses them, as Hydra's does."""
    sweep = tmp_path / "sweep"
    run = run_cli if (sweeper, bad) == ("metaopt", ["~target"]) else run_cli_in_process  # one as the process ends
    p = run(
        "-m", f"hydra/sweeper={sweeper}", "problem=sphere", "seed=0,1", "budget=5", *bad, "hydra/launcher=basic",
        f"hydra.sweep.dir={sweep}", cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 1
    assert ("Could not delete" if bad == ["~target"] else "maybe") in p.stderr
    assert not list(sweep.glob("*/result.json")) and "done:" not in p.stdout


@pytest.mark.slow
def test_an_experiment_that_chooses_another_sweeper_still_gets_it(tmp_path):
    from metaopt.errors import MetaoptError
    from metaopt.tuning import require_optuna

    try:
        require_optuna()
    except MetaoptError as exc:
        pytest.skip(str(exc))  # CI's test extra holds optuna >= 4
    conf = tmp_path / "conf" / "experiment"
    conf.mkdir(parents=True)
    (conf / "tune.yaml").write_text(
        "# @package _global_\n"
        "defaults:\n  - override /hydra/sweeper: metaopt_optuna\n  - override /problem: sphere\n"
        "  - override /optimizer: random_search\n"
        "budget: 5\nprogress: false\n"
        "hydra:\n  mode: MULTIRUN\n  sweeper:\n    n_trials: 3\n    n_jobs: 1\n    direction: minimize\n"
        "    params:\n      seed: range(0, 100)\n"
    )
    sweep = tmp_path / "sweep"
    p = run_cli(
        "--config-dir", str(tmp_path / "conf"), "experiment=tune", "hydra/launcher=basic", f"hydra.sweep.dir={sweep}",
        cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    jobs = [r.parent for r in sweep.glob("*/result.json")]
    assert len(jobs) == 3
    assert "metaopt_optuna" in _hydra_yaml(jobs[0])["sweeper"]["_target_"]
    assert (sweep / "optimization_results.yaml").is_file()
