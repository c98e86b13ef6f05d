"""IOHprofiler function ids are the function's own, not its place in one export: two exports load together."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from metaopt.analysis import export, load_results
from metaopt.analysis.export import function_id
from metaopt.job import run_job


def test_function_ids_are_fixed_per_function() -> None:
    assert function_id("sphere") == 1 and function_id("rastrigin") == 5
    assert function_id("sphere_unshifted") == 101 and function_id("rastrigin_unshifted_rotated") == 305
    assert function_id("cec2013_f3") == 1003
    other = function_id("my_plugin_problem")
    assert 10000 <= other < 100000 and function_id("my_plugin_problem") == other  # CRC-32: no per-process salt
    assert function_id("sphere_my_variant") not in (1, 101, 201, 301)  # not a built-in variant: hashed


def _runs(root: Path, problems: list[str]) -> pd.DataFrame:
    for i, problem in enumerate(problems):
        config = {"problem": {"name": problem, "dim": 2}, "optimizer": {"name": "random_search"}, "seed": 0}
        run_job({**config, "budget": 20, "progress": False}, root / str(i), brief=True)
    return load_results(root).runs


def test_two_exports_give_sphere_the_same_id(tmp_path: Path) -> None:
    a, _ = export.write_ioh(_runs(tmp_path / "one", ["sphere"]), tmp_path / "a")
    b, _ = export.write_ioh(_runs(tmp_path / "three", ["ackley", "bent_cigar", "sphere"]), tmp_path / "b")
    names_a = {p.name for p in a if p.suffix == ".json"}
    names_b = {p.name for p in b if p.suffix == ".json"}
    assert "IOHprofiler_f1_sphere.json" in names_a & names_b, (names_a, names_b)
