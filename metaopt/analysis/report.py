"""Build the whole benchmark report (CSV, Markdown, optional LaTeX, PNG) from sweep directories.

``build_report(dirs, out)`` only reads the ``result.json`` files; nothing is re-run. It writes
``report.md`` (the tables stitched together, the figures linked, and which optimiser ranks
where), one CSV per table, the PNG figures, and with ``latex=True`` the main tables as ``.tex``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from metaopt.analysis import plots, ranking, tables
from metaopt.analysis.load import Results, load_results
from metaopt.analysis.markdown import fmt, markdown_table
from metaopt.analysis.metrics import DEFAULT_FRACTIONS, DEFAULT_TARGETS
from metaopt.errors import MetaoptError
from metaopt.result import write_atomic


@dataclass
class Report:
    """What :func:`build_report` wrote and found."""

    out: Path
    markdown: Path
    files: list[Path] = field(default_factory=list)
    mean_ranks: pd.Series | None = None
    notes: list[str] = field(default_factory=list)


def build_report(
    dirs: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str] | None = None,
    *,
    targets: Sequence[float] = DEFAULT_TARGETS,
    fractions: Sequence[float] = DEFAULT_FRACTIONS,
    latex: bool = False,
    alpha: float = 0.05,
) -> Report:
    """Load every ``result.json`` under ``dirs`` and write the report into ``out``.

    ``out`` defaults to ``<first dir>/report``. ``targets`` are target errors ``dF`` (fixed-target
    view), ``fractions`` the budget fractions of the fixed-budget tables.
    """
    dir_list = [dirs] if isinstance(dirs, str | os.PathLike) else list(dirs)
    if latex:
        _require_jinja2()
    results = load_results(dir_list)
    out_dir = Path(out) if out is not None else Path(dir_list[0]) / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(exist_ok=True)
    w = _Writer(out_dir)
    runs = results.runs
    notes = list(results.notes)

    # -- tables ---------------------------------------------------------------------------
    fb = tables.fixed_budget_table(runs, fractions)
    ft = tables.fixed_target_table(runs, targets)
    timing = tables.timing_table(runs)
    timing_opt = tables.timing_table(runs, by=("optimizer",))
    scores = tables.run_scores(runs)
    seed_rank = ranking.seed_ranks(runs, scores)
    med = tables.final_error_matrix(runs, "median")
    mean = tables.final_error_matrix(runs, "mean")
    complete, block_notes = ranking.complete_blocks(med)
    notes.extend(block_notes)
    tests = ranking.rank_tests(complete, alpha)
    notes.extend(tests.notes)
    rate, decided = ranking.win_rate_matrix(mean)
    unknown_opt = sorted(runs.loc[runs["f_opt"].isna() & (runs["status"] == "ok"), "setting"].unique())
    if unknown_opt:
        notes.append(f"f_opt unknown for {', '.join(unknown_opt)}: 'error' there is the raw objective value f")

    w.csv(runs.drop(columns=["history"]), "runs")
    w.csv(fb, "fixed_budget")
    w.csv(ft, "fixed_target")
    w.csv(timing, "timing")
    w.csv(timing_opt, "timing_by_optimizer")
    w.csv(seed_rank, "seed_ranks")
    w.csv(med, "final_error_median", index=True)
    w.csv(mean, "final_error_mean", index=True)
    w.csv(ranking.rank_matrix(complete), "ranks", index=True)
    w.csv(tests.mean_ranks.rename_axis("optimizer").reset_index(), "mean_ranks")
    w.csv(rate, "win_rate", index=True)
    if tests.nemenyi_p is not None:
        w.csv(tests.nemenyi_p, "nemenyi_p", index=True)

    # -- figures --------------------------------------------------------------------------
    ok = results.ok
    conv: dict[str, str] = {}
    for setting, g in ok.groupby("setting", sort=True):
        budget = pd.to_numeric(g["budget"], errors="coerce").max()
        n = int(budget) if pd.notna(budget) else max(len(h) for h in g["history"])
        if n > 0:
            conv[str(setting)] = w.png(plots.convergence(g, str(setting), n), f"figures/convergence_{_slug(setting)}")
    ecdf = w.png(plots.runtime_ecdf(runs, targets), "figures/ecdf_runtimes") if len(runs) else None
    cd = w.png(plots.cd_diagram(tests), "figures/cd_diagram", tight=True) if tests.nemenyi_p is not None else None
    heat = w.png(plots.win_rate_heatmap(rate, decided), "figures/win_rate") if len(rate) >= 2 else None

    # -- LaTeX ----------------------------------------------------------------------------
    if latex:
        pct = ", ".join(f"{p:.0%}" for p in fractions)
        w.tex(_hod_layout(fb), "fixed_budget", f"Error f - f_opt over seeds at {pct} of the budget")
        w.tex(_ert_wide(ft), "fixed_target", "ERT (evaluations) to target error dF; successes/runs in brackets")
        w.tex(tests.mean_ranks.to_frame(), "mean_ranks", "Mean rank over settings (median final error)")

    # -- Markdown -------------------------------------------------------------------------
    md = _markdown(
        dir_list, results, notes, fb, ft, timing_opt, seed_rank, med, tests, rate, decided, conv, ecdf, cd, heat
    )
    md_path = out_dir / "report.md"
    write_atomic(md_path, md)
    w.files.append(md_path)
    return Report(out=out_dir, markdown=md_path, files=w.files, mean_ranks=tests.mean_ranks, notes=notes)


class _Writer:
    """Writes tables and figures under ``out`` and remembers the paths."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.files: list[Path] = []

    def csv(self, df: pd.DataFrame | pd.Series, name: str, index: bool = False) -> None:
        path = self.out / f"{name}.csv"
        write_atomic(path, df.to_csv(index=index))
        self.files.append(path)

    def png(self, fig: Figure, name: str, tight: bool = False) -> str:
        path = self.out / f"{name}.png"
        plots.save(fig, path, tight=tight)
        self.files.append(path)
        return f"{name}.png"

    def tex(self, df: pd.DataFrame, name: str, caption: str) -> None:
        path = self.out / f"{name}.tex"
        text = df.to_latex(
            float_format=lambda v: fmt(float(v)),
            caption=_tex_escape(caption),
            label=f"tab:{name}",
            na_rep="-",
            escape=True,
        )
        write_atomic(path, text)
        self.files.append(path)


