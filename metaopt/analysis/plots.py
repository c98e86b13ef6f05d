"""Benchmark figures (matplotlib, Agg, PNG): convergence, runtime ECDF, CD diagram, win rates.

Figures are built with :class:`matplotlib.figure.Figure` directly, never through ``pyplot``'s
global state, so drawing works headless and in Hydra callbacks. Every function returns the
figure; :func:`save` writes it as PNG.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from metaopt.analysis import metrics
from metaopt.analysis.ranking import RankingTests


def _figure(width: float, height: float) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def save(fig: Figure, path: str | os.PathLike[str], dpi: int = 120, tight: bool = False) -> None:
    """Write ``fig`` as a PNG file; ``tight`` crops to all artists (the CD diagram's labels sit outside its axes)."""
    fig.savefig(path, dpi=dpi, format="png", bbox_inches="tight" if tight else None)


def log_grid(n: int, points: int = 200) -> np.ndarray:
    """About ``points`` distinct integers from 1 to ``n``, log-spaced, ``n`` included."""
    return np.unique(np.round(np.geomspace(1, max(n, 1), points)).astype(int))


def _set_error_scale(ax: Axes, values: np.ndarray) -> str:
    """Log y when every shown value is positive; symlog (linear near 0) otherwise."""
    v = values[np.isfinite(values)]
    if v.size == 0 or np.all(v > 0):
        ax.set_yscale("log")
        return "log scale"
    pos = v[v > 0]
    ax.set_yscale("symlog", linthresh=float(pos.min()) if pos.size else 1e-8)
    return "symlog scale: linear near 0"


def convergence(runs: pd.DataFrame, setting: str, budget: int) -> Figure:
    """Median and inter-quartile band of the best-so-far error against evaluations, one line per optimiser.

    ``runs`` are the successful jobs of one setting (``history`` = error histories).
    """
    fig, ax = _figure(7.0, 4.5)
    grid = log_grid(budget)
    shown = []
    for opt, g in runs.groupby("optimizer", sort=True):
        H = np.stack([metrics.error_at(h, grid) for h in g["history"]])  # (n_runs, n_grid)
        with np.errstate(invalid="ignore"):
            q25, med, q75 = np.nanquantile(np.where(np.isfinite(H), H, np.nan), [0.25, 0.5, 0.75], axis=0)
        (line,) = ax.plot(grid, med, label=f"{opt} (n={len(g)})")
        ax.fill_between(grid, q25, q75, color=line.get_color(), alpha=0.2, linewidth=0)
        shown.append(np.concatenate([q25, med, q75]))
    scale = _set_error_scale(ax, np.concatenate(shown) if shown else np.empty(0))
    ax.set_xscale("log")
    ax.set_xlabel("function evaluations (log scale)")
    ax.set_ylabel(f"best-so-far error f - f_opt ({scale})")
    ax.set_title(f"Convergence on {setting}: median over seeds, band = 25-75 %")
    ax.grid(True, which="major", alpha=0.3)
    if shown:
        ax.legend(loc="best", fontsize="small")
    return fig


def runtime_ecdf(runs: pd.DataFrame, targets: Sequence[float]) -> Figure:
    """ECDF of runtimes: fraction of (run, target) pairs solved against evaluations, one line per optimiser.

    Pooled over all settings in ``runs``; failed jobs solve nothing. Targets are errors ``dF``.
    """
    fig, ax = _figure(7.0, 4.5)
    tg = np.asarray(targets, dtype=float)
    longest = pd.concat([runs["budget"], runs["n_evals"]]).astype("Float64").max()
    grid = log_grid(int(longest) if pd.notna(longest) else 1, 300)
    for opt, g in runs.groupby("optimizer", sort=True):
        rt = np.stack([metrics.runtimes(h, tg) for h in g["history"]])
        ax.step(grid, metrics.ecdf_of_runtimes(rt, grid), where="post", label=f"{opt} ({len(g)} runs)")
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("function evaluations (log scale)")
    ax.set_ylabel("fraction of (run, target) pairs solved")
    n_set = runs["setting"].nunique()
    ax.set_title(f"Runtime ECDF over {n_set} setting(s), {tg.size} targets dF = {tg.max():g} ... {tg.min():g}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


def cd_diagram(tests: RankingTests) -> Figure:
    """Critical-difference diagram: mean ranks, bars join optimisers the Nemenyi test cannot separate.

    Its labels sit outside the axes: save it with ``tight=True``.
    """
    import scikit_posthocs as sp

    if tests.nemenyi_p is None:
        raise ValueError(f"no post-hoc test to draw: {tests.skipped}")
    k = len(tests.mean_ranks)
    fig, ax = _figure(max(5.0, 0.8 * k), 1.2 + 0.35 * k)
    sp.critical_difference_diagram(tests.mean_ranks, tests.nemenyi_p, alpha=tests.alpha, ax=ax)
    ax.set_xlim(1.0, float(k))  # the whole rank scale, so distances read at their true size
    ax.set_xlabel("mean rank over settings (1 = lowest median final error)")
    ax.set_title(
        f"Critical difference diagram over {tests.n_settings} settings (bars: no significant difference)\n"
        f"Nemenyi alpha={tests.alpha:g}, CD={tests.cd:.2f} ranks; Friedman p={tests.friedman_p:.2g}",
        fontsize="medium",
    )
    return fig


def win_rate_heatmap(rate: pd.DataFrame, decided: pd.DataFrame) -> Figure:
    """Heatmap of pairwise win rates (row against column), optimisers ordered by mean win rate."""
    order = rate.mean(axis=1).sort_values(ascending=False).index
    r = rate.loc[order, order].to_numpy(dtype=float)
    d = decided.loc[order, order].to_numpy(dtype=int)
    k = len(order)
    fig, ax = _figure(max(4.5, 0.9 * k + 2.5), max(3.5, 0.7 * k + 1.8))
    im = ax.imshow(r, cmap="RdYlGn", vmin=0.0, vmax=1.0)
    for i in range(k):  # one label per cell
        for j in range(k):
            v = r[i, j]
            if i != j:
                ax.text(j, i, "tied" if np.isnan(v) else f"{v:.0%}\n({d[i, j]})", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(k), [str(c) for c in order], rotation=45, ha="right")
    ax.set_yticks(range(k), [str(c) for c in order])
    ax.set_xlabel("opponent")
    ax.set_ylabel("optimiser")
    ax.set_title("Win rate over settings (lower mean error wins);\n(n) = settings decided", fontsize="medium")
    fig.colorbar(im, ax=ax, label="wins / (wins + losses)")
    return fig


__all__ = ["cd_diagram", "convergence", "log_grid", "runtime_ecdf", "save", "win_rate_heatmap"]
