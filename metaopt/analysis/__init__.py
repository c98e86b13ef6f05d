"""Benchmark analysis: load sweep results, tables, rankings, statistics, plots, the report.

Public API::

    from metaopt.analysis import load_results, build_report
    report = build_report(["multirun/2026-01-01/12-00-00"], out="report", latex=True)

Command line: ``python -m metaopt.report DIR [DIR ...] [--out OUTDIR] [--latex] [--targets ...]``.
The definitions (COCO's ERT, Demšar's ranks and critical difference, nevergrad's win rates)
are in the module docstrings of :mod:`~metaopt.analysis.metrics` and :mod:`~metaopt.analysis.ranking`.
"""

from metaopt.analysis.load import Results, find_result_files, load_results
from metaopt.analysis.metrics import DEFAULT_FRACTIONS, DEFAULT_TARGETS, error_at, ert, runtimes, success_rate
from metaopt.analysis.ranking import mean_ranks, rank_tests, win_rate_matrix
from metaopt.analysis.report import Report, build_report
from metaopt.analysis.tables import final_error_matrix, fixed_budget_table, fixed_target_table, timing_table

__all__ = [
    "DEFAULT_FRACTIONS",
    "DEFAULT_TARGETS",
    "Report",
    "Results",
    "build_report",
    "error_at",
    "ert",
    "final_error_matrix",
    "find_result_files",
    "fixed_budget_table",
    "fixed_target_table",
    "load_results",
    "mean_ranks",
    "rank_tests",
    "runtimes",
    "success_rate",
    "timing_table",
    "win_rate_matrix",
]
