"""Benchmark analysis: load sweep results, tables, rankings, statistics, plots, the report.

Public API::

    from metaopt.analysis import load_results, build_report
    report = build_report(["multirun/2026-01-01/12-00-00"], out="report", latex=True)

Command line: ``python -m metaopt.report DIR [DIR ...] [--out OUTDIR] [--latex] [--targets ...]
[--formats png,svg,pdf] [--dpi 300] [--tie-floor 1e-8] [--ioh IOHDIR]``.
The definitions (COCO's ERT, Demšar's ranks, Iman-Davenport and critical difference, nevergrad's
win rates) are in the module docstrings of :mod:`~metaopt.analysis.metrics` and
:mod:`~metaopt.analysis.ranking`; the optimisers' plotting styles in :mod:`~metaopt.analysis.style`;
the tidy table and the IOHprofiler export in :mod:`~metaopt.analysis.export`; the report itself
is built by :mod:`~metaopt.analysis.build` (its command, :mod:`metaopt.report`).

Names are imported lazily (PEP 562): Hydra imports :mod:`metaopt.analysis.callback` at the
start of every run, which must not pay for pandas, scipy.stats and matplotlib.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from metaopt.analysis.build import Report, build_report
    from metaopt.analysis.export import tidy_table, write_ioh, write_tidy
    from metaopt.analysis.files import find_result_files
    from metaopt.analysis.load import Results, load_results
    from metaopt.analysis.metrics import DEFAULT_FRACTIONS, DEFAULT_TARGETS, error_at, ert, runtimes, success_rate
    from metaopt.analysis.ranking import TIE_FLOOR, iman_davenport, mean_ranks, rank_tests, win_rate_matrix
    from metaopt.analysis.style import Style, style_for, styles
    from metaopt.analysis.tables import final_error_matrix, fixed_budget_table, fixed_target_table, timing_table

_WHERE = {
    "tidy_table": "export",
    "write_ioh": "export",
    "write_tidy": "export",
    "TIE_FLOOR": "ranking",
    "iman_davenport": "ranking",
    "Style": "style",
    "style_for": "style",
    "styles": "style",
    "find_result_files": "files",
    "Results": "load",
    "load_results": "load",
    "DEFAULT_FRACTIONS": "metrics",
    "DEFAULT_TARGETS": "metrics",
    "ert": "metrics",
    "error_at": "metrics",
    "runtimes": "metrics",
    "success_rate": "metrics",
    "mean_ranks": "ranking",
    "rank_tests": "ranking",
    "win_rate_matrix": "ranking",
    "Report": "build",
    "build_report": "build",
    "final_error_matrix": "tables",
    "fixed_budget_table": "tables",
    "fixed_target_table": "tables",
    "timing_table": "tables",
}

__all__ = [
    "DEFAULT_FRACTIONS",
    "DEFAULT_TARGETS",
    "TIE_FLOOR",
    "Report",
    "Results",
    "Style",
    "build_report",
    "error_at",
    "ert",
    "final_error_matrix",
    "find_result_files",
    "fixed_budget_table",
    "fixed_target_table",
    "iman_davenport",
    "load_results",
    "mean_ranks",
    "rank_tests",
    "runtimes",
    "style_for",
    "styles",
    "success_rate",
    "tidy_table",
    "timing_table",
    "win_rate_matrix",
    "write_ioh",
    "write_tidy",
]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"metaopt.analysis.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'metaopt.analysis' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