def _require_jinja2() -> None:
    try:
        import jinja2  # noqa: F401  # pandas' LaTeX writer needs it
    except ImportError:
        raise MetaoptError("--latex needs the jinja2 package: pip install jinja2 (or leave out --latex)") from None


def _tex_escape(s: str) -> str:
    return re.sub(r"([%_&#$])", r"\\\1", s)


def _slug(s: object) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(s)).strip("_") or "setting"


def _hod_layout(fb: pd.DataFrame) -> pd.DataFrame:
    """The HOD paper's table: rows (setting, optimizer), columns (budget %, statistic)."""
    if fb.empty:
        return fb
    t = fb.assign(budget=[f"{p:.0%}" for p in fb["fraction"]])
    wide = t.pivot_table(
        index=["setting", "optimizer"], columns="budget", values=["best", "worst", "mean", "median", "std"], sort=False
    )
    wide = wide.swaplevel(axis=1)
    order = [f"{p:.0%}" for p in dict.fromkeys(fb["fraction"])]
    stats = ["best", "worst", "mean", "median", "std"]
    return wide[[(b, s) for b in order for s in stats]]


def _ert_wide(ft: pd.DataFrame) -> pd.DataFrame:
    """Rows (setting, optimizer), one column per target, cells ``ERT (successes/runs)``."""
    if ft.empty:
        return ft
    cells = ft.assign(
        cell=[f"{fmt(e)} ({s}/{n})" for e, s, n in zip(ft["ert"], ft["successes"], ft["runs"], strict=True)],
        target_label=[_target_label(t) for t in ft["target"]],
    )
    wide = cells.pivot(index=["setting", "optimizer"], columns="target_label", values="cell")
    return wide[[_target_label(t) for t in dict.fromkeys(ft["target"])]].rename_axis(columns="dF")


