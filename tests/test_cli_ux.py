"""The command line as Hydra's users know it: tab completion, experiment=NAME, sweep experiments
without -m, metaopt's --help and --version, the job's name and log file, a user's own config directory."""

import json
import logging
import logging.config
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

import metaopt
from conftest import run_cli
from metaopt.cli import main
from metaopt.cli.check import check_arguments
from metaopt.cli.generated import register_generated_configs
from metaopt.configs import config_dir
from metaopt.errors import MetaoptError

MAIN = str(Path(metaopt.__file__).parent / "__main__.py")  # sys.argv[0] of python -m metaopt


def cli(capsys, monkeypatch, *args, program=MAIN, comp_line=None):
    """``main(args)`` in-process as ``program`` (``python -m metaopt`` or the console script): its stdout."""
    monkeypatch.setattr(sys, "argv", [program, *args])
    if comp_line is not None:
        monkeypatch.setenv("COMP_LINE", comp_line)
        monkeypatch.setenv("COMP_POINT", str(len(comp_line)))
    main(list(args))
    GlobalHydra.instance().clear()
    return capsys.readouterr().out


# -- tab completion -------------------------------------------------------------------------
def test_shell_completion_is_hydras_for_the_console_script(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))  # install fills the completion cache
    script = cli(capsys, monkeypatch, "-sc", "install=bash", program="/usr/local/bin/metaopt")
    assert "hydra_bash_completion()" in script
    assert script.rstrip().endswith("-F hydra_bash_completion metaopt")
    console = "/usr/local/bin/metaopt"
    query = cli(capsys, monkeypatch, "-sc", "query=bash", program=console, comp_line="metaopt problem=ros")
    assert query.split() == ["problem=rosenbrock"]
    # the generated configs compose: a plugin's parameters complete; signature/ is not offered
    line = "metaopt problem=imu_accel problem.mo"
    assert cli(capsys, monkeypatch, "-sc", "query=bash", comp_line=line).split() == ["problem.model="]
    words = cli(capsys, monkeypatch, "-sc", "query=bash", comp_line="metaopt ").split()
    assert {"problem=", "optimizer=", "seed=", "budget="} <= set(words)
    assert not [w for w in words if "signature" in w]


def test_shell_completion_completes_python_dash_m_metaopt_in_bash(tmp_path):
    """The installed bash function, run by bash: ``python -m metaopt optimizer=ng_<TAB>``."""
    script = tmp_path / "completion.sh"
    p = run_cli("-sc", "install=bash", cwd=tmp_path, env={**os.environ, "XDG_CACHE_HOME": str(tmp_path)})
    assert p.returncode == 0, p.stderr
    script.write_text(p.stdout)
    assert p.stdout.rstrip().endswith("-F hydra_bash_completion python")
    line = f"{sys.executable} -m metaopt optimizer=ng_"
    driver = (
        f'source {script}\nCOMP_LINE="{line}"; COMP_POINT=${{#COMP_LINE}}\n'
        'read -ra COMP_WORDS <<< "$COMP_LINE"; COMP_CWORD=$(( ${#COMP_WORDS[@]} - 1 ))\n'
        'hydra_bash_completion\nprintf "%s\\n" "${COMPREPLY[@]}"\n'
    )
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"} | {"XDG_CACHE_HOME": str(tmp_path)}
    done = subprocess.run(["bash", "-c", driver], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=120)
    assert done.stdout.split() == [f"optimizer=ng_{s}" for s in ("cma", "de", "ngopt", "oneplusone", "pso")], done


# -- experiments ------------------------------------------------------------------------------
def test_experiment_without_plus_is_appended_to_the_defaults_list():
    assert check_arguments(["experiment=paper_tables", "data=rec.csv"]) == ["+experiment=paper_tables", "data=rec.csv"]
    assert check_arguments(["-m", "+experiment=paper_tables"]) == ["-m", "+experiment=paper_tables"]
    assert check_arguments(["-m", "experiment=standard_suite,paper_comparison"])[1] == (
        "+experiment=standard_suite,paper_comparison"
    )
    cell = check_arguments(["experiment/paper_cell=tri9_accel_lm"])
    assert cell == ["+experiment/paper_cell=tri9_accel_lm"]
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=cell)
    GlobalHydra.instance().clear()
    assert (cfg.problem.name, cfg.problem.model, cfg.optimizer.name) == ("imu_accel", "tri9", "lm")
    with pytest.raises(MetaoptError, match=r"unknown experiment 'paper_tabels'\. Did you mean paper_tables"):
        check_arguments(["experiment=paper_tabels"])


def test_a_sweep_experiment_is_a_multirun_without_dash_m():
    """conf/experiment/*.yaml set hydra.mode: MULTIRUN: their sweep syntax needs no -m, and is checked."""
    for name in ("paper_comparison", "paper_tables", "standard_suite"):
        node = yaml.safe_load((config_dir() / "experiment" / f"{name}.yaml").read_text())
        assert node["hydra"]["mode"] == "MULTIRUN", name
    check_arguments(["experiment=paper_comparison", "seed=range(2)", "budget=100"])
    check_arguments(["hydra.mode=MULTIRUN", "problem=sphere,rastrigin"])
    with pytest.raises(MetaoptError, match="problem 'imu_accel' has no parameter 'dim'"):
        check_arguments(["experiment=paper_comparison", "problem.dim=3"])  # the experiment's sweep is checked
    with pytest.raises(MetaoptError, match=r"seed=0,1 is a sweep: add -m"):
        check_arguments(["problem=sphere", "seed=0,1"])  # a single run's config still refuses a sweep


