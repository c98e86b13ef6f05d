"""A plugin author's first steps, as a new user takes them: ``new-optimizer`` writes a plugin, ``check`` says
what passed (and what failed, once the plugin breaks a rule)."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from conftest import REPO
from metaopt.cli.plugin import new_optimizer
from metaopt.errors import MetaoptError
from metaopt.testing import OPTIMIZER_CHECKS, check_optimizer


def _metaopt(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-m", "metaopt", *args], cwd=cwd, capture_output=True, text=True, timeout=120, env=env
    )


def test_the_template_passes_check_and_a_broken_rule_is_named(tmp_path: Path) -> None:
    made = _metaopt("new-optimizer", "my_search", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    plugin = tmp_path / "my_search"
    assert "python -m metaopt check my_search:MySearch" in made.stdout
    # the documented registration: the entry point of pyproject.toml names the class the file defines
    project = tomllib.loads((plugin / "pyproject.toml").read_text())
    assert project["project"]["entry-points"]["metaopt.optimizers"] == {"my_search": "my_search:MySearch"}
    assert "class MySearch(Optimizer)" in (plugin / "my_search.py").read_text()

    ok = _metaopt("check", "my_search:MySearch", cwd=plugin)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert ok.stdout.count("passed  check_") == len(OPTIMIZER_CHECKS), ok.stdout
    assert f"all {len(OPTIMIZER_CHECKS)} checks passed: my_search:MySearch conforms" in ok.stdout

    # a newcomer's classic mistake: numpy's global generator instead of self.rng
    source = plugin / "my_search.py"
    source.write_text(source.read_text().replace("self.rng.standard_normal(", "np.random.standard_normal("))
    bad = _metaopt("check", "my_search:MySearch", cwd=plugin)
    assert bad.returncode == 1 and "Traceback" not in bad.stderr, bad.stdout + bad.stderr
    assert "FAILED  check_same_seed_same_result" in bad.stdout, bad.stdout
    assert "checks passed before this one" in bad.stdout


def test_check_names_what_it_cannot_check(tmp_path: Path) -> None:
    p = _metaopt("check", "no_such_module:X", cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0 and "cannot import no_such_module" in p.stderr


def test_new_optimizer_refuses_a_bad_name_or_an_existing_directory(tmp_path: Path) -> None:
    with pytest.raises(MetaoptError, match="lowercase Python identifier"):
        new_optimizer("My-Opt", tmp_path)
    new_optimizer("mine", tmp_path)
    with pytest.raises(MetaoptError, match="already exists"):
        new_optimizer("mine", tmp_path)


def test_check_optimizer_returns_what_passed() -> None:
    from metaopt.optimizers.random_search import RandomSearch

    passed = check_optimizer(RandomSearch())
    assert [line.split(":")[0] for line in passed] == [f"passed  {c.__name__}" for c in OPTIMIZER_CHECKS]
