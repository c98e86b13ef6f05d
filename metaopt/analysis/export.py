"""A sweep's results for other tools: one tidy table, and IOHprofiler's files for IOHanalyzer.

Tidy table (:func:`tidy_table`, written by :func:`write_tidy` as ``results_tidy.csv``, and
``results_tidy.parquet`` when pyarrow is installed). One row per job and per recorded
evaluation; an evaluation is *recorded* when the best-so-far error improved there, and the
first and the last evaluation of every run are always recorded (IOHprofiler's "improvement"
trigger), so the best-so-far error after any ``t`` evaluations is the value of the last row
with ``evaluation <= t``. A failed job has one row, with ``evaluation`` and ``best_error``
empty. Columns:

=================  ==========================================================================
``job``            job number within the table (0, 1, ...), the same for all rows of a job
``setting``        benchmark setting id, e.g. ``rastrigin-d10-i1``
``title``          readable setting name, e.g. ``Rastrigin, 10-D, shifted, instance 1``
``problem``        problem registry name
``function``       the problem without dimension and instance, e.g. ``rastrigin`` or ``cec2013_f5``
``dim``            dimension
``instance``       problem instance (empty when the problem has none)
``optimizer``      optimiser label (registry name plus the hyperparameters that vary)
``seed``           seed of the run
``budget``         evaluation budget of the job
``status``         ``ok`` or ``failed``
``f_opt``          known optimum (empty when unknown: then errors are raw objective values)
``n_evals``        evaluations the job spent
``final_error``    best error of the job (``f - f_opt``)
``evaluation``     1-based evaluation count of this record
``best_error``     best-so-far error ``f - f_opt`` after ``evaluation`` evaluations
                   (``inf`` before the first finite value)
=================  ==========================================================================

IOHprofiler export (:func:`write_ioh`): the layout of the ``ioh`` package's ``Analyzer``
logger, which IOHanalyzer reads (upload the folder zipped) and so do ``iohinspector``'s
``DataManager.add_folder`` and IOHanalyzer's R package::

    OUTDIR/<optimizer>/IOHprofiler_f<id>_<function>.json    meta data: one per function
    OUTDIR/<optimizer>/data_f<id>_<function>/IOHprofiler_f<id>_DIM<d>.dat

Each ``.dat`` file holds the runs of one function and dimension, each run starting with the
header line ``evaluations raw_y`` and then one line per recorded evaluation (as above), the
first at evaluation 1. ``raw_y`` is the best-so-far *error* ``f - f_opt`` (the raw ``f`` where
``f_opt`` is unknown), minimised (``maximization: false``). A function's id is the same in every
export (:func:`function_id`), so exports loaded together do not collide; the instance is metaopt's problem instance
(1 where the problem has none); ``best.x`` is the best point from the job's ``result.json``. Failed jobs
are left out (the return value counts them).
"""

from __future__ import annotations

import io
import json
import os
import re
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from metaopt.analysis.names import setting_info
from metaopt.result import write_atomic

TIDY_COLUMNS = (
    "job",
    "setting",
    "title",
    "problem",
    "function",
    "dim",
    "instance",
    "optimizer",
    "seed",
    "budget",
    "status",
    "f_opt",
    "n_evals",
    "final_error",
    "evaluation",
    "best_error",
)
"""Columns of :func:`tidy_table`, documented in the module docstring."""

IOH_VERSION = "0.4.2"
"""The ``version`` written into the IOHprofiler meta files: the ioh release whose logger layout this follows."""


def recorded(history: np.ndarray) -> np.ndarray:
    """0-based indices of the recorded evaluations of a best-so-far history: improvements, first and last."""
    h = np.asarray(history, dtype=float)
    if h.size == 0:
        return np.empty(0, dtype=int)
    keep = np.zeros(h.size, dtype=bool)
    keep[0] = keep[-1] = True
    keep[1:] |= h[1:] < h[:-1]
    return np.flatnonzero(keep)


