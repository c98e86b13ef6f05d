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
from typing import TextIO, cast

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from metaopt.analysis import export, plots, ranking, tables, tuning_summary
from metaopt.analysis.heartbeat import Heartbeat
from metaopt.analysis.load import Results, load_results
from metaopt.analysis.markdown import format_columns
from metaopt.analysis.metrics import DEFAULT_FRACTIONS, DEFAULT_TARGETS
from metaopt.analysis.names import setting_info
from metaopt.analysis.page import (
    DEFAULT_DPI,
    FigureLinks,
    ReportData,
    ert_wide,
    markdown_page,
    setting_title,
)
from metaopt.analysis.ranking import TIE_FLOOR
from metaopt.analysis.style import Style, style_table, styles
from metaopt.errors import MetaoptError
from metaopt.progress import Progress
from metaopt.result import write_atomic

DEFAULT_FORMATS = ("png",)
"""Figure formats of a report by default: PNG for the Markdown (add pdf or svg for a paper: each format
draws every figure again)."""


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
    heartbeat: Heartbeat | None = None,
) -> Report:
    """Load every ``result.json`` under ``dirs`` and write the report into ``out``.

    ``out`` defaults to ``<first dir>/report``. ``targets`` are target errors ``dF`` (fixed-target
    view; the runtime ECDFs of a bbob sweep use COCO's 51 targets, :func:`ecdf_targets`),
    ``fractions`` the budget fractions of the fixed-budget tables. ``formats``: figure
    formats among ``png``, ``svg``, ``pdf``; ``dpi`` the PNG resolution. ``tie_floor``: final
    errors below it count as equal in rankings and tests (``None`` or 0: exact comparison).
    ``ioh``: also export the runs in IOHprofiler's format into that directory. ``tidy``:
    write the tidy table ``results_tidy.csv`` (and ``.parquet``). ``heartbeat``: where the progress lines
    go (the command line's, already running while pandas and matplotlib loaded); by default its own.
    """
    dir_list = [dirs] if isinstance(dirs, str | os.PathLike) else list(dirs)
    fmts = _check_formats(formats)
    if latex:
        _require_jinja2()
    if heartbeat is not None:
        return _build(dir_list, out, fmts, heartbeat, targets, fractions, latex, alpha, dpi, tie_floor, ioh, tidy)
    with Heartbeat("report", "loading results") as hb:
        return _build(dir_list, out, fmts, hb, targets, fractions, latex, alpha, dpi, tie_floor, ioh, tidy)