def _target_label(t: float) -> str:
    """``1e-08`` style for powers of ten, ``%g`` otherwise."""
    e = f"{t:.0e}"
    return e if float(e) == t else f"{t:g}"


def _win_cells(rate: pd.DataFrame, decided: pd.DataFrame) -> pd.DataFrame:
    """Cells ``67% (2/3)``: win rate, wins / settings decided; ``tied`` when none was decided."""
    r, d = rate.to_numpy(dtype=float), decided.to_numpy(dtype=int)
    cells = [
        [
            "" if i == j else "tied" if np.isnan(r[i, j]) else f"{r[i, j]:.0%} ({round(r[i, j] * d[i, j])}/{d[i, j]})"
            for j in range(len(r))
        ]
        for i in range(len(r))
    ]
    return pd.DataFrame(cells, index=rate.index.rename("optimizer"), columns=rate.columns)


def _ordinal(i: int) -> str:
    return {1: "1st", 2: "2nd", 3: "3rd"}.get(i, f"{i}th")


def _markdown(
    dirs: Sequence[str | os.PathLike[str]],
    results: Results,
    notes: list[str],
    fb: pd.DataFrame,
    ft: pd.DataFrame,
    timing_opt: pd.DataFrame,
    seed_rank: pd.DataFrame,
    med: pd.DataFrame,
    tests: ranking.RankingTests,
    rate: pd.DataFrame,
    decided: pd.DataFrame,
    conv: dict[str, str],
    ecdf: str | None,
    cd: str | None,
    heat: str | None,
) -> str:
    runs = results.runs
    n_failed = int((runs["status"] != "ok").sum())
    settings = sorted(runs["setting"].unique())
    optimizers = sorted(runs["optimizer"].unique())
    L: list[str] = ["# Benchmark report", ""]
    L.append(f"Source: {', '.join(f'`{d}`' for d in dirs)}. ")
    L.append(
        f"{len(runs)} jobs ({len(runs) - n_failed} ok, {n_failed} failed) of {len(optimizers)} optimiser(s) "
        f"({', '.join(optimizers)}) on {len(settings)} setting(s)."
    )
    L.append("")
    L.append(
        "Error = f - f_opt of the best point found. Ranks: per setting by median final error over seeds "
        "(1 = best, ties averaged; a failed job counts as infinite error)."
    )
    L.append("")
    if notes:
        L += ["## Notes", "", *[f"- {n}" for n in notes], ""]

    L += ["## Overall ranking", ""]
    mr = tests.mean_ranks
    if len(mr):
        fails = runs.assign(failed=runs["status"] != "ok").groupby("optimizer")["failed"].sum()
        summary = pd.DataFrame(
            {
                "rank": np.arange(1, len(mr) + 1),
                "optimizer": mr.index,
                "mean rank": mr.to_numpy(),
                "failed jobs": [int(fails.get(o, 0)) for o in mr.index],
            }
        )
        ranks = ranking.rank_matrix(ranking.complete_blocks(med)[0])
        summary["settings won"] = [int((ranks[o] == ranks.min(axis=1)).sum()) for o in mr.index]
        L.append(markdown_table(summary))
        order = [f"{_ordinal(i)}: {o} (mean rank {r:.2f})" for i, (o, r) in enumerate(mr.items(), start=1)]
        L.append(f"Over {tests.n_settings} complete setting(s): " + "; ".join(order) + ".")
        L.append("")
    else:
        L += ["No setting has results of every optimiser: no ranking.", ""]

    L += ["### Statistical tests", ""]
    if tests.friedman_p is not None:
        verdict = "differ significantly" if tests.friedman_p < tests.alpha else "do not differ significantly"
        L.append(
            f"Friedman test over {tests.n_settings} settings: chi2 = {tests.friedman_statistic:.3g}, "
            f"p = {tests.friedman_p:.3g}: the mean ranks {verdict} at alpha = {tests.alpha:g}. "
            f"Nemenyi critical difference CD = {tests.cd:.3g} ranks."
        )
        L.append("")
    if tests.wilcoxon_p is not None:
        L.append(f"Wilcoxon signed-rank test over {tests.n_settings} settings: p = {tests.wilcoxon_p:.3g}.")
        L.append("")
    if tests.skipped:
        L.append(f"Skipped: {tests.skipped}.")
        L.append("")
    if tests.nemenyi_p is not None:
        L += ["Nemenyi post-hoc p-values:", "", markdown_table(tests.nemenyi_p.rename_axis("optimizer"), index=True)]
    if cd:
        L += [f"![Critical-difference diagram]({cd})", ""]

    L += ["### Pairwise win rates", ""]
    if heat:
        L.append("Row optimiser against column optimiser: settings where its mean error is lower / settings decided.")
        L.append("")
        L.append(markdown_table(_win_cells(rate, decided), index=True))
        L += [f"![Win-rate matrix]({heat})", ""]
    else:
        L += ["Skipped: a win-rate matrix needs at least 2 optimisers.", ""]
    if ecdf:
        L += ["### Runtime ECDF", "", f"![ECDF of runtimes to all targets]({ecdf})", ""]

    L += ["## Timing (median over successful jobs)", "", markdown_table(timing_opt), ""]

    L += ["## Per setting", ""]
    fb_s = dict(tuple(fb.groupby("setting"))) if len(fb) else {}
    ft_s = dict(tuple(ft.groupby("setting"))) if len(ft) else {}
    sr_s = dict(tuple(seed_rank.groupby("setting"))) if len(seed_rank) else {}
    for s in settings:
        L += [f"### {s}", ""]
        if s in sr_s and s in fb_s:
            final = fb_s[s][fb_s[s]["fraction"] == fb_s[s]["fraction"].max()].set_index("optimizer")
            sr = sr_s[s].set_index("optimizer")["seed_rank"]
            head = pd.DataFrame(
                {
                    "runs": final["runs"],
                    "failed": final["failed"],
                    "mean rank over seeds": sr.reindex(final.index),
                    "median final error": final["median"],
                }
            ).sort_values("mean rank over seeds", kind="stable")
            L.append(markdown_table(head, index=True))
        if s in fb_s:
            t = fb_s[s].assign(
                budget=[f"{p:.0%} ({e})" for p, e in zip(fb_s[s]["fraction"], fb_s[s]["evaluations"], strict=True)]
            )
            L.append("Fixed budget, error over seeds:")
            L.append("")
            L.append(markdown_table(t[["optimizer", "budget", "best", "worst", "mean", "median", "std"]]))
        if s in ft_s:
            L.append("Fixed target, ERT in evaluations (successes/runs) to error <= dF:")
            L.append("")
            L.append(markdown_table(_ert_wide(ft_s[s]).droplevel("setting"), index=True))
        if s in conv:
            L += [f"![Convergence on {s}]({conv[s]})", ""]

    failed = runs[runs["status"] != "ok"]
    if len(failed):
        L += ["## Failed jobs", ""]
        msg = failed["message"].fillna("").astype(str).str.replace(r"\s+", " ", regex=True).str.slice(0, 160)
        L.append(markdown_table(failed[["optimizer", "setting", "seed", "path"]].assign(message=msg)))
    return "\n".join(L) + "\n"


__all__ = ["Report", "build_report"]
