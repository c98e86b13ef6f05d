"""Benchmark figures (matplotlib, Agg): convergence, runtime and fixed-budget ECDFs, ERT, CD diagram, win rates.

Figures are built with :class:`matplotlib.figure.Figure` directly, never through ``pyplot``'s
global state, so drawing works headless and in Hydra callbacks. Every function returns the
figure; :func:`save` writes it in each requested format (PNG at ``dpi``, PDF and SVG as
vector graphics). Every optimiser is drawn in its :mod:`~metaopt.analysis.style` (colour,
marker, line style and readable label, fixed by name), passed in as ``styles``; a name not
in ``styles`` gets :func:`~metaopt.analysis.style.style_for` of its name.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatterSciNotation, LogLocator

from metaopt.analysis import metrics, tables
from metaopt.analysis.ranking import RankingTests
from metaopt.analysis.style import DIVERGING_CMAP, Style, style_for

FORMATS = ("png", "svg", "pdf")
"""Figure formats :func:`save` writes."""

PAPER_RC: dict[Any, Any] = {"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none"}
"""Settings for vector output: TrueType (Type 42) fonts in PDF, editable text in SVG."""

PNG_COMPRESS_LEVEL = 1
"""zlib level of the PNGs: level 1 writes them several times faster than the default 6, files somewhat larger."""

MARK_EVERY = 0.1
"""Spacing of the markers on lines, as a fraction of the axes diagonal (log axes included)."""


LINE_PLOT_MARGINS = {"left": 0.85, "right": 0.15, "bottom": 0.6, "top": 0.62}
"""Inches around the axes of the 7 x 4.5 in line plots: room for the tick labels, the axis labels and a
two-line title. Fixed margins instead of matplotlib's constrained layout, which measured every tick label
again at each draw and doubled the time of writing a figure."""


def _figure(width: float, height: float, fixed: bool = False) -> tuple[Figure, Axes]:
    """A figure and its axes; ``fixed``: the axes at :data:`LINE_PLOT_MARGINS`, else constrained layout."""
    fig = Figure(figsize=(width, height), layout=None if fixed else "constrained")
    FigureCanvasAgg(fig)
    if fixed:
        m = LINE_PLOT_MARGINS
        fig.subplots_adjust(
            left=m["left"] / width,
            right=1 - m["right"] / width,
            bottom=m["bottom"] / height,
            top=1 - m["top"] / height,
        )
    return fig, fig.add_subplot()


def save(
    fig: Figure,
    path: str | os.PathLike[str],
    dpi: int = 120,
    tight: bool = False,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Write ``fig`` once per format of ``formats`` (``png``, ``svg``, ``pdf``); return the paths.

    ``path`` is the file name with or without a suffix (the suffix is replaced per format);
    ``dpi`` sets the PNG's resolution (vector formats keep it only for embedded images);
    ``tight`` crops to all artists (the CD diagram's labels sit outside its axes). Fonts are
    embedded as TrueType in PDF (:data:`PAPER_RC`; publishers reject Type 3 fonts) and kept
    as text in SVG.
    """
    import matplotlib

    plain_log_labels(fig)
    stem = Path(path)
    if stem.suffix.lstrip(".").lower() in FORMATS:
        stem = stem.with_suffix("")
    out = []
    for f in formats:
        f = f.lower()
        if f not in FORMATS:
            raise ValueError(f"figure format must be one of {', '.join(FORMATS)}, got {f!r}")
        p = stem.with_name(f"{stem.name}.{f}")
        # fixed metadata: the same figure gives the same file bytes (no creation date)
        meta = {"png": {"Software": None}, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[f]
        extra = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if f == "png" else {}
        with matplotlib.rc_context(PAPER_RC):
            save_figure_atomic(
                fig, p, dpi=dpi, format=f, bbox_inches="tight" if tight else None, metadata=meta, **extra
            )
        out.append(p)
    return out


def save_figure_atomic(fig: Any, path: str | Path, **savefig: Any) -> Path:
    """``fig.savefig(path, **savefig)`` through :func:`metaopt.result.write_atomic`: the figure is
    rendered in memory and renamed into place, so a killed job never leaves half a PNG. Every figure
    file of metaopt is written here."""
    import io

    from metaopt.result import write_atomic

    p = Path(path)
    savefig.setdefault("format", p.suffix.lstrip(".").lower() or "png")
    buf = io.BytesIO()
    fig.savefig(buf, **savefig)
    write_atomic(p, buf.getvalue())
    return p


_SUPERSCRIPT = str.maketrans("0123456789-", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b")
_MATHTEXT_POWER = re.compile(r"\^\{([-0-9]+)\}")


class PlainLogFormatter(LogFormatterSciNotation):
    """matplotlib's log-axis labels (``10³``, ``2×10⁻³``, ``0.5``) as plain Unicode text, not mathtext:
    parsing mathtext was the largest single cost of drawing a report's figures (every tick label, every
    format, every size). Same ticks, same choice of labelled ticks, same notation."""

    def __call__(self, x: float, pos: int | None = None) -> str:
        text = super().__call__(x, pos)
        if not text.startswith("$"):
            return text
        body = text.removeprefix("$\\mathdefault{").removesuffix("}$")
        body = _MATHTEXT_POWER.sub(lambda m: m.group(1).translate(_SUPERSCRIPT), body)
        return body.replace("\\times", "\u00d7").replace("-", "\u2212")


def plain_log_labels(fig: Figure) -> None:
    """Swap the log and symlog axes' mathtext tick formatters of ``fig`` for :class:`PlainLogFormatter`;
    on a log axis spanning more than :data:`SPARSE_MINOR_DECADES` decades (where matplotlib labels no minor
    tick), minor ticks at 2 and 5 only instead of 2 ... 9: each tick is four artists to lay out and draw."""
    for ax in fig.axes:
        for axis, lims in ((ax.xaxis, ax.get_xlim), (ax.yaxis, ax.get_ylim)):
            for get, put in (
                (axis.get_major_formatter, axis.set_major_formatter),
                (axis.get_minor_formatter, axis.set_minor_formatter),
            ):
                f = get()
                if type(f) is LogFormatterSciNotation:
                    put(
                        PlainLogFormatter(
                            base=getattr(f, "_base", 10.0),
                            labelOnlyBase=f.labelOnlyBase,
                            minor_thresholds=f.minor_thresholds,
                            linthresh=getattr(f, "_linthresh", None),
                        )
                    )
            if axis.get_scale() == "log":
                lo, hi = sorted(lims())
                if lo > 0 and math.log10(hi / lo) > SPARSE_MINOR_DECADES:
                    axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))


