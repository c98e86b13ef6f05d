"""``report.md``: the sections of the benchmark report's page, from what :mod:`metaopt.analysis.build`
computed (:class:`ReportData`) and the figures it drew (:class:`FigureLinks`); one function per
section, each returning its lines."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from metaopt.analysis import export, plots, ranking, tuning_summary
from metaopt.analysis.load import Results
from metaopt.analysis.markdown import column_format, markdown_table
from metaopt.analysis.style import Style, style_table

DEFAULT_DPI = 150
"""Resolution of the PNG figures by default (``dpi=300`` for print)."""


@dataclass
class ReportData:
    """Everything the report's sections show (computed once in :func:`build_report`)."""

    dirs: list[str | os.PathLike[str]]
    results: Results
    notes: list[str]
    info: pd.DataFrame
    styles: dict[str, Style]
    targets: Sequence[float]
    fractions: Sequence[float]
    tie_floor: float | None
    fb: pd.DataFrame
    ft: pd.DataFrame
    timing_opt: pd.DataFrame
    seed_rank: pd.DataFrame
    med: pd.DataFrame
    complete: pd.DataFrame
    tests: ranking.RankingTests
    rate: pd.DataFrame
    decided: pd.DataFrame
    data_files: list[str] = field(default_factory=list)
    figure_formats: tuple[str, ...] = ()
    dpi: int = DEFAULT_DPI
    tuning: list[tuning_summary.TuningSummary] = field(default_factory=list)  # a tuning sweep's study, ranked
    ecdf_targets: Sequence[float] = ()  # the runtime ECDFs' targets when not ``targets`` (COCO's 51 on bbob)


@dataclass
class FigureLinks:
    """Markdown links of the figures (the first of PNG, SVG, PDF that was written)."""

    conv: dict[str, str] = field(default_factory=dict)
    ert: dict[str, str] = field(default_factory=dict)
    fb_ecdf: dict[str, str] = field(default_factory=dict)
    ecdf: list[tuple[str, str]] = field(default_factory=list)
    cd: str | None = None
    heat: str | None = None


def setting_title(d: ReportData, setting: object) -> str:
    s = str(setting)
    return str(d.info.loc[s, "title"]) if s in d.info.index else s


def ert_wide(ft: pd.DataFrame) -> pd.DataFrame:
    """Rows (setting, optimizer), one column per target, cells ``ERT (successes/runs)``."""
    if ft.empty:
        return ft
    f = column_format(ft["ert"])  # one number format for every ERT of the table
    cells = ft.assign(
        cell=[f"{f(e)} ({s}/{n})" for e, s, n in zip(ft["ert"], ft["successes"], ft["runs"], strict=True)],
        target_label=[target_label(t) for t in ft["target"]],
    )
    wide = cells.pivot(index=["setting", "optimizer"], columns="target_label", values="cell")
    return wide[[target_label(t) for t in dict.fromkeys(ft["target"])]].rename_axis(columns="dF")


def target_label(t: float) -> str:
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


# -- Markdown: one builder per section, each returns its lines ------------------------------
def markdown_page(d: ReportData, links: FigureLinks) -> str:
    sections = (
        _md_header(d),
        *(tuning_summary.markdown(s) for s in d.tuning),
        _md_notes(d),
        _md_ranking(d),
        _md_statistics(d, links),
        _md_win_rates(d, links),
        _md_ecdfs(d, links),
        _md_timing(d),
        _md_per_setting(d, links),
        _md_failed(d),
        _md_styles(d),
        _md_data_files(d),
    )
    return "\n".join(line for section in sections for line in section) + "\n"


def _md_header(d: ReportData) -> list[str]:
    runs = d.results.runs
    n_failed = int((runs["status"] != "ok").sum())
    n_settings = runs["setting"].nunique()
    optimizers = [d.styles[o].label if o in d.styles else o for o in sorted(runs["optimizer"].unique())]
    floor = (
        f"Final errors below {d.tie_floor:g} count as equal (the precision floor; COCO's final target)"
        if d.tie_floor
        else "Final errors are compared exactly (no precision floor)"
    )
    return [
        "# Benchmark report",
        "",
        f"Source: {', '.join(f'`{x}`' for x in d.dirs)}. ",
        f"{len(runs)} jobs ({len(runs) - n_failed} ok, {n_failed} failed) of {len(optimizers)} optimiser(s) "
        f"({', '.join(optimizers)}) on {n_settings} setting(s).",
        "",
        "Error = f - f_opt of the best point found. Ranks: per setting by median final error over seeds "
        "(1 = best, ties averaged; a failed job counts as infinite error). "
        f"{floor}: they tie in the ranks, the rank tests and the win rates.",
        "",
        f"Figures in `figures/` as {', '.join(f.upper() for f in d.figure_formats)}"
        + (f" (PNG at {d.dpi} dpi)" if "png" in d.figure_formats else "")
        + "; each optimiser in one style throughout (see Optimiser styles).",
        "",
    ]


