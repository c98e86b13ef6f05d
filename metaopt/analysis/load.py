"""Collect the ``result.json`` files of one or several sweeps into one tidy table.

Every job of a sweep writes ``result.json`` (a :class:`metaopt.record.RunRecord`, read back
here through :meth:`RunRecord.load <metaopt.record.RunRecord.load>`). This module turns them into a
:class:`pandas.DataFrame` with one row per job and the best-so-far *error* history of each
run kept beside it (``error = f - f_opt``; the raw ``f`` when ``f_opt`` is unknown, so the
analysis still runs on problems such as the IMU calibrations).

A benchmark *setting* is one problem instance: ``(problem, dim, instance)`` plus any other
problem configuration key that varies between the loaded jobs (e.g. ``rotate``). An optimiser
is labelled by its registry name, plus the hyperparameters that vary between loaded jobs of
that name, so a hyperparameter sweep is not mistaken for duplicate jobs.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from metaopt.analysis.files import find_result_files
from metaopt.errors import MetaoptError
from metaopt.record import RESULT_FILE, RunRecord

COLUMNS = (
    "setting",
    "problem",
    "dim",
    "instance",
    "optimizer",
    "seed",
    "budget",
    "status",
    "message",
    "f",
    "f_opt",
    "error",
    "n_evals",
    "n_iterations",
    "wall_time",
    "eval_time",
    "evals_per_s",
    "stop_reason",
    "path",
    "mtime",
    "history",
)
"""Columns of :attr:`Results.runs`; ``history`` holds one ``(n_evals,)`` float array per job
(best-so-far error after each evaluation, ``inf`` before the first finite value; empty for
failed jobs)."""

# keys of config.problem / config.optimizer that never distinguish settings or variants
_PROBLEM_ID_KEYS = ("name", "dim", "instance")
_IGNORED_CONFIG_KEYS = ("name", "_target_")
# top-level config keys that are not run options distinguishing optimiser variants
_NOT_RUN_OPTIONS = ("problem", "optimizer", "seed", "budget", "progress", "job_timeout", "hydra")


@dataclass
class Results:
    """The loaded jobs and what loading noticed.

    Attributes
    ----------
    runs : DataFrame
        One row per job (columns :data:`COLUMNS`), duplicates removed.
    notes : list of str
        Human-readable remarks: duplicates dropped, unreadable files skipped.
    """

    runs: pd.DataFrame
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> pd.DataFrame:
        """Only the successful jobs."""
        return self.runs[self.runs["status"] == "ok"]


def load_results(dirs: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> Results:
    """Load every ``result.json`` under ``dirs`` into a :class:`Results`.

    Failed jobs are kept (``status == "failed"``, their ``message`` says why). When the same
    job (optimiser label, setting, seed) appears more than once, a successful run is kept before a
    failed one, then the newest file (by modification time), and a note says which were dropped.
    """
    dir_list = [dirs] if isinstance(dirs, str | os.PathLike) else list(dirs)
    notes: list[str] = []
    records: list[dict[str, Any]] = []
    for path in find_result_files(dir_list):
        try:
            run = RunRecord.load(path)
        except MetaoptError as exc:
            notes.append(f"skipped unreadable {exc}")
            continue
        records.append(_record(run, path))
    if not records:
        raise MetaoptError(f"none of the {RESULT_FILE} files under {', '.join(map(str, dir_list))} could be read")
    _label(records)
    runs = pd.DataFrame.from_records(records, columns=[*COLUMNS, "_problem_cfg", "_optimizer_cfg"])
    runs = runs.drop(columns=["_problem_cfg", "_optimizer_cfg"])
    for c in ("dim", "instance", "seed", "budget", "n_evals", "n_iterations"):
        runs[c] = runs[c].astype("Int64")
    runs, dup_notes = _drop_duplicates(runs)
    notes.extend(dup_notes)
    runs = runs.sort_values(["setting", "optimizer", "seed"], na_position="last", kind="stable").reset_index(drop=True)
    return Results(runs=runs, notes=notes)


def _record(run: RunRecord, path: Path) -> dict[str, Any]:
    """One job's row (before labelling); failed jobs carry only what their config says."""
    config = run.config
    pcfg = dict(config.get("problem") or {}) if isinstance(config.get("problem"), Mapping) else {}
    ocfg = dict(config.get("optimizer") or {}) if isinstance(config.get("optimizer"), Mapping) else {}
    info = run.problem_info or {}
    res = run.result
    f_opt = _float(res.f_opt if res is not None else info.get("f_opt"))
    f = None if res is None else float(res.f)  # inf for an ok run that never saw a finite value
    history = np.asarray(res.history, dtype=float) if res is not None else np.empty(0)
    err_hist = history - f_opt if f_opt is not None else history
    error = None if f is None else (f - f_opt if f_opt is not None else f)
    n_evals = None if res is None else res.n_evals
    wall = None if res is None else res.wall_time
    dim = info.get("dim", pcfg.get("dim"))
    return {
        "problem": str(run.problem or info.get("name") or "?"),
        "dim": _int(dim),
        "instance": _int(pcfg.get("instance")),
        "optimizer": str(run.optimizer or "?"),
        "seed": run.seed,
        "budget": run.budget,
        "status": run.status,
        "message": run.message,
        "f": f,
        "f_opt": f_opt,
        "error": error,
        "n_evals": n_evals,
        "n_iterations": None if res is None else res.n_iterations,
        "wall_time": wall,
        "eval_time": None if res is None else res.eval_time,
        "evals_per_s": n_evals / wall if n_evals and wall else None,
        "stop_reason": None if res is None else res.stop_reason,
        "path": str(path),
        "mtime": path.stat().st_mtime,
        "history": err_hist,
        "_problem_cfg": {k: v for k, v in pcfg.items() if k not in _PROBLEM_ID_KEYS and k not in _IGNORED_CONFIG_KEYS},
        # what the user swept: the optimiser's keyword arguments plus run options such as polish or space
        "_optimizer_cfg": (
            {k: v for k, v in ocfg.items() if k not in _IGNORED_CONFIG_KEYS} or dict(run.optimizer_params or {})
        )
        | {k: v for k, v in config.items() if k not in _NOT_RUN_OPTIONS},
    }