def tidy_table(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs of :func:`~metaopt.analysis.load.load_results` as one long table (see the module docstring)."""
    info = setting_info(runs) if len(runs) else pd.DataFrame(columns=["title", "function"])
    titles: dict[Any, Any] = info["title"].to_dict()
    funcs: dict[Any, Any] = info["function"].to_dict()
    parts = []
    records: list[dict[str, Any]] = [{str(k): v for k, v in r.items()} for r in runs.to_dict("records")]
    for job, row in enumerate(records):
        h = np.asarray(row["history"], dtype=float)
        idx = recorded(h) if row["status"] == "ok" else np.empty(0, dtype=int)
        n = max(len(idx), 1)
        part = pd.DataFrame(
            {
                "job": np.full(n, job),
                "evaluation": pd.array(idx + 1 if len(idx) else [None], dtype="Int64"),
                "best_error": h[idx] if len(idx) else [np.nan],
            }
        )
        for c in ("setting", "problem", "dim", "instance", "optimizer", "seed", "budget", "status", "f_opt", "n_evals"):
            part[c] = row[c]
        part["title"] = str(titles.get(row["setting"], row["setting"]))
        part["function"] = str(funcs.get(row["setting"], row["problem"]))
        part["final_error"] = row["error"]
        parts.append(part)
    if not parts:
        return pd.DataFrame(columns=list(TIDY_COLUMNS))
    out = pd.concat(parts, ignore_index=True)[list(TIDY_COLUMNS)]
    for c in ("dim", "instance", "seed", "budget", "n_evals"):
        out[c] = out[c].astype("Int64")
    for c in ("f_opt", "final_error", "best_error"):
        out[c] = pd.to_numeric(out[c], errors="coerce").astype(float)
    return out


def write_tidy(runs: pd.DataFrame, out: str | os.PathLike[str]) -> tuple[list[Path], str | None]:
    """Write ``results_tidy.csv`` (and ``.parquet`` with pyarrow) into ``out``; return the paths and a note."""
    out_dir = Path(out)
    table = tidy_table(runs)
    csv = out_dir / "results_tidy.csv"
    write_atomic(csv, table.to_csv(index=False))
    paths = [csv]
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return paths, "pyarrow is not installed: the tidy table is written as CSV only (pip install 'metaopt[parquet]')"
    pq = out_dir / "results_tidy.parquet"
    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    write_atomic(pq, buf.getvalue())  # as every file of a report: whole or not at all
    paths.append(pq)
    return paths, None


def _slug(s: object) -> str:
    return re.sub(r"[^A-Za-z0-9.=-]+", "_", str(s)).strip("_") or "x"


def _best_x(path: object) -> list[float]:
    """The best point ``x`` from the job's ``result.json`` (``[]`` when it cannot be read)."""
    try:
        x = json.loads(Path(str(path)).read_text(encoding="utf-8")).get("x")
        return [float(v) for v in x] if isinstance(x, list) else []
    except (OSError, ValueError, TypeError, AttributeError):
        return []


def _int_or(v: Any, default: int) -> int:
    return default if v is None or v is pd.NA or (isinstance(v, float) and np.isnan(v)) else int(v)


def _value(v: float) -> str:
    return "inf" if v == np.inf else f"{v:.10g}"


# fixed ids of the built-in functions: never renumbered (a new function takes a new number)
_FUNCTION_IDS = {
    "sphere": 1,
    "ellipsoid": 2,
    "bent_cigar": 3,
    "rosenbrock": 4,
    "rastrigin": 5,
    "ackley": 6,
    "griewank": 7,
    "schwefel": 8,
    "styblinski_tang": 9,
    "imu_accel": 50,
    "imu_gyro": 51,
}
_VARIANT_OFFSETS = {"unshifted": 100, "rotated": 200}


def function_id(function: str) -> int:
    """IOHprofiler's function id of a function key (:func:`metaopt.analysis.names.function_key`), the same in
    every export: a built-in's fixed number (+100 unshifted, +200 rotated), 1000 + F for CEC-2013's F, and for
    any other function 10000 + a hash of its name (CRC-32, stable across runs and machines)."""
    for name, number in _FUNCTION_IDS.items():
        if function == name or function.startswith(name + "_"):
            tags = function[len(name) :].strip("_").split("_") if function != name else []
            if all(t in _VARIANT_OFFSETS for t in tags):
                return number + sum(_VARIANT_OFFSETS[t] for t in tags)
    m = re.fullmatch(r"cec2013_f(\d+)", function)
    if m:
        return 1000 + int(m.group(1))
    return 10000 + zlib.crc32(function.encode()) % 90000


def write_ioh(runs: pd.DataFrame, out: str | os.PathLike[str]) -> tuple[list[Path], int]:
    """Write the successful jobs of ``runs`` in IOHprofiler's format under ``out``.

    Returns the files written and the number of failed jobs left out. See the module docstring.
    """
    out_dir = Path(out)
    ok = runs[runs["status"] == "ok"]
    info = setting_info(runs) if len(runs) else pd.DataFrame(columns=["function"])
    functions = sorted({str(info.loc[s, "function"]) for s in ok["setting"].unique()})
    fid = {f: function_id(f) for f in functions}
    if len(set(fid.values())) < len(fid):  # two hashed names on one id (odds 1 in 90000 a pair): keep them apart
        taken: set[int] = set()
        for f in functions:
            while fid[f] in taken:
                fid[f] += 1
            taken.add(fid[f])
    files: list[Path] = []
    frame = ok.assign(
        _function=[str(info.loc[s, "function"]) for s in ok["setting"]],
        _dim=pd.to_numeric(ok["dim"], errors="coerce").fillna(0).astype(int),
    )
    for (opt, function), g in frame.groupby(["optimizer", "_function"], sort=True):
        algo_dir = out_dir / _slug(opt)
        name = _slug(function)
        data_dir = f"data_f{fid[str(function)]}_{name}"
        scenarios = []
        for dim, gd in g.groupby("_dim", sort=True):
            rel = f"{data_dir}/IOHprofiler_f{fid[str(function)]}_DIM{dim}.dat"
            lines: list[str] = []
            meta_runs = []
            for row in gd.sort_values(["setting", "seed"], kind="stable").itertuples(index=False):
                h = np.asarray(row.history, dtype=float)
                if h.size == 0:
                    continue
                idx = recorded(h)
                lines.append("evaluations raw_y")
                lines += [f"{i + 1} {_value(h[i])}" for i in idx]
                best = int(np.argmin(h)) if np.isfinite(h).any() else h.size - 1
                meta_runs.append(
                    {
                        "instance": _int_or(row.instance, 1),
                        "evals": int(h.size),
                        "best": {
                            "evals": best + 1,
                            "y": float(h[best]) if np.isfinite(h[best]) else None,
                            "x": _best_x(row.path),
                        },
                    }
                )
            if not meta_runs:
                continue
            path = algo_dir / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, "\n".join(lines) + "\n")
            files.append(path)
            scenarios.append({"dimension": _int_or(dim, 0), "path": rel, "runs": meta_runs})
        if not scenarios:
            continue
        meta = {
            "version": IOH_VERSION,
            "suite": "metaopt",
            "function_id": fid[str(function)],
            "function_name": str(function),
            "maximization": False,
            "algorithm": {"name": str(opt), "info": "metaopt; raw_y = best-so-far error f - f_opt"},
            "attributes": ["evaluations", "raw_y"],
            "scenarios": scenarios,
        }
        jpath = algo_dir / f"IOHprofiler_f{fid[str(function)]}_{name}.json"
        write_atomic(jpath, json.dumps(meta, indent=1))
        files.append(jpath)
    return files, int((runs["status"] != "ok").sum())


__all__ = ["IOH_VERSION", "TIDY_COLUMNS", "recorded", "tidy_table", "write_ioh", "write_tidy"]
