"""Per-setting tables: fixed budget, fixed target, timing (tidy DataFrames, one row per group).

Input is :attr:`metaopt.analysis.load.Results.runs` (one row per job). Failed jobs are never
dropped silently: every table has a ``failed`` column. In the fixed-budget statistics only
successful runs enter (``runs`` counts them); in the fixed-target view a failed job is an
unsuccessful run (it reached no target), its evaluations counted where known.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, cast

import numpy as np
import pandas as pd

from metaopt.analysis import metrics
from metaopt.analysis.metrics import DEFAULT_FRACTIONS, DEFAULT_TARGETS

GROUP = ["setting", "optimizer"]


def _setting_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """``setting -> problem, dim, instance`` (first row of each setting)."""
    return runs.groupby("setting", sort=True)[["problem", "dim", "instance"]].first()


def errors_at_fractions(runs: pd.DataFrame, fractions: Sequence[float] = DEFAULT_FRACTIONS) -> np.ndarray:
    """Error of each run ``(n_runs, k)`` at the given fractions of its own budget (``nan`` for failed jobs)."""
    out = np.full((len(runs), len(fractions)), np.nan)
    for i, (hist, budget, n_evals, err, status) in enumerate(
        zip(runs["history"], runs["budget"], runs["n_evals"], runs["error"], runs["status"], strict=True)
    ):
        if status != "ok":
            continue
        b = int(budget) if pd.notna(budget) else (int(n_evals) if pd.notna(n_evals) else len(hist))
        if len(hist):
            out[i] = metrics.error_at(hist, metrics.checkpoints(max(b, 1), fractions))
        elif err is not None and pd.notna(err):  # no history stored: only the final value is known
            out[i, [j for j, p in enumerate(fractions) if p == 1.0]] = float(err)
    return out


def fixed_budget_table(runs: pd.DataFrame, fractions: Sequence[float] = DEFAULT_FRACTIONS) -> pd.DataFrame:
    """Best / worst / mean / median / std of the error over seeds at each budget fraction.

    One row per (setting, optimizer, fraction), with the evaluation count of that checkpoint,
    ``runs`` (successful jobs) and ``failed``. This is the layout of the HOD paper's tables.
    """
    errs = errors_at_fractions(runs, fractions)
    rows = []
    for key, positions in runs.groupby(GROUP, sort=True).indices.items():
        setting, opt = cast(tuple[str, str], key)
        idx = np.asarray(positions, dtype=np.intp)
        g = runs.iloc[idx]
        ok = (g["status"] == "ok").to_numpy()
        budget = g["budget"].dropna()
        b = int(budget.max()) if len(budget) else None
        evals = metrics.checkpoints(b, fractions) if b else [None] * len(fractions)
        for j, p in enumerate(fractions):
            s = metrics.summary(errs[idx[ok], j])
            rows.append(
                {"setting": setting, "optimizer": opt, "fraction": p, "evaluations": evals[j], **s}
                | {"runs": int(ok.sum()), "failed": int((~ok).sum())}
            )
    return _with_setting(pd.DataFrame(rows), runs)


def fixed_target_table(runs: pd.DataFrame, targets: Sequence[float] = DEFAULT_TARGETS) -> pd.DataFrame:
    """Successes, success rate and ERT to each target error, per (setting, optimizer, target)."""
    tg = np.asarray(targets, dtype=float)
    rows = []
    for (setting, opt), g in runs.groupby(GROUP, sort=True):
        rt = np.stack([metrics.runtimes(h, tg) for h in g["history"]]) if len(g) else np.empty((0, tg.size))
        n_evals = g["n_evals"].astype("Float64").fillna(0).to_numpy(dtype=float)
        failed = int((g["status"] != "ok").sum())
        for j, t in enumerate(tg):
            rows.append(
                {
                    "setting": setting,
                    "optimizer": opt,
                    "target": float(t),
                    "successes": int(np.isfinite(rt[:, j]).sum()),
                    "runs": len(g),
                    "failed": failed,
                    "success_rate": metrics.success_rate(rt[:, j]),
                    "ert": metrics.ert(rt[:, j], n_evals),
                }
            )
    return _with_setting(pd.DataFrame(rows), runs)


def runtimes_matrix(runs: pd.DataFrame, targets: Sequence[float] = DEFAULT_TARGETS) -> np.ndarray:
    """Runtime of every job to every target ``(n_runs, n_targets)`` (``inf`` if not reached or failed)."""
    tg = np.asarray(targets, dtype=float)
    if len(runs) == 0:
        return np.empty((0, tg.size))
    return np.stack([metrics.runtimes(h, tg) for h in runs["history"]])


def timing_table(runs: pd.DataFrame, by: Sequence[str] = ("setting", "optimizer")) -> pd.DataFrame:
    """Median wall time (s), evaluation time (s), optimiser overhead per evaluation (us) and evaluations/s.

    Over successful jobs, grouped by ``by`` (default per setting and optimiser; ``("optimizer",)``
    for one line per optimiser over all settings).
    """
    ok = runs[runs["status"] == "ok"].copy()
    ok["overhead_us_per_eval"] = (ok["wall_time"] - ok["eval_time"]) / ok["n_evals"].astype(float) * 1e6
    agg = ok.groupby(list(by), sort=True).agg(
        runs=("status", "size"),
        wall_time_s=("wall_time", "median"),
        eval_time_s=("eval_time", "median"),
        overhead_us_per_eval=("overhead_us_per_eval", "median"),
        evals_per_s=("evals_per_s", "median"),
    )
    failed = (runs["status"] != "ok").groupby([runs[c] for c in by]).sum().rename("failed")
    out = agg.join(failed, how="outer").reset_index()
    out["runs"] = out["runs"].fillna(0).astype(int)
    out["failed"] = out["failed"].fillna(0).astype(int)
    return out


def run_scores(runs: pd.DataFrame, floor: float | None = None) -> pd.Series:
    """Final error of every job, ``+inf`` for failed jobs (they found nothing), indexed like ``runs``.

    With ``floor`` (e.g. :data:`~metaopt.analysis.ranking.TIE_FLOOR` = 1e-8) errors below it are
    raised to it, so they tie: the precision floor. Only where ``f_opt`` is known: a raw
    objective value ``f`` has no natural zero.
    """
    err = pd.to_numeric(runs["error"], errors="coerce").astype(float)
    if floor is not None and floor > 0:
        known = runs["f_opt"].notna().to_numpy() if "f_opt" in runs else np.ones(len(runs), dtype=bool)
        err = err.where(~(known & (err < floor).to_numpy()), float(floor))
    return err.where(runs["status"] == "ok", np.inf).fillna(np.inf)


def final_error_matrix(
    runs: pd.DataFrame, stat: Literal["median", "mean"] = "median", floor: float | None = None
) -> pd.DataFrame:
    """Settings x optimisers matrix of ``stat`` (``median`` or ``mean``) of the final error over seeds.

    Failed jobs count as ``+inf`` error, so an optimiser that fails on a setting ranks last there;
    ``nan`` means the optimiser was not run on that setting. ``floor``: see :func:`run_scores`.
    """
    scored = runs.assign(score=run_scores(runs, floor))
    return scored.pivot_table(index="setting", columns="optimizer", values="score", aggfunc=stat, sort=True)


def _with_setting(df: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    if df.empty:
        return df
    meta = _setting_columns(runs)
    df = df.join(meta, on="setting")
    first = ["setting", "problem", "dim", "instance", "optimizer"]
    return df[first + [c for c in df.columns if c not in first]]


__all__ = [
    "errors_at_fractions",
    "final_error_matrix",
    "fixed_budget_table",
    "fixed_target_table",
    "run_scores",
    "runtimes_matrix",
    "timing_table",
]
