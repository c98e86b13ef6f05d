"""The report's tuning section: what optuna optimised, and the trials ranked as the study ranks them.

A sweep of the tuning sweeper (``hydra/sweeper=metaopt_optuna``, hydra_plugins/metaopt_optuna) leaves
``optimization_results.yaml`` in its directory (the study's trials and its best trial, optuna's
``study.best_trial``) and a ``tuning.json`` per trial (:mod:`metaopt.tuning`: the score, its
definition, the trial's runs). This section ranks the trials by that score, the study's best first.
The report's other sections rank each trial's runs as an optimiser of its own (median error per
problem), which is not what was tuned: the section says so.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from metaopt.analysis.markdown import markdown_table
from metaopt.errors import MetaoptError
from metaopt.tuning import read_trial

RESULTS_FILE = "optimization_results.yaml"  # written by hydra_plugins/metaopt_optuna after every batch


@dataclass(frozen=True)
class TuningSummary:
    """One study's trials, ranked: ``table`` has one row per trial (``rank``, ``trial``, ``score``,
    ``state``, a column per tuned parameter, ``runs``, ``dir``), the study's best trial first."""

    sweep_dir: Path
    study_name: str
    storage: str
    direction: str
    definition: str
    best_trial: int | None
    table: pd.DataFrame


def _read(path: Path) -> dict[str, Any] | None:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("trials"), list) else None


def _trial_record(sweep: Path, rel: Any) -> dict[str, Any] | None:
    if not rel:
        return None
    try:
        return read_trial(sweep / str(rel))
    except MetaoptError:
        return None


def tuning_summary(sweep_dir: str | os.PathLike[str]) -> TuningSummary | None:
    """The study of ``sweep_dir`` ranked (None when the directory holds no tuning study)."""
    sweep = Path(sweep_dir)
    data = _read(sweep / RESULTS_FILE)
    if data is None:
        return None
    direction = str(data.get("direction", "minimize"))
    best = data.get("best_trial")
    rows, definitions = [], []
    for t in data["trials"]:
        record = _trial_record(sweep, t.get("dir"))
        if record is not None and record.get("score_definition"):
            definitions.append(str(record["score_definition"]))
        row: dict[str, Any] = {"trial": int(t["number"]), "score": t.get("value"), "state": t.get("state")}
        row |= {str(k): v for k, v in (t.get("params") or {}).items()}
        n_runs = record.get("n_runs") if record else None
        n_failed = len(record.get("failed") or []) if record else None
        row["runs"] = "-" if n_runs is None else f"{n_runs - (n_failed or 0)}/{n_runs} ok"
        row["dir"] = t.get("dir") or "-"
        rows.append(row)
    sign = -1.0 if direction == "maximize" else 1.0

    def rank_key(r: dict[str, Any]) -> tuple[bool, bool, float, int]:
        # the study's best first (optuna's study.best_trial), then by score, ties by trial number; failed last
        value = r["score"]
        return (r["trial"] != best, value is None, sign * float(value or 0.0), int(r["trial"]))

    table = pd.DataFrame(sorted(rows, key=rank_key))
    if len(table):
        table.insert(0, "rank", range(1, len(table) + 1))
    return TuningSummary(
        sweep_dir=sweep,
        study_name=str(data.get("study_name", "")),
        storage=str(data.get("storage", "")),
        direction=direction,
        definition=definitions[0] if definitions else "the value each trial's job returned",
        best_trial=None if best is None else int(best),
        table=table,
    )


def tuning_summaries(dirs: Sequence[str | os.PathLike[str]]) -> list[TuningSummary]:
    return [s for s in (tuning_summary(d) for d in dirs) if s is not None]


def markdown(s: TuningSummary) -> list[str]:
    """The section's lines."""
    t = s.table
    n_ok = int((t["state"] == "complete").sum()) if len(t) else 0
    dashboard = f"`optuna-dashboard {s.storage}`" if s.storage.startswith("sqlite:") else "optuna-dashboard"
    best = (
        f"The first row is the study's best trial (optuna's `study.best_trial`, trial {s.best_trial})."
        if s.best_trial is not None
        else "No trial completed."
    )
    return [
        f"## Tuning study `{s.study_name}`",
        "",
        f"optuna {s.direction}d the trial score: {s.definition}. {len(t)} trials ({n_ok} complete, "
        f"{len(t) - n_ok} failed), ranked by that score. {best} The study is in `{s.storage}`; {dashboard} "
        "opens it. The sections below rank each trial's runs as an optimiser of its own (median error per "
        "problem): not what was tuned.",
        "",
        markdown_table(t) if len(t) else "No trial finished.",
        "",
    ]


__all__ = ["RESULTS_FILE", "TuningSummary", "markdown", "tuning_summaries", "tuning_summary"]
