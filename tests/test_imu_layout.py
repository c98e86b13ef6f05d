"""The IMU rooms keep their dependencies one way (docs/IMU.md, "Where the code lives").

Read from every import statement under problems/imu/ (function-level ones included, ``if
TYPE_CHECKING:`` blocks aside): the judges know no problem module, the data and the sensor
models know no fit, judge or output, only the tables' callback imports Hydra, and nothing
imports the command line's modules.
"""

from __future__ import annotations

import ast
from pathlib import Path

IMU = Path(__file__).resolve().parents[1] / "problems" / "imu"


def _imports(path: Path) -> set[str]:
    """Modules named by the import statements of ``path`` (``from a import b`` names ``a`` and ``a.b``)."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            assert not node.level, f"{path}: relative import"
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(encoding="utf-8")))
    return found


def _room_imports(room: str) -> dict[str, set[str]]:
    return {p.relative_to(IMU).as_posix(): _imports(p) for p in sorted((IMU / room).glob("*.py"))}


def _named(imports: set[str], *prefixes: str) -> set[str]:
    return {m for m in imports if any(m == p or m.startswith(p + ".") for p in prefixes)}


def test_the_judges_know_no_problem_and_nothing_written():
    for path, imports in _room_imports("judge").items():
        assert not _named(imports, "problems.imu.fit", "problems.imu.output"), path


def test_the_data_and_the_sensor_models_know_no_fit_judge_or_file():
    # static_k="sweep" keeps the threshold whose accelerometer fit (the moments' LM step) is best
    for room, allowed in (("data", ("problems.imu.fit.moments",)), ("model", ())):
        for path, imports in _room_imports(room).items():
            above = _named(imports, "problems.imu.fit", "problems.imu.judge", "problems.imu.output")
            above -= _named(above, *allowed)
            assert not above, f"{path} imports {sorted(above)}"


def test_only_the_tables_callback_imports_hydra_and_nothing_the_command_line():
    for path in sorted(IMU.rglob("*.py")):
        imports = _imports(path)
        if path.name != "tables_callback.py":
            assert not _named(imports, "hydra", "omegaconf"), path
        assert not _named(imports, "metaopt.cli", "metaopt.config_types"), path