# -- help and version -----------------------------------------------------------------------
def test_version_is_metaopts(capsys, monkeypatch):
    assert cli(capsys, monkeypatch, "--version").strip() == f"metaopt {metaopt.__version__}"


def test_help_is_metaopts(capsys, monkeypatch):
    text = cli(capsys, monkeypatch, "--help")
    assert text.startswith(f"metaopt {metaopt.__version__}")
    for shown in ("rastrigin", "imu_accel_tri9", "hod", "ng_cma", "paper_tables", "seed=0", "budget=10000"):
        assert shown in text
    assert "python -m metaopt problem=imu_accel optimizer=hod" in text  # an example, as the user runs it
    assert str(config_dir()) in text and "--config-dir" in text and "--hydra-help" in text
    assert "signature" not in text and "paper_cell" not in text  # the internal groups
    assert "== Config ==" not in text and "Powered by Hydra" not in text  # not Hydra's template
    assert cli(capsys, monkeypatch, "-h") == text
    console = cli(capsys, monkeypatch, "--help", program="/usr/local/bin/metaopt")
    assert "\n  metaopt problem=imu_accel optimizer=hod" in console


# -- job name and log file ------------------------------------------------------------------
def test_the_job_is_named_metaopt_and_its_log_file_is_written_only_when_it_logs(tmp_path):
    register_generated_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    GlobalHydra.instance().clear()
    assert cfg.hydra.job.name == "metaopt"
    assert cfg.hydra.launcher.name == "metaopt"  # squeue's job name
    logging_cfg = OmegaConf.to_container(cfg.hydra.job_logging, resolve=False)
    assert isinstance(logging_cfg, dict)
    logging_cfg["handlers"]["file"]["filename"] = str(tmp_path / "metaopt.log")
    root = logging.getLogger()
    saved = root.handlers[:], root.level
    try:
        logging.config.dictConfig(logging_cfg)
        assert not (tmp_path / "metaopt.log").exists()
        logging.getLogger("metaopt.test").warning("a warning of the job")
        assert "a warning of the job" in (tmp_path / "metaopt.log").read_text()
    finally:
        for handler in root.handlers:
            handler.close()
        root.handlers[:], root.level = saved


# -- a user's own configs ---------------------------------------------------------------------
@pytest.fixture
def user_conf(tmp_path):
    """A user's config directory: their own problem variant and a small sweep experiment."""
    d = tmp_path / "myconf"
    (d / "problem").mkdir(parents=True)
    (d / "experiment").mkdir()
    (d / "problem" / "mine.yaml").write_text(
        "# sphere in 3 dimensions\ndefaults:\n  - /signature/problem/sphere@_here_\n  - _self_\n\ndim: 3\n"
    )
    (d / "experiment" / "mine.yaml").write_text(
        "# @package _global_\n"
        "defaults:\n  - override /problem: mine\n  - override /optimizer: hod\n"
        "budget: 150\nprogress: false\n"
        "hydra:\n  mode: MULTIRUN\n  sweeper:\n    params:\n      seed: 0,1\n"
    )
    return d


def test_a_user_config_dir_is_checked_and_composed(user_conf):
    d = str(user_conf)
    assert check_arguments(["--config-dir", d, "experiment=mine"]) == ["--config-dir", d, "+experiment=mine"]
    check_arguments(["--config-dir", d, "problem=mine", "problem.dim=5", "optimizer=pso"])
    check_arguments(["-m", f"hydra.searchpath=[file://{d}]", "problem=mine,sphere", "problem.rotate=true"])
    with pytest.raises(MetaoptError, match=r"problem 'sphere' has no parameter 'dimm'\. Did you mean dim"):
        check_arguments(["--config-dir", d, "experiment=mine", "problem.dimm=2"])
    with pytest.raises(MetaoptError, match=r"unknown problem 'mien'\. Did you mean mine"):
        check_arguments(["-cd", d, "problem=mien"])
    with pytest.raises(MetaoptError, match="unknown problem 'mine'"):
        check_arguments(["problem=mine"])  # without the directory
    with pytest.raises(MetaoptError, match="--config-dir nowhere: no such directory"):
        check_arguments(["--config-dir", "nowhere", "problem=sphere"])


def test_help_lists_a_user_config_dirs_options(user_conf, capsys, monkeypatch):
    text = cli(capsys, monkeypatch, "--help", "--config-dir", str(user_conf))
    assert "mine" in text.split("experiment:")[1].split("\n")[0]
    assert str(user_conf) in text


def test_a_user_problem_runs_from_a_config_dir_and_leaves_no_empty_log(user_conf, tmp_path):
    out = tmp_path / "run"
    p = run_cli("--config-dir", str(user_conf), "problem=mine", "budget=100", f"hydra.run.dir={out}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    record = json.loads((out / "result.json").read_text())
    assert record["config"]["problem"] == {**record["config"]["problem"], "name": "sphere", "dim": 3}
    assert not list(out.glob("*.log"))  # nothing was logged: no empty log file
    assert yaml.safe_load((out / ".hydra" / "hydra.yaml").read_text())["hydra"]["job"]["name"] == "metaopt"


def test_a_user_sweep_experiment_runs_without_dash_m(user_conf, tmp_path):
    sweep = tmp_path / "sweep"
    args = ["--config-dir", str(user_conf), "experiment=mine", "hydra/launcher=basic", "~hydra/callbacks"]
    p = run_cli(*args, f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    records = [json.loads(r.read_text()) for r in sorted(sweep.glob("*/result.json"))]
    assert [r["config"]["seed"] for r in records] == [0, 1]
    assert {(r["config"]["problem"]["dim"], r["config"]["optimizer"]["name"]) for r in records} == {(3, "hod")}