SPARSE_MINOR_DECADES = 2.0
"""Decades a log axis spans above which its minor ticks are at 2 and 5 only (matplotlib labels none there)."""


def log_grid(n: int, points: int = 200) -> np.ndarray:
    """About ``points`` distinct integers from 1 to ``n``, log-spaced, ``n`` included."""
    return np.unique(np.round(np.geomspace(1, max(n, 1), points)).astype(int))


def _style(styles: Mapping[str, Style] | None, name: object) -> Style:
    return styles[str(name)] if styles and str(name) in styles else style_for(str(name))


def _line(s: Style, label: str | None = None) -> dict[str, Any]:
    kw = s.line_kwargs()
    kw.update(markevery=MARK_EVERY, markersize=5, linewidth=1.4)
    if label is not None:
        kw["label"] = label
    return kw


def _set_error_scale(ax: Axes, values: np.ndarray, axis: str = "y") -> str:
    """Log scale when every shown value is positive; symlog (linear near 0) otherwise."""
    v = values[np.isfinite(values)]
    setter = ax.set_yscale if axis == "y" else ax.set_xscale
    if v.size == 0 or np.all(v > 0):
        setter("log")
        return "log scale"
    pos = v[v > 0]
    setter("symlog", linthresh=float(pos.min()) if pos.size else 1e-8)
    return "symlog scale: linear near 0"


def target_text(targets: Iterable[float]) -> str:
    """``"11 targets dF = 1e+02, 1e+01, ..., 1e-08"`` (all of them when few)."""
    tg = sorted({float(t) for t in targets}, reverse=True)
    shown = [f"{t:.0e}" if float(f"{t:.0e}") == t else f"{t:g}" for t in tg]
    listed = ", ".join(shown) if len(shown) <= 4 else f"{shown[0]}, {shown[1]}, ..., {shown[-1]}"
    return f"{len(tg)} target{'s' if len(tg) != 1 else ''} dF = {listed}"