def _fill_dims(records: list[dict[str, Any]]) -> None:
    """Failed jobs carry no ``problem_info``: take the dimension from ok jobs of the same configuration."""
    known: dict[str, set[int]] = {}
    for r in records:
        if r["dim"] is not None:
            known.setdefault(_problem_key(r), set()).add(r["dim"])
    for r in records:
        dims = known.get(_problem_key(r), set())
        if r["dim"] is None and len(dims) == 1:
            r["dim"] = next(iter(dims))


def _problem_key(r: dict[str, Any]) -> str:
    return json.dumps([r["problem"], r["instance"], r["_problem_cfg"]], sort_keys=True, default=str)


def _label(records: list[dict[str, Any]]) -> None:
    """Fill ``setting`` and the optimiser label, naming only the configuration keys that vary.

    Keys are compared over the jobs of the same problem (resp. optimiser) name; the budget
    joins the setting when it varies, so a budget sweep is not mistaken for duplicates.
    """
    _fill_dims(records)
    for group in _by(records, "optimizer").values():
        varying = _varying_keys([r["_optimizer_cfg"] for r in group])
        for r in group:
            extra = ",".join(f"{k}={_short(r['_optimizer_cfg'].get(k, '?'))}" for k in varying)
            r["optimizer"] = f"{r['optimizer']}({extra})" if extra else r["optimizer"]
    for group in _by(records, "problem").values():
        varying = _varying_keys([r["_problem_cfg"] for r in group])
        budget_varies = len({r["budget"] for r in group}) > 1
        for r in group:
            parts = [r["problem"]]
            parts += [f"d{r['dim']}"] if r["dim"] is not None else []
            parts += [f"i{r['instance']}"] if r["instance"] is not None else []
            parts += [f"b{r['budget']}"] if budget_varies else []
            extra = ",".join(f"{k}={_short(r['_problem_cfg'].get(k, '?'))}" for k in varying)
            r["setting"] = "-".join(parts) + (f"({extra})" if extra else "")


def _by(records: list[dict[str, Any]], key: str) -> dict[str, list[dict[str, Any]]]:
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault(r[key], []).append(r)
    return groups


def _varying_keys(cfgs: list[dict[str, Any]]) -> list[str]:
    """Keys with more than one value among the configs that have them (a missing key is unknown, not a value)."""
    keys = sorted({k for c in cfgs for k in c})
    return [k for k in keys if len({json.dumps(c[k], sort_keys=True, default=str) for c in cfgs if k in c}) > 1]


def _short(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _drop_duplicates(runs: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    key = ["optimizer", "setting", "seed"]
    # a successful run before a failed one, then the newest: a later failure does not hide a good result
    ranked = runs.assign(_failed=runs["status"] != "ok")
    newest_first = ranked.sort_values(["_failed", "mtime"], ascending=[True, False], kind="stable").drop(
        columns="_failed"
    )
    dup = newest_first.duplicated(subset=key, keep="first")
    notes = []
    if dup.any():
        kept = newest_first[~dup].set_index(key)["path"]
        for _, row in newest_first[dup].iterrows():
            k = (row["optimizer"], row["setting"], row["seed"])
            notes.append(
                f"duplicate job {row['optimizer']} on {row['setting']} seed {row['seed']}: "
                f"kept {kept.loc[k]} (a successful run before a failed one, then the newest), dropped {row['path']}"
            )
    return newest_first[~dup], notes


def _float(v: Any) -> float | None:
    try:
        return None if v is None else float(v)
    except (TypeError, ValueError):
        return None


def _int(v: Any) -> int | None:
    try:
        return None if v is None else int(v)
    except (TypeError, ValueError):
        return None


__all__ = ["COLUMNS", "RESULT_FILE", "Results", "find_result_files", "load_results"]
