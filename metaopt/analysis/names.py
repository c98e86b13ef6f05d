"""Readable names of benchmark settings and function groups, for titles, legends and tables.

A setting id such as ``rastrigin-d10-i1`` becomes ``"Rastrigin, 10-D, shifted, instance 1"``;
the problem configuration (shift, rotation, CEC function number) is read from the
``config`` of the setting's first ``result.json`` (the ``path`` column of the runs table),
falling back to the id's own fields when that file cannot be read.

Function groups (for the per-group runtime ECDFs, as COCO groups BBOB functions): the CEC-2013
suite's own groups (F1-F5 unimodal, F6-F20 multimodal, F21-F28 composition), COCO's five groups of
the bbob suite (:data:`metaopt.analysis.bbob.BBOB_GROUPS`) and, for the
standard functions of :mod:`problems.functions`, unimodal (sphere, ellipsoid, bent cigar,
rosenbrock) and multimodal (the others). Problems outside these have no group.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

PROBLEM_NAMES = {
    "sphere": "Sphere",
    "ellipsoid": "Ellipsoid",
    "bent_cigar": "Bent cigar",
    "rastrigin": "Rastrigin",
    "rosenbrock": "Rosenbrock",
    "ackley": "Ackley",
    "griewank": "Griewank",
    "schwefel": "Schwefel",
    "styblinski_tang": "Styblinski-Tang",
    "cec2013": "CEC-2013",
    "bbob": "BBOB",
    "imu_accel": "IMU accelerometer calibration",
    "imu_gyro": "IMU gyroscope calibration",
}
"""Readable problem names; others are title-cased from the registry name."""

STANDARD_GROUPS = {
    "sphere": "unimodal",
    "ellipsoid": "unimodal",
    "bent_cigar": "unimodal",
    "rosenbrock": "unimodal",
    "rastrigin": "multimodal",
    "ackley": "multimodal",
    "griewank": "multimodal",
    "schwefel": "multimodal",
    "styblinski_tang": "multimodal",
}
"""Function group of each standard function."""

# problems of problems.functions: shift defaults to True, rotate to False
_SHIFTABLE = set(STANDARD_GROUPS)


def problem_name(problem: str) -> str:
    return PROBLEM_NAMES.get(problem, problem.replace("_", " ").capitalize())


def cec2013_group(function: int) -> str:
    return "unimodal" if function <= 5 else "multimodal" if function <= 20 else "composition"


_INSTANCE_KEYS = ("shift", "rotate", "function")
"""Keys of ``problem_info`` that say which instance was run, when the config leaves them at defaults."""


def read_problem_config(path: object) -> dict[str, Any]:
    """``config.problem`` of the ``result.json`` at ``path`` over its ``problem_info``'s instance keys.

    ``{}`` when the file cannot be read.
    """
    try:
        raw = json.loads(Path(str(path)).read_text(encoding="utf-8"))
        info = raw.get("problem_info") or {}
        cfg = (raw.get("config") or {}).get("problem") or {}
        base = {k: info[k] for k in _INSTANCE_KEYS if isinstance(info, Mapping) and k in info}
        return base | dict(cfg) if isinstance(cfg, Mapping) else base
    except (OSError, ValueError, AttributeError, TypeError):
        return {}


def setting_title(problem: str, dim: object, instance: object, cfg: Mapping[str, Any]) -> str:
    """``"Rastrigin, 10-D, shifted, instance 1"`` (CEC-2013: ``"CEC-2013 F5, 10-D"``)."""
    parts = [problem_name(problem)]
    if problem == "cec2013" and cfg.get("function") is not None:
        parts = [f"CEC-2013 F{cfg['function']}"]
    if problem == "bbob" and cfg.get("function") is not None:
        parts = [f"BBOB f{cfg['function']}"]
    if _known(dim):
        parts.append(f"{int(str(dim))}-D")
    if problem in _SHIFTABLE:
        shift, rotate = cfg.get("shift", True), cfg.get("rotate", False)
        parts.append(("shifted" if shift else "unshifted") + (", rotated" if rotate else ""))
    if _known(instance):
        parts.append(f"instance {int(str(instance))}")
    return ", ".join(parts)


def function_group(problem: str, cfg: Mapping[str, Any]) -> str | None:
    """The setting's function group, ``None`` when its suite has none."""
    if problem == "cec2013" and isinstance(cfg.get("function"), int):
        return cec2013_group(int(cfg["function"]))
    if problem == "bbob" and isinstance(cfg.get("function"), int) and 1 <= cfg["function"] <= 24:
        from metaopt.analysis.bbob import bbob_group

        return bbob_group(int(cfg["function"]))
    return STANDARD_GROUPS.get(problem)


def function_key(problem: str, cfg: Mapping[str, Any]) -> str:
    """The function of a setting without its dimension and instance (IOHprofiler's 'function')."""
    extra = {k: v for k, v in cfg.items() if k not in ("name", "dim", "instance", "_target_")}
    if problem == "cec2013" and "function" in extra:
        return f"cec2013_f{extra.pop('function')}" + "".join(
            f"_{k}={v}" for k, v in sorted(extra.items()) if k not in ("vectorised",)
        )
    if problem == "bbob" and "function" in extra:
        return f"bbob_f{extra['function']}"
    if problem in _SHIFTABLE:
        tags = [] if extra.get("shift", True) else ["unshifted"]
        tags += ["rotated"] if extra.get("rotate", False) else []
        return "_".join([problem, *tags])
    return problem


def _known(v: object) -> bool:
    return v is not None and not pd.isna(v)


def setting_info(runs: pd.DataFrame) -> pd.DataFrame:
    """Per setting (index): ``title``, ``group`` (or ``None``), ``function`` key, ``problem``, ``dim``, ``instance``."""
    rows = {}
    for setting, g in runs.groupby("setting", sort=True):
        first = g.iloc[0]
        cfg: dict[str, Any] = {}
        for p in g["path"] if "path" in g else ():  # the first readable result.json of the setting
            cfg = read_problem_config(p)
            if cfg:
                break
        problem = str(first["problem"])
        title = setting_title(problem, first["dim"], first["instance"], cfg)
        budgets = pd.to_numeric(g["budget"], errors="coerce").dropna().unique()
        if len(budgets) == 1 and f"-b{int(budgets[0])}" in str(setting):  # a budget sweep: say which
            title += f", budget {int(budgets[0])}"
        rows[str(setting)] = {
            "title": title,
            "group": function_group(problem, cfg),
            "function": function_key(problem, cfg),
            "problem": problem,
            "dim": first["dim"],
            "instance": first["instance"],
        }
    return pd.DataFrame.from_dict(rows, orient="index")


__all__ = [
    "PROBLEM_NAMES",
    "STANDARD_GROUPS",
    "function_group",
    "function_key",
    "problem_name",
    "read_problem_config",
    "setting_info",
    "setting_title",
]