def convergence(runs: pd.DataFrame, title: str, budget: int, styles: Mapping[str, Style] | None = None) -> Figure:
    """Median and inter-quartile band of the best-so-far error against evaluations, one line per optimiser.

    ``runs`` are the successful jobs of one setting (``history`` = error histories); ``title``
    its readable name.
    """
    fig, ax = _figure(7.0, 4.5, fixed=True)
    grid = log_grid(budget)
    shown = []
    for opt, g in runs.groupby("optimizer", sort=True):
        s = _style(styles, opt)
        H = np.stack([metrics.error_at(h, grid) for h in g["history"]])  # (n_runs, n_grid)
        with np.errstate(invalid="ignore"):
            q25, med, q75 = np.nanquantile(np.where(np.isfinite(H), H, np.nan), [0.25, 0.5, 0.75], axis=0)
        ax.plot(grid, med, **_line(s, f"{s.label} (n={len(g)})"))
        ax.fill_between(grid, q25, q75, color=s.color, alpha=0.15, linewidth=0)
        shown.append(np.concatenate([q25, med, q75]))
    scale = _set_error_scale(ax, np.concatenate(shown) if shown else np.empty(0))
    ax.set_xscale("log")
    ax.set_xlabel("function evaluations (log scale)")
    ax.set_ylabel(f"best-so-far error f - f_opt ({scale})")
    ax.set_title(f"{title}\nmedian over seeds, band = 25-75 %", fontsize="medium")
    ax.grid(True, which="major", alpha=0.3)
    if shown:
        ax.legend(loc="best", fontsize="small")
    return fig


def runtime_ecdf(
    runs: pd.DataFrame,
    targets: Sequence[float],
    title: str,
    styles: Mapping[str, Style] | None = None,
) -> Figure:
    """COCO's runtime ECDF: fraction of (run, target) pairs solved against evaluations / dimension.

    ``runs`` are the jobs of one dimension (and one function group, where the suite has
    groups), failed jobs included (they solve nothing); targets are errors ``dF``, stated in
    the title beside ``title``.
    """
    fig, ax = _figure(7.0, 4.5, fixed=True)
    tg = np.asarray(targets, dtype=float)
    dims = pd.to_numeric(runs["dim"], errors="coerce").dropna()
    dim = int(dims.max()) if len(dims) else 1
    longest = pd.concat([runs["budget"], runs["n_evals"]]).astype("Float64").max()
    grid = log_grid(int(longest) if pd.notna(longest) else 1, 300)
    for opt, g in runs.groupby("optimizer", sort=True):
        s = _style(styles, opt)
        rt = np.stack([metrics.runtimes(h, tg) for h in g["history"]])
        ax.step(grid / dim, metrics.ecdf_of_runtimes(rt, grid), where="post", **_line(s, f"{s.label} ({len(g)} runs)"))
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(f"function evaluations / dimension (log scale; dimension {dim})")
    ax.set_ylabel("fraction of (run, target) pairs solved")
    n_fun = runs["setting"].nunique()
    ax.set_title(
        f"Runtime ECDF, {title}: {n_fun} setting(s)\n{target_text(tg)}",
        fontsize="medium",
    )
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


def ert_vs_target(ft: pd.DataFrame, title: str, styles: Mapping[str, Style] | None = None) -> Figure:
    """IOHanalyzer's ERT-versus-target plot of one setting: ERT (log) against the target error dF (log, decreasing).

    ``ft`` is the setting's part of :func:`~metaopt.analysis.tables.fixed_target_table`.
    Targets no run reached (infinite ERT) are left out of the line and listed in the legend.
    """
    fig, ax = _figure(7.0, 4.5, fixed=True)
    for opt, g in ft.groupby("optimizer", sort=True):
        s = _style(styles, opt)
        g = g.sort_values("target", ascending=False)
        ok = np.isfinite(g["ert"].to_numpy(dtype=float))
        missed = int((~ok).sum())
        label = s.label + (f" ({missed} target(s) not reached)" if missed else "")
        kw = _line(s, label)
        kw["markevery"] = None  # one marker per target
        ax.plot(g["target"].to_numpy(dtype=float)[ok], g["ert"].to_numpy(dtype=float)[ok], **kw)
    ax.set_xscale("log")
    ax.set_yscale("log")
    if len(ft):
        ax.set_xlim(float(ft["target"].max()) * 2, float(ft["target"].min()) / 2)  # harder targets to the right
    ax.set_xlabel("target error dF (log scale, harder to the right)")
    ax.set_ylabel("ERT: expected running time (evaluations)")
    ax.set_title(f"ERT against target: {title}", fontsize="medium")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