def _md_notes(d: ReportData) -> list[str]:
    return ["## Notes", "", *[f"- {n}" for n in d.notes], ""] if d.notes else []


def _md_ranking(d: ReportData) -> list[str]:
    L = ["## Overall ranking", ""]
    mr, runs = d.tests.mean_ranks, d.results.runs
    if not len(mr):
        return [*L, "No setting has results of every optimiser: no ranking.", ""]
    fails = runs.assign(failed=runs["status"] != "ok").groupby("optimizer")["failed"].sum()
    ranks = ranking.rank_matrix(d.complete)
    summary = pd.DataFrame(
        {
            "rank": np.arange(1, len(mr) + 1),
            "optimizer": mr.index,
            "mean rank": mr.to_numpy(),
            "failed jobs": [int(fails.get(o, 0)) for o in mr.index],
            "settings won": [int((ranks[o] == ranks.min(axis=1)).sum()) for o in mr.index],
        }
    )
    order = [f"{_ordinal(i)}: {o} (mean rank {r:.2f})" for i, (o, r) in enumerate(mr.items(), start=1)]
    return [
        *L,
        markdown_table(summary),
        f"Over {d.tests.n_settings} complete setting(s): " + "; ".join(order) + ".",
        "",
    ]


def _md_statistics(d: ReportData, links: FigureLinks) -> list[str]:
    t = d.tests
    L = ["### Statistical tests", ""]
    if t.friedman_p is not None:
        verdict = "differ significantly" if t.friedman_p < t.alpha else "do not differ significantly"
        k = len(t.mean_ranks)
        L.append(
            f"Friedman test over {t.n_settings} settings: chi2 = {t.friedman_statistic:.3g}, "
            f"p = {t.friedman_p:.3g}: the mean ranks {verdict} at alpha = {t.alpha:g}."
        )
        if t.iman_davenport_p is not None:
            iv = "differ significantly" if t.iman_davenport_p < t.alpha else "do not differ significantly"
            alike = " (every setting ranks the optimisers alike)" if t.iman_davenport_statistic == np.inf else ""
            L.append(
                f"Iman-Davenport test (Demšar 2006 recommends it over Friedman's chi2): "
                f"F = {t.iman_davenport_statistic:.3g}{alike} with ({k - 1}, {(k - 1) * (t.n_settings - 1)}) "
                f"degrees of freedom, p = {t.iman_davenport_p:.3g}: the mean ranks {iv}."
            )
        if t.cd is not None:
            L.append(f"Nemenyi critical difference CD = {t.cd:.3g} ranks.")
        L.append("")
    if t.wilcoxon_p is not None:
        L += [f"Wilcoxon signed-rank test over {t.n_settings} settings: p = {t.wilcoxon_p:.3g}.", ""]
    if t.skipped:
        L += [f"Skipped: {t.skipped}.", ""]
    if t.nemenyi_p is not None:
        L += ["Nemenyi post-hoc p-values:", "", markdown_table(t.nemenyi_p.rename_axis("optimizer"), index=True)]
    ties = plots.tie_groups(t.mean_ranks)
    if ties:
        L += ["Tied mean ranks: " + "; ".join(" = ".join(g) for g in ties) + ".", ""]
    if links.cd:
        L += [f"![Critical-difference diagram]({links.cd})", ""]
    return L


def _md_win_rates(d: ReportData, links: FigureLinks) -> list[str]:
    L = ["### Pairwise win rates", ""]
    if not links.heat:
        return [*L, "Skipped: a win-rate matrix needs at least 2 optimisers.", ""]
    return [
        *L,
        "Row optimiser against column optimiser: settings where its mean error is lower / settings decided.",
        "",
        markdown_table(_win_cells(d.rate, d.decided), index=True),
        f"![Win-rate matrix]({links.heat})",
        "",
    ]


