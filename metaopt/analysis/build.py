"""Build the whole benchmark report (CSV, Markdown, optional LaTeX, figures) from sweep directories.

``build_report(dirs, out)`` only reads the ``result.json`` files; nothing is re-run. It writes
``report.md`` (the tables stitched together, the figures linked, and which optimiser ranks
where), one CSV per table, the figures in every requested format (``formats``: PNG at ``dpi``,
SVG and PDF as vector graphics), the tidy table of all runs (``results_tidy.csv``, plus
Parquet with pyarrow; see :mod:`metaopt.analysis.export`), with ``latex=True`` the main tables
as ``.tex``, and with ``ioh=DIR`` the runs in IOHprofiler's format for IOHanalyzer.

Every optimiser is drawn in one style (colour, marker, line style) fixed by its name
(:mod:`metaopt.analysis.style`); settings are titled by readable names
(:mod:`metaopt.analysis.names`). Final errors below ``tie_floor`` (default 1e-8) count as
equal in the rankings, the rank tests and the win rates.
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

from metaopt.analysis import export, plots, ranking, tables
from metaopt.analysis.load import Results, load_results
from metaopt.analysis.markdown import column_format, format_columns, markdown_table
from metaopt.analysis.metrics import DEFAULT_FRACTIONS, DEFAULT_TARGETS
from metaopt.analysis.names import setting_info
from metaopt.analysis.ranking import TIE_FLOOR
from metaopt.analysis.style import Style, style_table, styles
from metaopt.errors import MetaoptError
from metaopt.result import write_atomic

DEFAULT_FORMATS = ("png", "pdf")
"""Figure formats of a report by default: PNG for the Markdown, PDF for a paper."""

DEFAULT_DPI = 150
"""Resolution of the PNG figures by default (``dpi=300`` for print)."""


@dataclass
class Report:
    """What :func:`build_report` wrote and found."""

    out: Path
    markdown: Path
    files: list[Path] = field(default_factory=list)
    mean_ranks: pd.Series | None = None
    notes: list[str] = field(default_factory=list)
    styles: dict[str, Style] = field(default_factory=dict)
    figures: dict[str, list[Path]] = field(default_factory=dict)
    """Every figure by name (``figures/cd_diagram``), with its file in each format."""
    tests: ranking.RankingTests | None = None


@dataclass
class _Data:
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


@dataclass
class _Links:
    """Markdown links of the figures (the first of PNG, SVG, PDF that was written)."""

    conv: dict[str, str] = field(default_factory=dict)
    ert: dict[str, str] = field(default_factory=dict)
    fb_ecdf: dict[str, str] = field(default_factory=dict)
    ecdf: list[tuple[str, str]] = field(default_factory=list)
    cd: str | None = None
    heat: str | None = None


def build_report(
    dirs: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str] | None = None,
    *,
    targets: Sequence[float] = DEFAULT_TARGETS,
    fractions: Sequence[float] = DEFAULT_FRACTIONS,
    latex: bool = False,
    alpha: float = 0.05,
    formats: Sequence[str] = DEFAULT_FORMATS,
    dpi: int = DEFAULT_DPI,
    tie_floor: float | None = TIE_FLOOR,
    ioh: str | os.PathLike[str] | None = None,
    tidy: bool = True,
) -> Report:
    """Load every ``result.json`` under ``dirs`` and write the report into ``out``.

    ``out`` defaults to ``<first dir>/report``. ``targets`` are target errors ``dF`` (fixed-target
    view), ``fractions`` the budget fractions of the fixed-budget tables. ``formats``: figure
    formats among ``png``, ``svg``, ``pdf``; ``dpi`` the PNG resolution. ``tie_floor``: final
    errors below it count as equal in rankings and tests (``None`` or 0: exact comparison).
    ``ioh``: also export the runs in IOHprofiler's format into that directory. ``tidy``:
    write the tidy table ``results_tidy.csv`` (and ``.parquet``).
    """
    dir_list = [dirs] if isinstance(dirs, str | os.PathLike) else list(dirs)
    fmts = _check_formats(formats)
    if latex:
        _require_jinja2()
    results = load_results(dir_list)
    out_dir = Path(out) if out is not None else Path(dir_list[0]) / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "figures").mkdir(exist_ok=True)
    w = _Writer(out_dir, fmts, dpi)
    d = _compute(dir_list, results, targets, fractions, alpha, tie_floor)
    d.figure_formats, d.dpi = fmts, dpi
    _write_tables(w, d)
    links = _draw_figures(w, d)
    if latex:
        _write_latex(w, d)
    if tidy:
        paths, note = export.write_tidy(d.results.runs, out_dir)
        w.files += paths
        d.data_files += [p.name for p in paths]
        if note:
            d.notes.append(note)
    if ioh is not None:
        files, n_failed = export.write_ioh(d.results.runs, ioh)
        w.files += files
        d.notes.append(
            f"IOHprofiler export: {len(files)} files in {ioh}"
            + (f" ({n_failed} failed job(s) left out)" if n_failed else "")
        )
    md_path = out_dir / "report.md"
    write_atomic(md_path, _markdown(d, links))
    w.files.append(md_path)
    return Report(
        out=out_dir,
        markdown=md_path,
        files=w.files,
        mean_ranks=d.tests.mean_ranks,
        notes=d.notes,
        styles=d.styles,
        figures=w.figures,
        tests=d.tests,
    )


def _check_formats(formats: Sequence[str] | str) -> tuple[str, ...]:
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    fmts = tuple(dict.fromkeys(str(f).strip().lower().lstrip(".") for f in items if str(f).strip()))
    bad = [f for f in fmts if f not in plots.FORMATS]
    if bad or not fmts:
        raise MetaoptError(f"figure formats must be among {', '.join(plots.FORMATS)}, got {list(items)}")
    return fmts


def _compute(
    dirs: list[str | os.PathLike[str]],
    results: Results,
    targets: Sequence[float],
    fractions: Sequence[float],
    alpha: float,
    tie_floor: float | None,
) -> _Data:
    runs = results.runs
    notes = list(results.notes)
    floor = tie_floor if tie_floor else None
    med = tables.final_error_matrix(runs, "median", floor=floor)
    mean = tables.final_error_matrix(runs, "mean", floor=floor)
    complete, block_notes = ranking.complete_blocks(med)
    notes.extend(block_notes)
    tests = ranking.rank_tests(complete, alpha)
    notes.extend(tests.notes)
    rate, decided = ranking.win_rate_matrix(mean)
    unknown_opt = sorted(runs.loc[runs["f_opt"].isna() & (runs["status"] == "ok"), "setting"].unique())
    if unknown_opt:
        notes.append(f"f_opt unknown for {', '.join(unknown_opt)}: 'error' there is the raw objective value f")
    return _Data(
        dirs=dirs,
        results=results,
        notes=notes,
        info=setting_info(runs),
        styles=styles(runs["optimizer"].astype(str)),
        targets=targets,
        fractions=fractions,
        tie_floor=floor,
        fb=tables.fixed_budget_table(runs, fractions),
        ft=tables.fixed_target_table(runs, targets),
        timing_opt=tables.timing_table(runs, by=("optimizer",)),
        seed_rank=ranking.seed_ranks(runs, tables.run_scores(runs, floor)),
        med=med,
        complete=complete,
        tests=tests,
        rate=rate,
        decided=decided,
    )


def _write_tables(w: _Writer, d: _Data) -> None:
    runs = d.results.runs
    w.csv(runs.drop(columns=["history"]), "runs")
    w.csv(d.fb, "fixed_budget")
    w.csv(d.ft, "fixed_target")
    w.csv(tables.timing_table(runs), "timing")
    w.csv(d.timing_opt, "timing_by_optimizer")
    w.csv(d.seed_rank, "seed_ranks")
    w.csv(d.med, "final_error_median", index=True)
    w.csv(tables.final_error_matrix(runs, "mean", floor=d.tie_floor), "final_error_mean", index=True)
    w.csv(ranking.rank_matrix(d.complete), "ranks", index=True)
    w.csv(d.tests.mean_ranks.rename_axis("optimizer").reset_index(), "mean_ranks")
    w.csv(d.rate, "win_rate", index=True)
    w.csv(pd.DataFrame(style_table(d.styles)), "styles")
    if d.tests.nemenyi_p is not None:
        w.csv(d.tests.nemenyi_p, "nemenyi_p", index=True)


def _title(d: _Data, setting: object) -> str:
    s = str(setting)
    return str(d.info.loc[s, "title"]) if s in d.info.index else s


def _draw_figures(w: _Writer, d: _Data) -> _Links:
    links = _Links()
    ok = d.results.ok
    for setting, g in ok.groupby("setting", sort=True):
        s, title = str(setting), _title(d, setting)
        budget = pd.to_numeric(g["budget"], errors="coerce").max()
        n = int(budget) if pd.notna(budget) else max(len(h) for h in g["history"])
        if n > 0:
            links.conv[s] = w.fig(plots.convergence(g, title, n, d.styles), f"figures/convergence_{_slug(s)}")
            links.fb_ecdf[s] = w.fig(
                plots.fixed_budget_ecdf(g, d.fractions, title, d.styles, floor=d.tie_floor or 1e-8),
                f"figures/fixed_budget_ecdf_{_slug(s)}",
            )
    for setting, g in d.ft.groupby("setting", sort=True) if len(d.ft) else ():
        s = str(setting)
        if np.isfinite(g["ert"].to_numpy(dtype=float)).any():
            links.ert[s] = w.fig(plots.ert_vs_target(g, _title(d, s), d.styles), f"figures/ert_vs_target_{_slug(s)}")
    links.ecdf = _draw_ecdfs(w, d)
    if d.tests.nemenyi_p is not None:
        links.cd = w.fig(plots.cd_diagram(d.tests, d.styles), "figures/cd_diagram", tight=True)
    if len(d.rate) >= 2:
        links.heat = w.fig(plots.win_rate_heatmap(d.rate, d.decided, d.styles), "figures/win_rate")
    return links


def _draw_ecdfs(w: _Writer, d: _Data) -> list[tuple[str, str]]:
    """COCO's runtime ECDFs: one per dimension, and one per function group where a dimension has several."""
    runs = d.results.runs
    if not len(runs):
        return []
    out = []
    groups = runs["setting"].map(d.info["group"]).to_numpy(dtype=object)
    dims = pd.to_numeric(runs["dim"], errors="coerce")
    for dim in [*sorted(dims.dropna().unique()), *([None] if dims.isna().any() else [])]:
        sel = dims.isna().to_numpy() if dim is None else (dims == dim).to_numpy()
        tag = "dNA" if dim is None else f"d{int(dim)}"
        label = "dimension unknown" if dim is None else f"{int(dim)}-D"
        cap = f"{label}, all functions"
        out.append(
            (cap, w.fig(plots.runtime_ecdf(runs[sel], d.targets, cap, d.styles), f"figures/ecdf_runtimes_{tag}"))
        )
        present = sorted({str(x) for x in groups[sel] if x is not None and not pd.isna(x)})
        for grp in present if len(present) > 1 else []:
            cap = f"{label}, {grp} functions"
            fig = plots.runtime_ecdf(runs[sel & (groups == grp)], d.targets, cap, d.styles)
            out.append((cap, w.fig(fig, f"figures/ecdf_runtimes_{tag}_{_slug(grp)}")))
    return out