def fixed_budget_ecdf(
    runs: pd.DataFrame,
    fractions: Sequence[float],
    title: str,
    styles: Mapping[str, Style] | None = None,
    floor: float = 1e-8,
) -> Figure:
    """IOHanalyzer's fixed-budget ECDF of one setting: fraction of (run, budget) pairs with error <= x.

    ``runs`` are the successful jobs of one setting; the budgets are ``fractions`` of each
    run's budget (stated in the title). Errors below ``floor`` are drawn at ``floor`` on a log axis.
    """
    fig, ax = _figure(7.0, 4.5, fixed=True)
    errs = tables.errors_at_fractions(runs, fractions)  # (n_runs, k)
    finite = errs[np.isfinite(errs)]
    positive = finite.size == 0 or bool(runs["f_opt"].notna().all()) or bool(np.all(finite > 0))
    if positive:
        lo = max(float(finite.min()) if finite.size else floor, floor)
        hi = max(float(finite.max()) if finite.size else 1.0, lo * 10)
        xs = np.geomspace(lo, hi, 300)
    else:
        xs = np.linspace(float(finite.min()), float(finite.max()), 300)
    opts = runs["optimizer"].to_numpy()
    for opt in sorted(set(opts)):
        s = _style(styles, opt)
        e = errs[opts == opt].ravel()
        e = np.where(np.isnan(e), np.inf, e)
        if positive:
            e = np.maximum(e, floor)
        frac = np.searchsorted(np.sort(e), xs, side="right") / max(e.size, 1)
        ax.step(xs, frac, where="post", **_line(s, f"{s.label} ({int((opts == opt).sum())} runs)"))
    if positive:
        ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(
        "best-so-far error f - f_opt" + (f" (log scale; below {floor:g} drawn at {floor:g})" if positive else "")
    )
    ax.set_ylabel("fraction of (run, budget) pairs with error <= x")
    pct = ", ".join(f"{p:.0%}" for p in fractions)
    ax.set_title(f"Fixed-budget ECDF: {title}\nbudgets {pct} of the evaluation budget", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


def nonsignificant_groups(tests: RankingTests) -> list[tuple[int, int]]:
    """Maximal runs ``(i, j)`` (positions in mean-rank order, ``i < j``) whose every pair Nemenyi cannot separate."""
    if tests.nemenyi_p is None:
        return []
    names = list(tests.mean_ranks.index)
    p = tests.nemenyi_p.loc[names, names].to_numpy(dtype=float).copy()
    np.fill_diagonal(p, 1.0)
    k = len(names)
    groups: list[tuple[int, int]] = []
    for i in range(k):
        j = i
        while j + 1 < k and np.all(p[i : j + 2, i : j + 2] >= tests.alpha):
            j += 1
        if j > i and not any(a <= i and j <= b for a, b in groups):
            groups.append((i, j))
    return groups


def tie_groups(mean_ranks: pd.Series, tol: float = 1e-9) -> list[list[str]]:
    """Optimisers whose mean ranks are equal (within ``tol``), two or more per group, in rank order."""
    out: list[list[str]] = []
    for name, r in mean_ranks.items():
        if out and abs(float(mean_ranks[out[-1][0]]) - float(r)) <= tol:
            out[-1].append(str(name))
        else:
            out.append([str(name)])
    return [g for g in out if len(g) > 1]


def cd_diagram(tests: RankingTests, styles: Mapping[str, Style] | None = None) -> Figure:
    """Critical-difference diagram (Demšar 2006, Fig. 1): mean ranks on a scale with the CD bar drawn.

    Each optimiser has its own label row and elbow line (in its style's colour and marker), so
    tied mean ranks never hide one another; tied optimisers are joined by a bracket marked
    ``tie`` above the axis and their labels say ``tied``. Thick bars join optimisers the
    Nemenyi test cannot separate at ``alpha``; the bar above the axis is ``CD`` ranks long.
    Its labels sit outside the axes: save it with ``tight=True``.
    """
    if tests.nemenyi_p is None or tests.cd is None:
        raise ValueError(f"no post-hoc test to draw: {tests.skipped}")
    mr = tests.mean_ranks
    names = [str(n) for n in mr.index]
    k = len(names)
    cd = float(tests.cd)
    groups = nonsignificant_groups(tests)
    ties = tie_groups(mr)
    tied = {n for g in ties for n in g}
    left = names[: math.ceil(k / 2)]
    right = names[math.ceil(k / 2) :]
    rows = max(len(left), len(right))
    bar_gap, row_gap = 0.12, 0.3
    first_row = 0.25 + bar_gap * len(groups)
    fig, ax = _figure(7.5, 1.6 + 0.32 * rows + 0.1 * len(groups))
    lo, hi = 1.0, float(k)
    # the rank axis, ticks upwards, 1 (best) on the left
    ax.plot([lo, hi], [0, 0], color="black", linewidth=1.2)
    for t in range(1, k + 1):
        ax.plot([t, t], [0, 0.06], color="black", linewidth=1)
        ax.text(t, 0.09, str(t), ha="center", va="bottom", fontsize=9)
    for h in np.arange(1.5, k, 1.0):
        ax.plot([h, h], [0, 0.03], color="black", linewidth=0.6)
    # the CD scale bar
    y_cd = 0.55
    ax.plot([lo, lo + cd], [y_cd, y_cd], color="black", linewidth=1.5, gid="cd_bar")
    for end in (lo, lo + cd):
        ax.plot([end, end], [y_cd - 0.04, y_cd + 0.04], color="black", linewidth=1.5)
    ax.text(lo + cd / 2, y_cd + 0.06, f"CD = {cd:.2f}", ha="center", va="bottom", fontsize=9)
    # tie brackets just above the axis
    for g in ties:
        r = float(mr[g[0]])
        ax.annotate(
            f"tie x{len(g)}",
            xy=(r, 0.0),
            xytext=(r, 0.3),
            ha="center",
            fontsize=7,
            arrowprops={"arrowstyle": "-[", "lw": 0.8},
        )
    # non-significance bars below the axis
    for b, (i, j) in enumerate(groups):
        y = -0.15 - bar_gap * b
        x = [float(mr.iloc[i]) - 0.04, float(mr.iloc[j]) + 0.04]
        ax.plot(x, [y, y], color="black", linewidth=3.5, solid_capstyle="butt", gid="nonsignificant")
    # elbow lines and labels
    for side, members in (("left", left), ("right", right)):
        for row, name in enumerate(members if side == "left" else members[::-1]):
            s = _style(styles, name)
            r = float(mr[name])
            y = -(first_row + row_gap * row)
            x_end = lo - 0.25 if side == "left" else hi + 0.25
            ax.plot([r, r, x_end], [0, y, y], color=s.color, linewidth=1.2, linestyle="-")
            ax.plot([r], [y], marker=s.marker, color=s.color, markersize=7, linestyle="none")
            text = f"{s.label} ({r:.2f}{', tied' if name in tied else ''})"
            ax.text(
                x_end - 0.05 if side == "left" else x_end + 0.05,
                y,
                text,
                ha="right" if side == "left" else "left",
                va="center",
                fontsize=9,
                color="black",
            )
    ax.set_xlim(lo - 0.3, hi + 0.3)
    ax.set_ylim(-(first_row + row_gap * rows), 0.8)
    ax.axis("off")
    fr = f"Friedman p = {tests.friedman_p:.2g}" if tests.friedman_p is not None else ""
    iman = f", Iman-Davenport p = {tests.iman_davenport_p:.2g}" if tests.iman_davenport_p is not None else ""
    ax.set_title(
        f"Mean rank over {tests.n_settings} settings (1 = lowest median final error)\n"
        f"bars: no significant difference (Nemenyi, alpha = {tests.alpha:g}); {fr}{iman}",
        fontsize="medium",
    )
    return fig


def win_rate_heatmap(rate: pd.DataFrame, decided: pd.DataFrame, styles: Mapping[str, Style] | None = None) -> Figure:
    """Heatmap of pairwise win rates (row against column), optimisers ordered by mean win rate.

    Colour map :data:`~metaopt.analysis.style.DIVERGING_CMAP` (colour-blind safe), centred on 50 %.
    """
    order = rate.mean(axis=1).sort_values(ascending=False).index
    r = rate.loc[order, order].to_numpy(dtype=float)
    d = decided.loc[order, order].to_numpy(dtype=int)
    k = len(order)
    labels = [_style(styles, c).label for c in order]
    fig, ax = _figure(max(4.5, 0.9 * k + 3.0), max(3.5, 0.7 * k + 2.0))
    im = ax.imshow(r, cmap=DIVERGING_CMAP, vmin=0.0, vmax=1.0)
    for i in range(k):  # one label per cell
        for j in range(k):
            v = r[i, j]
            if i != j:
                dark = not np.isnan(v) and abs(v - 0.5) > 0.3
                ax.text(
                    j,
                    i,
                    "tied" if np.isnan(v) else f"{v:.0%}\n({d[i, j]})",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if dark else "black",
                )
    ax.set_xticks(range(k), labels, rotation=45, ha="right")
    ax.set_yticks(range(k), labels)
    ax.set_xlabel("opponent")
    ax.set_ylabel("optimiser")
    ax.set_title("Win rate over settings (lower mean error wins);\n(n) = settings decided", fontsize="medium")
    fig.colorbar(im, ax=ax, label="wins / (wins + losses)")
    return fig


__all__ = [
    "FORMATS",
    "cd_diagram",
    "convergence",
    "ert_vs_target",
    "fixed_budget_ecdf",
    "log_grid",
    "nonsignificant_groups",
    "runtime_ecdf",
    "save",
    "target_text",
    "tie_groups",
    "win_rate_heatmap",
]
