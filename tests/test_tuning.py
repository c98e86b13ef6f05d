"""Tuning trials (metaopt/tuning.py): one job scores an optimiser over a problem set for Hydra's optuna sweeper."""

import json
import math

import pytest
import yaml

from conftest import run_cli
from metaopt.errors import MetaoptError
from metaopt.record import RunRecord
from metaopt.tuning import TRIAL_FILE, Instance, instances, read_trial, run_trial, score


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


def test_the_optuna_sweeper_tunes_through_the_command_line(tmp_path):
    """A real (tiny) optuna sweep of the tune_hod experiment: best parameters written, every run kept."""
    sweep = tmp_path / "sweep"
    p = run_cli(
        "experiment=tune_hod",
        "hydra.sweeper.n_trials=3",
        "hydra.sweeper.sampler.n_startup_trials=2",
        "budget=200",
        "tune.problems=[sphere,rastrigin]",
        "tune.params={dim:2}",
        "tune.instances=[1,2]",
        "hydra/launcher=basic",
        "~hydra/callbacks",
        f"hydra.sweep.dir={sweep}",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert set(best["best_params"]) == {"optimizer.strength"}
    assert 1e-4 <= best["best_params"]["optimizer.strength"] <= 100
    trials = [read_trial(t) for t in sorted(sweep.glob(f"*/{TRIAL_FILE}"))]
    assert len(trials) == 3
    assert best["best_value"] == pytest.approx(min(t["score"] for t in trials))
    for t in trials:
        assert t["optimizer"]["name"] == "hod" and t["budget"] == 200 and t["n_runs"] == 4
    runs = sorted(sweep.glob("*/*/result.json"))
    assert len(runs) == 12 and all(RunRecord.load(r).ok for r in runs)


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
    p = run_cli("experiment=tune_hod", *args, f"hydra.sweep.dir={tmp_path / 'sweep'}", cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "Traceback" not in p.stderr + p.stdout
    assert not (tmp_path / "sweep").exists()


def test_the_tuning_experiments_check_as_they_compose():
    from metaopt.cli.check import check_arguments

    for name in ("tune_hod", "tune_hod_adaptive", "tune_hod_annealed"):
        assert check_arguments([f"experiment={name}"]) == [f"+experiment={name}"]


def test_the_optuna_search_space_syntax_is_accepted_and_checked_before_hydra_starts():
    from metaopt.cli.check import check_arguments

    tune = "tune={problems:[sphere],params:{dim:2}}"
    space = ["optimizer.strength=tag(log, interval(1e-3, 1))", "optimizer.popsize=choice(20,50)"]
    assert check_arguments(["-m", "hydra/sweeper=optuna", "optimizer=hod", *space, tune])[-1] == tune
    assert check_arguments(["experiment=tune_hod_annealed", "optimizer.tau=interval(0.1, 0.5)"])
    with pytest.raises(MetaoptError, match=r"'hod' has no parameter 'tau'"):
        check_arguments(["experiment=tune_hod", "optimizer.tau=interval(0, 1)"])
    with pytest.raises(MetaoptError, match=r"'hod' parameter popsize must be an integer, got 'abc'"):
        check_arguments(["experiment=tune_hod", "optimizer.popsize=choice(20,abc)"])
    with pytest.raises(MetaoptError, match=r"tune\.problems: unknown problem 'sphre'\. Did you mean sphere\?"):
        check_arguments(["-m", "hydra/sweeper=optuna", "optimizer=hod", *space, "tune={problems:[sphre]}"])
