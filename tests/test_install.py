"""A plain (non-editable) ``pip install .`` into a fresh venv, used from an unrelated
directory, and a third-party plugin package found through its entry points."""

import json
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from conftest import REPO, run_cli

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A venv that sees the already-installed dependencies but has its own metaopt + plugin."""
    root = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(system_site_packages=True, with_pip=True).create(root / "env")
    python = str(root / "env" / "bin" / "python")
    # see the dependencies of the environment running the tests (itself maybe a venv, whose packages
    # system_site_packages would not show); the new venv's own site-packages still come first
    own = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    parents = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    Path(own, "_metaopt_test_parent_env.pth").write_text("\n".join(sorted(parents)) + "\n")
    for src in (REPO, REPO / "tests" / "plugin_example"):
        subprocess.run(
            [python, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", str(src)],
            check=True,
            cwd=root,
            capture_output=True,
            text=True,
            timeout=600,
        )
    work = root / "elsewhere"
    work.mkdir()
    return python, work


def test_non_editable_install_runs_from_another_directory(installed):
    python, work = installed
    where = subprocess.run(
        [python, "-c", "import metaopt; print(metaopt.__file__)"], cwd=work, capture_output=True, text=True, check=True
    ).stdout
    assert "site-packages" in where and str(REPO) not in where, where
    p = run_cli(
        "problem=rastrigin", "optimizer=pso", "budget=500", f"hydra.run.dir={work / 'run'}", cwd=work, python=python
    )
    assert p.returncode == 0, p.stderr
    record = json.loads((work / "run" / "result.json").read_text())
    assert record["n_evals"] == 500 and record["problem"] == "rastrigin"


def test_plugin_from_entry_points_is_listed_and_runs_without_yaml(installed):
    python, work = installed
    p = run_cli("list", cwd=work, python=python)
    assert p.returncode == 0 and "example_coordinate" in p.stdout and "example_quadratic" in p.stdout
    p = run_cli(
        "problem=example_quadratic",
        "optimizer=example_coordinate",
        "optimizer.step=0.5",
        "problem.dim=3",
        "budget=400",
        f"hydra.run.dir={work / 'plugin'}",
        cwd=work,
        python=python,
    )
    assert p.returncode == 0, p.stderr
    record = json.loads((work / "plugin" / "result.json").read_text())
    assert record["config"]["optimizer"] == {"name": "example_coordinate", "step": 0.5}
    assert record["f"] < 1e-3  # the plugin really optimised


def test_plugin_passes_the_shipped_conformance_suite(installed):
    python, work = installed
    code = (
        "from metaopt.testing import check_optimizer\n"
        "from metaopt_example_plugin import CoordinateSearch\n"
        "check_optimizer(CoordinateSearch()); print('conforms')"
    )
    p = subprocess.run([python, "-c", code], cwd=work, capture_output=True, text=True)
    assert "conforms" in p.stdout, p.stderr


def test_running_interpreter_is_supported():
    assert (3, 11) <= sys.version_info[:2] < (3, 14)
    assert Path(REPO / "conf" / "config.yaml").is_file()
