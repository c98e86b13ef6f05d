"""bbob results against COCO's best-2009 reference, from cocopp's own data.

COCO groups the 24 ``bbob`` functions in five: separable (f1-f5), low or moderate conditioning
(f6-f9), high conditioning and unimodal (f10-f14), multimodal with adequate global structure
(f15-f19) and multimodal with weak global structure (f20-f24). Its targets are the 51 values
``10**k`` for k from 2 down to -8 in steps of 0.2 (:data:`COCO_TARGETS`), which metaopt's own
report uses on a bbob sweep too.

:func:`reference_table` reads each optimiser's COCO data with cocopp (``pproc.DataSetList``) and
the best-2009 reference algorithm cocopp ships (``refalgs/best2009-bbob.tar.gz``, loaded by
``bestalg.load_reference_algorithm``; nothing is downloaded), and gives, per optimiser, function
group and dimension:

- ``aRT ratio @t``: the median over the group's functions of ``aRT / aRT_best2009`` at target
  ``Δf = t`` (``inf`` where the optimiser never reached it; COCO's average runtime: evaluations
  of all runs over the successful ones, ``DataSet.detERT``);
- ``ECDF area``: the area under the runtime ECDF over the group's (function, target) pairs, the
  51 targets, each pair counted at its aRT as cocopp draws best-2009 (whose data are aRTs), on
  ``log10(evaluations / dim)`` from 0 to ``log10(budget / dim)`` of the optimiser's runs, divided
  by that width: 1 when every target is reached at once, 0 when none is reached within the budget;
  ``best-2009 area``: the same for best-2009 over the same range.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from metaopt.errors import MetaoptError

COCO_TARGETS: tuple[float, ...] = tuple(float(10.0**k) for k in np.round(np.linspace(2, -8, 51), 10))
"""COCO's 51 targets Δf = 10^2, 10^1.8, ..., 10^-8."""

BBOB_GROUPS: dict[str, tuple[int, ...]] = {
    "separable": (1, 2, 3, 4, 5),
    "moderate": (6, 7, 8, 9),
    "ill-conditioned": (10, 11, 12, 13, 14),
    "multimodal": (15, 16, 17, 18, 19),
    "weakly structured": (20, 21, 22, 23, 24),
}
"""COCO's five function groups of the bbob suite."""

RATIO_TARGETS: tuple[float, ...] = (1e1, 1e-1, 1e-3, 1e-8)
"""Targets of the aRT-ratio columns by default."""

REFERENCE = "best2009"


def bbob_group(function: int) -> str:
    """The COCO group of bbob function ``function`` (1-24)."""
    for name, functions in BBOB_GROUPS.items():
        if function in functions:
            return name
    raise MetaoptError(f"bbob has functions 1-24, got {function!r}")


@contextlib.contextmanager
def _quiet() -> Any:
    """cocopp prints and warns while it reads (instances, loading messages)."""
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        yield


def _cocopp() -> Any:
    try:
        with _quiet():  # importing cocopp tries its online data archive, and warns offline
            import cocopp  # noqa: F401
            from cocopp import bestalg, pproc, testbedsettings
    except ImportError:
        raise MetaoptError(
            'the bbob reference comparison needs COCO\'s post-processing package cocopp: pip install "metaopt[coco]"'
        ) from None
    return pproc, bestalg, testbedsettings


def load_reference() -> dict[tuple[int, int], Any]:
    """cocopp's best-2009 reference algorithm: ``{(dim, function): BestAlgSet}``."""
    pproc, bestalg, testbedsettings = _cocopp()
    with _quiet():
        testbedsettings.load_current_testbed("bbob", pproc.TargetValues)
        name = testbedsettings.current_testbed.reference_algorithm_filename
        ref = bestalg.load_reference_algorithm(name, force=True)
    if not ref:
        raise MetaoptError(f"cocopp could not load its reference algorithm {name}")
    return dict(ref)


