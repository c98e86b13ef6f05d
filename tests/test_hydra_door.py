"""metaopt/cli/hydra_door.py: every use of Hydra's non-public API behind one door, whose
assumptions hold on the Hydra installed here, and whose fallbacks run as Hydra itself would."""

from __future__ import annotations

import ast
import json
import os
from pathlib import Path

import pytest

from conftest import run_cli
from metaopt.cli import hydra_door

ROOT = Path(__file__).resolve().parents[1]
EVERY_FEATURE = ",".join(hydra_door._CHECKS)


def test_every_assumption_holds_on_the_installed_hydra() -> None:
    assert hydra_door.off() == {}, hydra_door.off()
    assert hydra_door.hydra_version().startswith("1.3.")


def test_no_hydra_internals_outside_the_door() -> None:
    """``hydra._internal`` is imported by one module of the package, and patched nowhere."""
    door = ROOT / "metaopt" / "cli" / "hydra_door.py"
    users = []
    for package in ("metaopt", "problems", "hydra_plugins"):
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    names = [node.module or ""]
                if any(n.startswith("hydra._internal") for n in names) and path != door:
                    users.append(str(path.relative_to(ROOT)))
    assert not users, f"hydra._internal imported outside {door.relative_to(ROOT)}: {users}"


def test_a_feature_whose_assumption_fails_is_off_with_one_notice(monkeypatch, capsys) -> None:
    def broken() -> None:
        raise LookupError("config_loader_impl.get_overrides_dirname")  # as on Hydra's main branch

    monkeypatch.setitem(hydra_door._CHECKS, "sweep_reuse", broken)
    monkeypatch.setattr(hydra_door, "_OFF", None)
    monkeypatch.setattr(hydra_door, "_TOLD", set())
    assert not hydra_door.available("sweep_reuse") and not hydra_door.available("sweep_reuse")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sweeping with Hydra's basic sweeper" in err[0] and "get_overrides_dirname" in err[0]
    assert hydra_door.available("app")  # the others stay on


def test_with_every_feature_off_a_run_and_a_sweep_still_work(tmp_path: Path) -> None:
    """What a Hydra that breaks every assumption gets: Hydra's own command line, composition and
    sweeper, a notice, the same files, exit 0."""
    env = {**os.environ, hydra_door.FORCE_OFF: EVERY_FEATURE}
    run = run_cli("problem=sphere", "optimizer=random_search", "budget=50", f"hydra.run.dir={tmp_path / 'run'}",
                  cwd=tmp_path, env=env)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "metaopt: with hydra-core" in run.stderr and "without metaopt's argument check" in run.stderr
    assert json.loads((tmp_path / "run" / "result.json").read_text())["status"] == "ok"
    env[hydra_door.FORCE_OFF] = "sweep_reuse,one_compose,repository,shared_store"
    sweep = run_cli("-m", "problem=sphere", "optimizer=random_search", "budget=50", "seed=0,1", "~hydra/callbacks",
                    f"hydra.sweep.dir={tmp_path / 'sweep'}", cwd=tmp_path, env=env)  # fmt: skip
    assert sweep.returncode == 0, sweep.stderr
    assert "sweeping with Hydra's basic sweeper" in sweep.stderr
    assert len(list((tmp_path / "sweep").glob("*/result.json"))) == 2
    overrides = (tmp_path / "sweep" / "multirun.yaml").read_text()
    assert "hydra/sweeper=metaopt" not in overrides  # the sweep kept Hydra's basic sweeper


def test_a_plain_run_is_composed_once(tmp_path: Path, monkeypatch) -> None:
    from metaopt.cli import main

    monkeypatch.chdir(tmp_path)
    before = hydra_door.COMPOSITIONS["run"]
    main(["problem=sphere", "optimizer=random_search", "budget=20", f"hydra.run.dir={tmp_path / 'run'}"])
    assert hydra_door.COMPOSITIONS["run"] - before == 1
    assert (tmp_path / "run" / "result.json").is_file()


@pytest.mark.parametrize("feature", ["repository", "shared_store"])
def test_the_argument_check_works_without_each_speed_feature(feature: str, monkeypatch) -> None:
    from metaopt.cli.check import check_command
    from metaopt.errors import MetaoptError

    monkeypatch.setattr(hydra_door, "_OFF", {feature: "off for this test"})
    monkeypatch.setattr(hydra_door, "_TOLD", {feature})
    assert check_command(["problem=imu_accel_tri9", "optimizer=lm"]).argv == ["problem=imu_accel_tri9", "optimizer=lm"]
    with pytest.raises(MetaoptError, match="Did you mean hod"):
        check_command(["optimizer=hdo"])


def test_the_versions_checked_are_the_bounds_installed_and_documented() -> None:
    """pyproject.toml allows exactly the hydra-core releases the door names, and the README says so."""
    import re

    text = (ROOT / "pyproject.toml").read_text()
    low, high = re.search(r'"hydra-core>=([\d.]+),<=([\d.]+)"', text).groups()  # type: ignore[union-attr]
    assert (low, high) == (hydra_door.CHECKED_WITH[0], hydra_door.CHECKED_WITH[-1])
    assert f"tested with hydra-core {low} to {high}" in " ".join((ROOT / "README.md").read_text().split())
    for plugin in ("hydra-joblib-launcher", "hydra-submitit-launcher"):
        assert re.search(rf'"{plugin}>=[\d.]+,<=[\d.]+"', text), f"{plugin} has no upper bound"