def _write_latex(w: _Writer, d: _Data) -> None:
    """The main tables for a paper, settings and optimisers under their readable names."""
    titles = {str(s): str(t) for s, t in d.info["title"].items()}
    labels = {name: s.label for name, s in d.styles.items()}

    def readable(df: pd.DataFrame) -> pd.DataFrame:
        if df.empty:
            return df
        return df.rename(index=titles, level="setting").rename(index=labels, level="optimizer")

    pct = ", ".join(f"{p:.0%}" for p in d.fractions)
    w.tex(readable(_hod_layout(d.fb)), "fixed_budget", f"Error f - f_opt over seeds at {pct} of the budget")
    w.tex(readable(_ert_wide(d.ft)), "fixed_target", "ERT (evaluations) to target error dF; successes/runs in brackets")
    ranks = d.tests.mean_ranks.rename(index=labels).rename_axis("optimizer").to_frame("mean rank")
    w.tex(ranks, "mean_ranks", "Mean rank over settings (median final error)")


class _Writer:
    """Writes tables and figures under ``out`` and remembers the paths."""

    def __init__(self, out: Path, formats: Sequence[str] = ("png",), dpi: int = 120) -> None:
        self.out = out
        self.formats = tuple(formats)
        self.dpi = dpi
        self.files: list[Path] = []
        self.figures: dict[str, list[Path]] = {}

    def csv(self, df: pd.DataFrame | pd.Series, name: str, index: bool = False) -> None:
        path = self.out / f"{name}.csv"
        write_atomic(path, df.to_csv(index=index))
        self.files.append(path)

    def fig(self, fig: Figure, name: str, tight: bool = False) -> str:
        """Save ``fig`` in every format; return the Markdown link (PNG, else SVG, else PDF)."""
        paths = plots.save(fig, self.out / name, dpi=self.dpi, tight=tight, formats=self.formats)
        self.files += paths
        self.figures[name] = paths
        link = next(f for f in ("png", "svg", "pdf") if f in self.formats)
        return f"{name}.{link}"

    def tex(self, df: pd.DataFrame, name: str, caption: str) -> None:
        path = self.out / f"{name}.tex"
        text = format_columns(df).to_latex(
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
    f = column_format(ft["ert"])  # one number format for every ERT of the table
    cells = ft.assign(
        cell=[f"{f(e)} ({s}/{n})" for e, s, n in zip(ft["ert"], ft["successes"], ft["runs"], strict=True)],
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


# -- Markdown: one builder per section, each returns its lines ------------------------------
def _markdown(d: _Data, links: _Links) -> str:
    sections = (
        _md_header(d),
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


def _md_header(d: _Data) -> list[str]:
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


def _md_notes(d: _Data) -> list[str]:
    return ["## Notes", "", *[f"- {n}" for n in d.notes], ""] if d.notes else []


def _md_ranking(d: _Data) -> list[str]:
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


def _md_statistics(d: _Data, links: _Links) -> list[str]:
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


def _md_win_rates(d: _Data, links: _Links) -> list[str]:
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


def _md_ecdfs(d: _Data, links: _Links) -> list[str]:
    if not links.ecdf:
        return []
    L = [
        "### Runtime ECDFs",
        "",
        "As COCO: the fraction of (run, target) pairs solved against evaluations divided by the dimension, "
        f"one figure per dimension and per function group; {plots.target_text(d.targets)}.",
        "",
    ]
    for caption, link in links.ecdf:
        L += [f"![Runtime ECDF, {caption}]({link})", ""]
    return L


def _md_timing(d: _Data) -> list[str]:
    return ["## Timing (median over successful jobs)", "", markdown_table(d.timing_opt), ""]


def _md_per_setting(d: _Data, links: _Links) -> list[str]:
    L = ["## Per setting", ""]
    fb, ft, seed_rank = d.fb, d.ft, d.seed_rank
    fb_s = dict(tuple(fb.groupby("setting"))) if len(fb) else {}
    ft_s = dict(tuple(ft.groupby("setting"))) if len(ft) else {}
    sr_s = dict(tuple(seed_rank.groupby("setting"))) if len(seed_rank) else {}
    for s in sorted(d.results.runs["setting"].unique()):
        title = _title(d, s)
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
            L.append(markdown_table(_ert_wide(ft_s[s]).droplevel("setting"), index=True))
        for what, table in (("Convergence", links.conv), ("ERT against target", links.ert)):
            if s in table:
                L += [f"![{what} on {title}]({table[s]})", ""]
        if s in links.fb_ecdf:
            L += [f"![Fixed-budget ECDF on {title}]({links.fb_ecdf[s]})", ""]
    return L


def _md_failed(d: _Data) -> list[str]:
    runs = d.results.runs
    failed = runs[runs["status"] != "ok"]
    if not len(failed):
        return []
    msg = failed["message"].fillna("").astype(str).str.replace(r"\s+", " ", regex=True).str.slice(0, 160)
    return ["## Failed jobs", "", markdown_table(failed[["optimizer", "setting", "seed", "path"]].assign(message=msg))]


def _md_styles(d: _Data) -> list[str]:
    return [
        "## Optimiser styles",
        "",
        "Each optimiser is drawn in one style in every figure, fixed by its name (`metaopt.analysis.style`; "
        "Okabe-Ito colours, colour-blind safe). Also in `styles.csv`.",
        "",
        markdown_table(pd.DataFrame(style_table(d.styles))),
    ]


def _md_data_files(d: _Data) -> list[str]:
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


__all__ = ["DEFAULT_DPI", "DEFAULT_FORMATS", "Report", "build_report"]