def load_datasets(folder: Path) -> list[Any]:
    """cocopp's data sets (one per function and dimension) of the COCO data under ``folder``."""
    pproc, _, testbedsettings = _cocopp()
    with _quiet():
        dsl = pproc.DataSetList(str(folder))
        testbedsettings.load_current_testbed("bbob", pproc.TargetValues)
    return list(dsl)


def _art(ds: Any, targets: Sequence[float]) -> np.ndarray:
    return np.asarray(ds.detERT(list(targets)), dtype=float)


def ecdf_area(arts: np.ndarray, dim: int, budget: float) -> float:
    """Normalised area under the ECDF of the aRTs ``arts`` (one per (function, target) pair) on
    ``log10(evals / dim)`` in ``[0, log10(budget / dim)]`` (module docstring)."""
    width = math.log10(budget / dim)
    if width <= 0 or arts.size == 0:
        return float("nan")
    x = np.log10(np.where(np.isfinite(arts), arts, np.inf) / dim).clip(min=0.0)
    # the ECDF is 1/n per pair from its x on: the area is the mean of the widths left after each x
    return float(np.mean(np.clip(width - x, 0.0, width)) / width)


def reference_table(
    folders: Mapping[str, Path],
    *,
    ratio_targets: Sequence[float] = RATIO_TARGETS,
    reference: Mapping[tuple[int, int], Any] | None = None,
) -> pd.DataFrame:
    """Per optimiser (a key of ``folders``: its COCO data), group and dimension: the median aRT
    ratios to best-2009, the ECDF area and best-2009's (module docstring). One row each."""
    ref = load_reference() if reference is None else reference
    rows = []
    for algorithm, folder in folders.items():
        datasets = load_datasets(folder)
        if not datasets:
            raise MetaoptError(f"no COCO data (.info files) under {folder}")
        by_dim: dict[int, list[Any]] = {}
        for ds in datasets:
            by_dim.setdefault(int(ds.dim), []).append(ds)
        for dim, dss in sorted(by_dim.items()):
            budget = float(max(np.max(ds.maxevals) for ds in dss))
            for group, functions in BBOB_GROUPS.items():
                mine = [ds for ds in dss if int(ds.funcId) in functions]
                if not mine:
                    continue
                row: dict[str, Any] = {"optimizer": algorithm, "dim": dim, "group": group, "functions": len(mine)}
                best = [ref[(dim, int(ds.funcId))] for ds in mine]
                for t in ratio_targets:
                    ratios = [_art(ds, [t])[0] / _art(b, [t])[0] for ds, b in zip(mine, best, strict=True)]
                    row[f"aRT ratio @{t:g}"] = float(np.median(ratios))
                row["ECDF area"] = ecdf_area(np.concatenate([_art(ds, COCO_TARGETS) for ds in mine]), dim, budget)
                row[f"{REFERENCE} area"] = ecdf_area(np.concatenate([_art(b, COCO_TARGETS) for b in best]), dim, budget)
                row["budget / dim"] = budget / dim
                rows.append(row)
    return pd.DataFrame(rows)


def table_markdown(table: pd.DataFrame) -> str:
    """The reference table as Markdown, one table per dimension."""
    from metaopt.analysis.markdown import markdown_table

    out = []
    for dim, t in table.groupby("dim", sort=True):
        budget = t["budget / dim"].iloc[0]
        out.append(f"### {dim}-D (budget {budget:g} x dim)\n")
        shown = t.drop(columns=["dim", "budget / dim"]).sort_values(["group", "ECDF area"], ascending=[True, False])
        out.append(markdown_table(shown))
    return "\n".join(out)


__all__ = [
    "BBOB_GROUPS",
    "COCO_TARGETS",
    "RATIO_TARGETS",
    "bbob_group",
    "ecdf_area",
    "load_datasets",
    "load_reference",
    "reference_table",
    "table_markdown",
]
