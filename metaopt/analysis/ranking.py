"""Rankings across settings: mean ranks, Friedman + Nemenyi, critical difference, win rates.

Statistics as in Demšar, "Statistical comparisons of classifiers over multiple data sets",
JMLR 7 (2006) 1-30: per setting (block) the optimisers are ranked by their median final error
(ties get the average rank, Sec. 3.2.2); the Friedman test checks whether the mean ranks differ;
the Nemenyi post-hoc test compares all pairs; two optimisers differ significantly when their
mean ranks differ by more than the critical difference ``CD = q_alpha sqrt(k (k + 1) / (6 N))``
(eq. after Sec. 3.2.2; ``q_alpha`` is the studentised range quantile divided by ``sqrt 2``).
Beside Friedman's chi-square the Iman-Davenport statistic is reported, which Demšar
recommends as less conservative (Sec. 3.2.2):
``F_F = (N - 1) chi2_F / (N (k - 1) - chi2_F)``, F-distributed with ``k - 1`` and
``(k - 1)(N - 1)`` degrees of freedom, where ``chi2_F = 12 N / (k (k + 1)) (sum_j R_j^2 - k (k + 1)^2 / 4)``
for mean ranks ``R_j`` (scipy's ``friedmanchisquare`` adds the correction for ties, which
vanishes without ties).

Precision floor: final errors below ``TIE_FLOOR = 1e-8`` count as equal (COCO's final
target: every run below it has solved the problem), applied by
:func:`metaopt.analysis.tables.final_error_matrix` before ranking.

The pairwise win-rate matrix is nevergrad's "fight" plot: for each setting the optimiser with
the lower mean error wins; ``win_rate[a, b] = wins / (wins + losses)`` of ``a`` against ``b``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

TIE_FLOOR = 1e-8
"""Errors below this count as equal in rankings, tests and win rates (COCO's final target 1e-8)."""


def friedman_chi2(mean_ranks: pd.Series | np.ndarray, n: int) -> float:
    """Friedman's statistic from the mean ranks ``R_j`` of ``k`` optimisers on ``n`` settings (Demšar eq. 2)."""
    r = np.asarray(mean_ranks, dtype=float)
    k = r.size
    return float(12.0 * n / (k * (k + 1)) * (np.sum(r**2) - k * (k + 1) ** 2 / 4.0))


def iman_davenport(chi2: float, n: int, k: int) -> tuple[float, float]:
    """Iman-Davenport ``(F_F, p)`` from Friedman's ``chi2`` over ``n`` settings and ``k`` optimisers.

    ``F_F = (n - 1) chi2 / (n (k - 1) - chi2)`` with ``(k - 1, (k - 1)(n - 1))`` degrees of
    freedom (Demšar 2006, Sec. 3.2.2). When every setting ranks the optimisers alike
    (``chi2 = n (k - 1)``) ``F_F`` is infinite and ``p = 0``.
    """
    denom = n * (k - 1) - chi2
    if denom <= 0:
        return math.inf, 0.0
    f = (n - 1) * chi2 / denom
    return float(f), float(stats.f.sf(f, k - 1, (k - 1) * (n - 1)))


def complete_blocks(matrix: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Drop settings where some optimiser was not run (``nan``); return the rest and notes."""
    missing = matrix.isna().any(axis=1)
    notes = [
        f"setting {s} left out of the rankings: no runs of {', '.join(matrix.columns[matrix.loc[s].isna()])}"
        for s in matrix.index[missing]
    ]
    return matrix[~missing], notes


def rank_matrix(matrix: pd.DataFrame) -> pd.DataFrame:
    """Rank of each optimiser (columns) within each setting (rows); 1 = lowest error, ties averaged."""
    if matrix.empty:
        return matrix.copy()
    r = stats.rankdata(matrix.to_numpy(dtype=float), axis=1, method="average")
    return pd.DataFrame(r, index=matrix.index, columns=matrix.columns)


def mean_ranks(matrix: pd.DataFrame) -> pd.Series:
    """Mean rank over settings of each optimiser, best (lowest) first."""
    return rank_matrix(matrix).mean(axis=0).sort_values(kind="stable").rename("mean_rank")


def seed_ranks(runs: pd.DataFrame, scores: pd.Series) -> pd.DataFrame:
    """Per setting, the mean over seeds of each optimiser's rank among the runs with that seed.

    ``scores`` is the final error of each job (``+inf`` for failed jobs), indexed like ``runs``.
    Only seeds that every optimiser of the setting ran count (a seed run by one optimiser alone
    would rank it first). Returns columns ``setting, optimizer, seed_rank`` (``nan`` without such seeds).
    """
    df = runs[["setting", "optimizer", "seed"]].assign(score=scores.to_numpy(dtype=float))
    n_opt = df.groupby("setting")["optimizer"].transform("nunique")
    n_here = df.groupby(["setting", "seed"], dropna=False)["optimizer"].transform("nunique")
    df["rank"] = df[n_here == n_opt].groupby(["setting", "seed"], dropna=False)["score"].rank(method="average")
    return df.groupby(["setting", "optimizer"], sort=True)["rank"].mean().rename("seed_rank").reset_index()


def win_rate_matrix(mean_errors: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Win rate of each optimiser (row) against each other (column) over settings.

    ``mean_errors`` is settings x optimisers (mean final error; ``nan`` = not run, such settings
    are skipped for the pairs concerned). Equal means are ties and count neither way.
    Returns ``(win_rate, n_decided)``: ``wins / (wins + losses)`` (``nan`` on the diagonal and
    where every setting tied) and ``wins + losses``.
    """
    e = mean_errors.to_numpy(dtype=float)  # (n_settings, k)
    a, b = e[:, :, None], e[:, None, :]
    both = ~np.isnan(a) & ~np.isnan(b)
    wins = ((a < b) & both).sum(axis=0)
    losses = ((a > b) & both).sum(axis=0)
    decided = wins + losses
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(decided > 0, wins / np.maximum(decided, 1), np.nan)
    np.fill_diagonal(rate, np.nan)
    cols = mean_errors.columns
    return pd.DataFrame(rate, index=cols, columns=cols), pd.DataFrame(decided, index=cols, columns=cols)


def critical_difference(k: int, n: int, alpha: float = 0.05) -> float:
    """Nemenyi critical difference of mean ranks for ``k`` optimisers on ``n`` settings (Demšar 2006)."""
    q = stats.studentized_range.ppf(1.0 - alpha, k, np.inf) / math.sqrt(2.0)
    return float(q * math.sqrt(k * (k + 1) / (6.0 * n)))


def nemenyi_p(ranks: pd.DataFrame) -> pd.DataFrame:
    """Nemenyi post-hoc p-values of a settings x optimisers matrix of ranks (Demšar 2006): the mean ranks'
    difference over its standard error, times sqrt(2), is a studentized range of k groups with infinite df."""
    n, k = ranks.shape
    mean = ranks.to_numpy(dtype=float).mean(axis=0)
    q = np.abs(mean[:, None] - mean[None, :]) / math.sqrt(k * (k + 1) / (6.0 * n))
    p = stats.studentized_range.sf(q * math.sqrt(2.0), k, np.inf)
    np.fill_diagonal(p, 1.0)
    return pd.DataFrame(p, index=ranks.columns, columns=ranks.columns)


@dataclass
class RankingTests:
    """Outcome of :func:`rank_tests`; ``skipped`` says why a test was not run (else ``None``)."""

    mean_ranks: pd.Series
    n_settings: int
    alpha: float
    friedman_statistic: float | None = None
    friedman_p: float | None = None
    iman_davenport_statistic: float | None = None
    iman_davenport_p: float | None = None
    nemenyi_p: pd.DataFrame | None = None
    cd: float | None = None
    wilcoxon_p: float | None = None
    skipped: str | None = None
    notes: list[str] = field(default_factory=list)


def rank_tests(matrix: pd.DataFrame, alpha: float = 0.05) -> RankingTests:
    """Friedman test and Nemenyi post-hoc on a complete settings x optimisers matrix.

    With two optimisers the Friedman test is not defined (scipy needs three groups); the
    Wilcoxon signed-rank test over settings is reported instead. Fewer than two settings or
    optimisers: nothing is tested and ``skipped`` says why.
    """
    n, k = matrix.shape
    res = RankingTests(mean_ranks=mean_ranks(matrix), n_settings=n, alpha=alpha)
    if k < 2:
        res.skipped = f"only {k} optimiser(s) with runs on every setting: nothing to compare"
        return res
    if n < 2:
        res.skipped = f"only {n} complete setting(s): a rank test needs at least 2 problem settings (blocks)"
        return res
    values = matrix.to_numpy(dtype=float)
    # infinities (all-failed optimisers) have ranks but break the tests' arithmetic: use the ranks
    ranks = rank_matrix(matrix).to_numpy()
    if k == 2:
        with np.errstate(invalid="ignore"):
            diff = values[:, 0] - values[:, 1]
        if not np.all(np.isfinite(diff)):  # an infinite (all-failed) error: compare by sign only
            diff = ranks[:, 0] - ranks[:, 1]
        if np.all(diff == 0):
            res.skipped = "the two optimisers tie on every setting: no test possible"
            return res
        res.wilcoxon_p = float(stats.wilcoxon(diff).pvalue)
        res.skipped = "Friedman/Nemenyi need at least 3 optimisers; Wilcoxon signed-rank test over settings instead"
        return res
    if np.all(ranks == ranks[:, :1]):
        res.skipped = "all optimisers tie on every setting: the Friedman statistic is undefined"
        return res
    fr = stats.friedmanchisquare(*ranks.T)
    res.friedman_statistic, res.friedman_p = float(fr.statistic), float(fr.pvalue)
    res.iman_davenport_statistic, res.iman_davenport_p = iman_davenport(res.friedman_statistic, n, k)
    res.nemenyi_p = nemenyi_p(pd.DataFrame(ranks, index=matrix.index, columns=matrix.columns))
    res.cd = critical_difference(k, n, alpha)
    if n < 10:
        res.notes.append(
            f"only {n} settings: the Friedman/Nemenyi tests have little power (Demšar 2006 suggests >= 10)"
        )
    return res


__all__ = [
    "TIE_FLOOR",
    "RankingTests",
    "complete_blocks",
    "critical_difference",
    "friedman_chi2",
    "iman_davenport",
    "mean_ranks",
    "nemenyi_p",
    "rank_matrix",
    "rank_tests",
    "seed_ranks",
    "win_rate_matrix",
]
