"""What a newcomer meets first: ``list`` names what the README uses, Hydra's help tells the truth about
``--version``, a sweep with ``--cfg`` is one line, a missing extra is named, the gyroscope run says both verdicts."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, run_cli
from metaopt.cli import main
from metaopt.cli.help import fix_hydra_help, list_plugins


def test_list_shows_the_config_variants_and_the_experiments() -> None:
    text = list_plugins()
    for name in ("imu_accel_tri9", "imu_gyro_gravity", "imu_gyro_gravity_bias", "imu_gyro_gsens"):
        assert f"\n  {name} " in text, name
    assert "experiments (prepared sweeps, experiment=NAME):" in text
    assert "\n  paper_tables " in text and "\n  standard_suite " in text
    assert "paper_cell" not in text  # an internal group, not an experiment to run


def test_hydra_help_says_version_is_metaopts() -> None:
    hydra = '--version : Show Hydra\'s version and exit\n    eval "$(python /x/metaopt/__main__.py -sc install=bash)"\n'
    fixed = fix_hydra_help(hydra)
    assert "Show metaopt's version" in fixed and "Hydra's version" not in fixed and "__main__.py" not in fixed


def test_a_sweep_with_cfg_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["-m", "problem=sphere", "optimizer=pso,hod", "--cfg", "hydra"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1, err
    assert "--cfg shows one job, not a sweep: leave out -m" in err


def test_slurm_without_its_extra_is_one_line_naming_it(tmp_path: Path) -> None:
    # hydra-submitit-launcher and submitit made unimportable, as in a light install
    blocker = tmp_path / "light.py"
    blocker.write_text(
        "import sys\nsys.modules['hydra_plugins.hydra_submitit_launcher'] = None\nsys.modules['submitit'] = None\n"
        "from metaopt.cli import main\nsys.argv[0] = 'metaopt'\nmain()\n"
    )
    args = ["-m", "hydra/launcher=slurm", "problem=sphere", "optimizer=pso", "seed=1,2", "budget=50"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    p = subprocess.run([sys.executable, str(blocker), *args], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert p.returncode == 2 and p.stdout == "", p.stdout + p.stderr
    assert p.stderr == "error: hydra/launcher=slurm needs the slurm extra: pip install 'metaopt[slurm]'\n", p.stderr


@pytest.mark.slow
def test_the_gyro_run_prints_both_verdicts_into_a_directory_named_after_the_variant(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    p = run_cli("problem=imu_gyro_gravity", "optimizer=lm", cwd=tmp_path, env=env)
    assert p.returncode == 0, p.stderr
    head = p.stdout.splitlines()[:2]
    assert head[0].startswith("verdict    gyroscope: ") and head[1].startswith("verdict    accelerometer: "), head
    (run_dir,) = (tmp_path / "outputs").iterdir()
    assert run_dir.name.endswith("_imu_gyro_gravity_lm_s0"), run_dir.name
