"""Tab completion from the cache, without Hydra on a TAB, and an uninstall that uninstalls (run by bash)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from conftest import REPO
from metaopt.cli.completion_cache import context, split_line, stem

GROUPS = {"problem", "optimizer", "experiment", "hydra/launcher"}


def test_the_cache_key_is_the_stem_and_the_choices_it_depends_on() -> None:
    assert split_line("python -m metaopt problem=imu_accel seed=3 problem.mo") == (
        ["problem=imu_accel", "seed=3"],
        "problem.mo",
    )
    assert split_line("metaopt optimizer=hod ") == (["optimizer=hod"], "")
    assert stem("problem.mo") == "problem." and stem("optimizer=ng_") == "optimizer=" and stem("pro") == ""
    words = ["problem=imu_accel", "optimizer=hod", "seed=3", "--config-dir", "mine"]
    assert context(words, GROUPS, "problem.") == ["problem=imu_accel", "--config-dir", "mine"]
    assert context(words, GROUPS, "optimizer=") == ["--config-dir", "mine"]
    assert context(words, GROUPS, "") == ["problem=imu_accel", "optimizer=hod", "--config-dir", "mine"]


def _bash(script: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["bash", "-c", script], cwd=cwd, capture_output=True, text=True, env=env, timeout=300)


def _complete(line: str) -> str:
    return (
        f'COMP_LINE="{line}"; COMP_POINT=${{#COMP_LINE}}\n'
        'read -ra COMP_WORDS <<< "$COMP_LINE"; COMP_CWORD=$(( ${#COMP_WORDS[@]} - 1 ))\n'
        'hydra_bash_completion; printf "%s\\n" "${COMPREPLY[@]}"\n'
    )


def test_install_answers_a_tab_without_hydra_and_uninstall_removes_the_rule(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env |= {"XDG_CACHE_HOME": str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    py = sys.executable
    installed = subprocess.run(
        [py, "-m", "metaopt", "-sc", "install=bash"], cwd=tmp_path, capture_output=True, text=True, env=env
    )
    assert installed.returncode == 0, installed.stderr
    (tmp_path / "install.sh").write_text(installed.stdout)
    # a TAB after install: from the cache, even with a Hydra that cannot be imported
    broken = tmp_path / "broken"
    (broken / "hydra").mkdir(parents=True)
    (broken / "hydra" / "__init__.py").write_text("raise ImportError('a TAB must not start Hydra')\n")
    no_hydra = env | {"PYTHONPATH": f"{broken}{os.pathsep}{REPO}"}
    tabs = _complete(f"{py} -m metaopt optimizer=ng_") + _complete(f"{py} -m metaopt problem=imu_accel problem.mo")
    p = _bash("source install.sh\n" + tabs, no_hydra, tmp_path)
    assert p.stdout.split() == [f"optimizer=ng_{s}" for s in ("cma", "de", "ngopt", "oneplusone", "pso")] + [
        "problem.model="
    ], p.stdout + p.stderr
    # uninstall, in the same shell: no rule left for python, no function
    p = _bash(
        f'source install.sh\neval "$({py} -m metaopt -sc uninstall=bash)"\n'
        "complete -p python && echo RULE LEFT\ntype hydra_bash_completion >/dev/null 2>&1 && echo FUNCTION LEFT\n"
        "echo uninstalled\n",
        env,
        tmp_path,
    )
    assert p.stdout.strip() == "uninstalled", p.stdout + p.stderr