def _md_ecdfs(d: ReportData, links: FigureLinks) -> list[str]:
    if not links.ecdf:
        return []
    L = [
        "### Runtime ECDFs",
        "",
        "As COCO: the fraction of (run, target) pairs solved against evaluations divided by the dimension, "
        f"one figure per dimension and per function group; {plots.target_text(d.ecdf_targets or d.targets)}.",
        "",
    ]
    for caption, link in links.ecdf:
        L += [f"![Runtime ECDF, {caption}]({link})", ""]
    return L


def _md_timing(d: ReportData) -> list[str]:
    return ["## Timing (median over successful jobs)", "", markdown_table(d.timing_opt), ""]


def _md_per_setting(d: ReportData, links: FigureLinks) -> list[str]:
    L = ["## Per setting", ""]
    fb, ft, seed_rank = d.fb, d.ft, d.seed_rank
    fb_s = dict(tuple(fb.groupby("setting"))) if len(fb) else {}
    ft_s = dict(tuple(ft.groupby("setting"))) if len(ft) else {}
    sr_s = dict(tuple(seed_rank.groupby("setting"))) if len(seed_rank) else {}
    for s in sorted(d.results.runs["setting"].unique()):
        title = setting_title(d, s)
        L += [f"### {title}", "", f"Setting id `{s}`.", ""]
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
            L += ["Fixed budget, error over seeds:", ""]
            L.append(markdown_table(t[["optimizer", "budget", "best", "worst", "mean", "median", "std"]]))
        if s in ft_s:
            L += ["Fixed target, ERT in evaluations (successes/runs) to error <= dF:", ""]
            L.append(markdown_table(ert_wide(ft_s[s]).droplevel("setting"), index=True))
        for what, table in (("Convergence", links.conv), ("ERT against target", links.ert)):
            if s in table:
                L += [f"![{what} on {title}]({table[s]})", ""]
        if s in links.fb_ecdf:
            L += [f"![Fixed-budget ECDF on {title}]({links.fb_ecdf[s]})", ""]
    return L


def _md_failed(d: ReportData) -> list[str]:
    runs = d.results.runs
    failed = runs[runs["status"] != "ok"]
    if not len(failed):
        return []
    msg = failed["message"].fillna("").astype(str).str.replace(r"\s+", " ", regex=True).str.slice(0, 160)
    return ["## Failed jobs", "", markdown_table(failed[["optimizer", "setting", "seed", "path"]].assign(message=msg))]


def _md_styles(d: ReportData) -> list[str]:
    return [
        "## Optimiser styles",
        "",
        "Each optimiser is drawn in one style in every figure, fixed by its name (`metaopt.analysis.style`; "
        "Okabe-Ito colours, colour-blind safe). Also in `styles.csv`.",
        "",
        markdown_table(pd.DataFrame(style_table(d.styles))),
    ]


def _md_data_files(d: ReportData) -> list[str]:
    if not d.data_files:
        return []
    cols = {
        "job": "job number within the table, the same for all rows of a job",
        "setting": "benchmark setting id",
        "title": "readable setting name",
        "problem": "problem registry name",
        "function": "the problem without dimension and instance",
        "dim": "dimension",
        "instance": "problem instance (empty when the problem has none)",
        "optimizer": "optimiser label",
        "seed": "seed of the run",
        "budget": "evaluation budget of the job",
        "status": "ok or failed",
        "f_opt": "known optimum (empty when unknown: errors are then raw f)",
        "n_evals": "evaluations the job spent",
        "final_error": "best error f - f_opt of the job",
        "evaluation": "1-based evaluation count of this record (empty for a failed job)",
        "best_error": "best-so-far error after `evaluation` evaluations (inf before the first finite value)",
    }
    rows = pd.DataFrame({"column": list(export.TIDY_COLUMNS), "meaning": [cols[c] for c in export.TIDY_COLUMNS]})
    return [
        "## Tidy table of all runs",
        "",
        f"{', '.join(f'`{f}`' for f in d.data_files)}: one row per job and per recorded evaluation "
        "(an improvement of the best-so-far error, plus the first and the last evaluation of each run; "
        "the best-so-far after t evaluations is the last row with evaluation <= t).",
        "",
        markdown_table(rows),
    ]