def _build(
    dir_list: list[str | os.PathLike[str]],
    out: str | os.PathLike[str] | None,
    fmts: tuple[str, ...],
    hb: Heartbeat,
    targets: Sequence[float],
    fractions: Sequence[float],
    latex: bool,
    alpha: float,
    dpi: int,
    tie_floor: float | None,
    ioh: str | os.PathLike[str] | None,
    tidy: bool,
) -> Report:
    hb.phase = "loading results"
    results = load_results(dir_list)
    out_dir = Path(out) if out is not None else Path(dir_list[0]) / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "figures").mkdir(exist_ok=True)
    w = _Writer(out_dir, fmts, dpi)
    hb.phase = f"statistics and tables of {len(results.runs)} jobs"
    d = _compute(dir_list, results, targets, fractions, alpha, tie_floor)
    d.figure_formats, d.dpi = fmts, dpi
    d.tuning = tuning_summary.tuning_summaries(dir_list)
    for i, s in enumerate(d.tuning):  # what the study ranked, as the report's first section shows it
        w.csv(s.table, "tuning_trials" if i == 0 else f"tuning_trials_{i + 1}")
    d.ecdf_targets = ecdf_targets(results.runs, targets)
    _write_tables(w, d)
    n_figures = _planned_figures(d)
    hb.phase = f"drawing {n_figures} figures"
    w.progress = hb.progress = Progress("report: figures", n_figures, stream=cast(TextIO, hb))
    links = _draw_figures(w, d)
    w.progress.close()
    hb.progress = None
    if latex:
        _write_latex(w, d)
    if tidy:
        hb.phase = "tidy table"
        paths, note = export.write_tidy(d.results.runs, out_dir)
        w.files += paths
        d.data_files += [p.name for p in paths]
        if note:
            d.notes.append(note)
    if ioh is not None:
        hb.phase = "IOHprofiler export"
        files, n_failed = export.write_ioh(d.results.runs, ioh)
        w.files += files
        d.notes.append(
            f"IOHprofiler export: {len(files)} files in {ioh}"
            + (f" ({n_failed} failed job(s) left out)" if n_failed else "")
        )
    md_path = out_dir / "report.md"
    write_atomic(md_path, markdown_page(d, links))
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
) -> ReportData:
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
        notes.append(
            f"f_opt unknown for {', '.join(unknown_opt)}: 'error' there is the raw objective value f, "
            "so the runtime ECDFs leave them out (their targets would be on f, not on a distance to the optimum)"
        )
    return ReportData(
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


def _write_tables(w: _Writer, d: ReportData) -> None:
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


MAX_SETTING_FIGURES = 60
"""Settings above which the per-setting figures are left out (a bbob sweep has hundreds: the tables hold them)."""


MAX_CURVES = 8
"""Optimisers drawn in one line plot at most (the best by mean rank): a tuning study's dozens of trials as
curves are unreadable, and every curve and legend entry adds to the figure's drawing time."""


def _drawn(d: ReportData) -> list[str] | None:
    """The optimisers the line plots draw when there are more than :data:`MAX_CURVES` (else ``None``: all):
    the best by mean rank, then those outside the rank tests by their median final error."""
    runs = d.results.runs
    names = sorted(runs["optimizer"].astype(str).unique())
    if len(names) <= MAX_CURVES:
        return None
    ranked = [str(o) for o in d.tests.mean_ranks.index]
    median = runs.assign(e=pd.to_numeric(runs["error"], errors="coerce")).groupby("optimizer")["e"].median()
    rest = sorted((o for o in names if o not in ranked), key=lambda o: (float(median.get(o, np.inf)), o))
    return [*ranked, *rest][:MAX_CURVES]


def _only(df: pd.DataFrame, drawn: list[str] | None) -> pd.DataFrame:
    return df if drawn is None or not len(df) else df[df["optimizer"].astype(str).isin(drawn)]


def _longest(g: pd.DataFrame) -> int:
    """The evaluations the convergence plots of a setting's runs span: their budget, else their longest history."""
    budget = pd.to_numeric(g["budget"], errors="coerce").max()
    return int(budget) if pd.notna(budget) else max(len(h) for h in g["history"])


def _planned_figures(d: ReportData) -> int:
    """How many figures :func:`_draw_figures` draws (its ``k/N`` progress lines)."""
    drawn = _drawn(d)
    ok, ft = _only(d.results.ok, drawn), _only(d.ft, drawn)
    per_setting = d.results.ok["setting"].nunique() <= MAX_SETTING_FIGURES
    n = sum(2 for _, g in ok.groupby("setting") if _longest(g) > 0) if per_setting else 0
    if len(ft) and per_setting and len(ok):
        n += sum(bool(np.isfinite(g["ert"].to_numpy(dtype=float)).any()) for _, g in ft.groupby("setting"))
    n += len(_ecdf_plan(d))
    return n + (d.tests.nemenyi_p is not None) + (len(d.rate) >= 2)


def _draw_figures(w: _Writer, d: ReportData) -> FigureLinks:
    links = FigureLinks()
    drawn = _drawn(d)
    if drawn is not None:
        n_opt = d.results.runs["optimizer"].nunique()
        d.notes.append(
            f"{n_opt} optimisers: the convergence, ECDF and ERT figures draw the {len(drawn)} best by mean rank "
            f"({', '.join(drawn)}); the tables, the CD diagram and the win rates hold all {n_opt}"
        )
    ok, ft = _only(d.results.ok, drawn), _only(d.ft, drawn)
    n_settings = ok["setting"].nunique()
    if n_settings > MAX_SETTING_FIGURES:
        d.notes.append(
            f"{n_settings} settings: their convergence, fixed-budget ECDF and ERT figures are left out "
            f"(more than {MAX_SETTING_FIGURES}); the tables and the runtime ECDFs per dimension and group cover them"
        )
        ok = ok.iloc[:0]
    for setting, g in ok.groupby("setting", sort=True):
        s, title = str(setting), setting_title(d, setting)
        n = _longest(g)
        if n > 0:
            links.conv[s] = w.fig(plots.convergence(g, title, n, d.styles), f"figures/convergence_{_slug(s)}")
            links.fb_ecdf[s] = w.fig(
                plots.fixed_budget_ecdf(g, d.fractions, title, d.styles, floor=d.tie_floor or 1e-8),
                f"figures/fixed_budget_ecdf_{_slug(s)}",
            )
    for setting, g in ft.groupby("setting", sort=True) if len(ft) and len(ok) else ():
        s = str(setting)
        if np.isfinite(g["ert"].to_numpy(dtype=float)).any():
            links.ert[s] = w.fig(
                plots.ert_vs_target(g, setting_title(d, s), d.styles), f"figures/ert_vs_target_{_slug(s)}"
            )
    links.ecdf = _draw_ecdfs(w, d)
    if d.tests.nemenyi_p is not None:
        links.cd = w.fig(plots.cd_diagram(d.tests, d.styles), "figures/cd_diagram", tight=True)
    if len(d.rate) >= 2:
        links.heat = w.fig(plots.win_rate_heatmap(d.rate, d.decided, d.styles), "figures/win_rate")
    return links


def ecdf_targets(runs: pd.DataFrame, targets: Sequence[float]) -> tuple[float, ...]:
    """The runtime ECDFs' targets: COCO's 51 (1e2 ... 1e-8) when every run is of the bbob suite, else ``targets``."""
    if len(runs) and (runs["problem"] == "bbob").all():
        from metaopt.analysis.bbob import COCO_TARGETS

        return COCO_TARGETS
    return tuple(targets)


def _ecdf_plan(d: ReportData) -> list[tuple[str, pd.DataFrame, str]]:
    """COCO's runtime ECDFs to draw, as (caption, runs, figure name): one per dimension, and one per function
    group where a dimension has several. Settings without a known optimum are left out: their errors are the
    raw f (an IMU problem's residual, whose floor is the noise), so fixed targets on them would mislead."""
    runs = _only(d.results.runs, _drawn(d))
    unknown = runs.loc[runs["f_opt"].isna() & (runs["status"] == "ok"), "setting"].unique()
    runs = runs[~runs["setting"].isin(unknown)]
    if not len(runs):
        return []
    out = []
    groups = runs["setting"].map(d.info["group"]).to_numpy(dtype=object)
    dims = pd.to_numeric(runs["dim"], errors="coerce")
    for dim in [*sorted(dims.dropna().unique()), *([None] if dims.isna().any() else [])]:
        sel = dims.isna().to_numpy() if dim is None else (dims == dim).to_numpy()
        tag = "dNA" if dim is None else f"d{int(dim)}"
        label = "dimension unknown" if dim is None else f"{int(dim)}-D"
        out.append((f"{label}, all functions", runs[sel], f"figures/ecdf_runtimes_{tag}"))
        present = sorted({str(x) for x in groups[sel] if x is not None and not pd.isna(x)})
        for grp in present if len(present) > 1 else []:
            out.append(
                (f"{label}, {grp} functions", runs[sel & (groups == grp)], f"figures/ecdf_runtimes_{tag}_{_slug(grp)}")
            )
    return out


def _draw_ecdfs(w: _Writer, d: ReportData) -> list[tuple[str, str]]:
    targets = d.ecdf_targets or d.targets
    return [(cap, w.fig(plots.runtime_ecdf(runs, targets, cap, d.styles), name)) for cap, runs, name in _ecdf_plan(d)]


def _write_latex(w: _Writer, d: ReportData) -> None:
    """The main tables for a paper, settings and optimisers under their readable names."""
    titles = {str(s): str(t) for s, t in d.info["title"].items()}
    labels = {name: s.label for name, s in d.styles.items()}

    def readable(df: pd.DataFrame) -> pd.DataFrame:
        if df.empty:
            return df
        return df.rename(index=titles, level="setting").rename(index=labels, level="optimizer")

    pct = ", ".join(f"{p:.0%}" for p in d.fractions)
    w.tex(readable(_hod_layout(d.fb)), "fixed_budget", f"Error f - f_opt over seeds at {pct} of the budget")
    w.tex(readable(ert_wide(d.ft)), "fixed_target", "ERT (evaluations) to target error dF; successes/runs in brackets")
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
        self.progress: Progress | None = None  # k/N figures drawn

    def csv(self, df: pd.DataFrame | pd.Series, name: str, index: bool = False) -> None:
        path = self.out / f"{name}.csv"
        write_atomic(path, df.to_csv(index=index))
        self.files.append(path)

    def fig(self, fig: Figure, name: str, tight: bool = False) -> str:
        """Save ``fig`` in every format; return the Markdown link (PNG, else SVG, else PDF)."""
        paths = plots.save(fig, self.out / name, dpi=self.dpi, tight=tight, formats=self.formats)
        self.files += paths
        self.figures[name] = paths
        if self.progress is not None:
            self.progress.step()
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
        raise MetaoptError("--latex needs jinja2: pip install 'metaopt[latex]' (or leave out --latex)") from None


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


__all__ = ["DEFAULT_DPI", "DEFAULT_FORMATS", "Report", "build_report"]
