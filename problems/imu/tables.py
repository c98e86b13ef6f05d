"""The seed paper's Tables 2 and 3 rebuilt from a sweep, beside the identifiable formulations.

Sinha and Maurya (PSO and HOD calibration) print, for PSO (Table 2) and HOD (Table 3), the
12 parameters of Eq. 10 / 15 in the order ``[b_x, b_y, b_z, s_x, s_y, s_z, a_yz, a_zy, a_xz,
a_zx, a_xy, a_yx]``, one column for the accelerometer and one for the gyroscope. This module
collects the ``result.json`` files of a sweep (``conf/experiment/paper_tables.yaml``) and
writes the same layout, one table per optimiser:

* **paper formulation**: ``imu_accel`` with ``model=paper12`` and ``imu_gyro`` with
  ``method=paper``; values are the fitted parameters as printed by the paper.
* **identifiable formulations**: ``imu_accel`` with ``model=tri9`` (Tedaldi et al. 2014),
  written in the paper's ``K = S M`` form (``s_i = K_ii``, ``M = S^-1 K``, so
  ``a_xz = a_xy = a_yx = 0`` by the choice of frame), and ``imu_gyro`` with
  ``method=gravity`` (bias = still-period mean) or ``gravity_bias``, whose parameters
  are already in that form, in the calibrated accelerometer frame.

Each cell is the **median over seeds** with the **spread** ``max - min`` over seeds; on
synthetic data the truth (for the identifiable formulations: the truth expressed in the
same frame and gauge, from the problems' ``solution_report``) and the error
``median - truth`` stand beside it. A summary table gives the cost and the residuals.

Rebuild from a finished sweep: ``python -m problems.imu.tables SWEEP_DIR [--out DIR]``;
the sweep's Hydra callback (:class:`problems.imu.tables_callback.PaperTablesCallback`) does it when
the multirun ends; this module needs no Hydra.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.record import RESULT_FILE, RunRecord
from metaopt.result import write_atomic
from metaopt.space import FloatArray
from problems.imu.fit.methods import gyro_method
from problems.imu.fit.reports import AccelSolution, GyroSolution
from problems.imu.judge.verdict import Verdict
from problems.imu.model.triad import PAPER12_NAMES, TRI9_NAMES, Kb_to_paper12, tri_K, triad_model

log = logging.getLogger(__name__)

ROWS = PAPER12_NAMES
SENSORS = ("accelerometer", "gyroscope")
FORMULATIONS = ("paper", "identifiable")
PAPER_TABLE_NUMBER = {"pso": 2, "hod": 3}
DEFAULT_OUT = "paper_tables"
UNITS = {
    "b": "raw unit (counts)",
    "s": "(m/s^2 | rad/s) per raw unit",
    "a": "1",
}

MEANING = """\
**What these numbers do and do not mean.** The paper's accelerometer cost (Eq. 9) sees the
matrix `K = S M` only through `K^T K`: `||R K (y - b)|| = ||K (y - b)||` for every rotation
`R`, so 3 of the 12 directions are exactly flat. The biases and `K^T K` (6 numbers) are
determined; the individual scales and misalignments of Tables 2 and 3 are one point of a
valley of equal cost, and different seeds or optimisers stop at different points of it
(read the spread{acc_note}). The paper's gyroscope fitness (Eq. 14, the norm against the Earth rate
7.292e-5 rad/s) is degenerate for a MEMS gyro: its noise is far above the Earth rate and
during motion `||omega||` is not the Earth rate at all, so the minimum is reached by shrinking
the scale{gyro_note}, not by the true calibration; its column is not a calibration.
The identifiable formulations fix both: the accelerometer with the upper-triangular
misalignment of Tedaldi et al. (ICRA 2014; the body frame is the accelerometer frame, so
`a_xz = a_xy = a_yx = 0` by construction, 9 parameters), the gyroscope by integrating it
between static poses and matching the gravity directions (bias = mean raw gyro over the
initial still period, not fitted; 9 parameters, in the calibrated accelerometer frame, where
its truth is expressed too). Their estimates are measurements: compare them with the truth.
"""


@dataclass(frozen=True)
class Estimate:
    """One job's estimate in the paper's 12-parameter layout.

    Attributes
    ----------
    sensor, formulation, optimizer : str
        ``accelerometer``/``gyroscope``, ``paper``/``identifiable``, optimiser label (``pso``, ``lm``, ``pso+lm``).
    seed : int
    values, truth : (12,) arrays (truth None without a known truth)
        Rows in :data:`ROWS` order.
    f : float or None
        Best cost.
    residual : float or None
        Accelerometer: RMS of ``||a|| - g`` over static samples (m/s^2); gyroscope: RMS
        gravity-direction residual per transition (degrees).
    scale_over_nominal : float or None
        Paper gyroscope method: mean fitted scale / nominal scale (the degeneracy shows here).
    invariant_error : float or None
        Accelerometer on synthetic data: ``||K^T K - K_t^T K_t|| / ||K_t^T K_t||``, what the norm cost determines.
    source, problem : str
        Data source and problem variant (e.g. ``imu_accel(model=paper12, cost=paper)``).
    evals : int
    verdict : str or None
        The run's quality verdict (``at the noise floor``, ``close``, ...).
    floor_ratio : float or None
        Residual over the noise floor predicted for the recording.
    """

    sensor: str
    formulation: str
    optimizer: str
    seed: int
    values: FloatArray
    truth: FloatArray | None
    f: float | None
    residual: float | None
    scale_over_nominal: float | None
    invariant_error: float | None
    source: str
    problem: str
    evals: int
    verdict: str | None = None
    floor_ratio: float | None = None


def _vector(d: dict[str, Any] | None) -> FloatArray | None:
    return None if d is None else np.array([float(d[n]) for n in ROWS])


def _tri9_to_paper12(p: Any) -> FloatArray:
    """Paper-layout parameters (12,) of tri9 parameters (9, list or name -> value dict)."""
    v = np.array([float(p[n]) for n in TRI9_NAMES]) if isinstance(p, dict) else np.asarray(p, dtype=float)
    K, b = tri_K(v[None, :])
    return np.asarray(Kb_to_paper12(K, b)[0])


def estimate_of(record: RunRecord) -> Estimate | None:
    """The :class:`Estimate` of one successful run record, or None if it is not an IMU job."""
    if not record.ok or record.result is None:
        return None
    prob = record.config.get("problem") or {}
    name = record.problem
    x = np.asarray(record.result.x, dtype=float)
    son: float | None = None
    if name == "imu_accel":
        acc = record.solution_as(AccelSolution)
        if acc is None:
            return None
        sensor, model = "accelerometer", acc.model
        if not triad_model(model).identifiable:  # the paper's 12 parameters, as printed
            formulation, values, truth = "paper", x, _vector(acc.truth_paper12)
        else:
            formulation, values = "identifiable", _tri9_to_paper12(x)
            truth = None if acc.truth_tri9 is None else _tri9_to_paper12(acc.truth_tri9)
        residual, invariant_error, judged = acc.static_norm_rms_m_s2, acc.KtK_relative_error, acc.verdict
        variant = f"imu_accel(model={model}, cost={acc.cost})"
    elif name == "imu_gyro":
        gyro = record.solution_as(GyroSolution)
        if gyro is None:
            return None
        sensor, method = "gyroscope", gyro.method
        values = np.asarray(_vector(gyro.gyro_params12))
        if gyro_method(method).earth_rate:  # the paper's Earth-rate fitness
            formulation, truth = "paper", _vector(gyro.truth_params12_sensor_frame)
            son = None if gyro.scale_over_nominal is None else float(np.mean(gyro.scale_over_nominal))
        else:
            formulation, truth = "identifiable", _vector(gyro.truth_params12)
        residual, invariant_error, judged = gyro.direction_residual_rms_deg, None, gyro.verdict
        variant = f"imu_gyro(method={method})"
    else:
        return None
    if values.shape != (12,):
        return None
    polish = record.config.get("polish")
    opt = str(record.optimizer)
    return Estimate(
        sensor=sensor,
        formulation=formulation,
        optimizer=f"{opt}+{polish}" if polish else opt,
        seed=record.seed or 0,
        values=values,
        truth=truth,
        f=record.result.f,
        residual=None if residual is None else float(residual),
        scale_over_nominal=son,
        invariant_error=invariant_error,
        source=str(prob.get("data", "")),
        problem=variant,
        evals=record.result.n_evals,
        verdict=None if judged is None else judged.verdict,
        floor_ratio=judged.ratio if isinstance(judged, Verdict) else None,
    )


def load_estimates(sweep: str | Path) -> tuple[list[Estimate], int]:
    """Estimates of every successful IMU job under ``sweep`` (recursively), and the number of failed IMU jobs."""
    root = Path(sweep)
    if not root.is_dir():
        raise MetaoptError(f"{root} is not a directory; give the sweep directory of the paper_tables experiment")
    found, failed = [], 0
    for path in sorted(root.rglob(RESULT_FILE)):
        try:
            record = RunRecord.load(path)
        except MetaoptError as exc:
            log.warning("skipping unreadable %s", exc)
            continue
        est = estimate_of(record)
        if est is not None:
            found.append(est)
        elif not record.ok and str(record.problem or "").startswith("imu_"):
            failed += 1
    if not found:
        raise MetaoptError(
            f"no successful imu_accel / imu_gyro result.json under {root}; run "
            "python -m metaopt -m +experiment=paper_tables first"
        )
    return found, failed


# -- aggregation ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Cell:
    """Median, spread (max - min) over seeds, truth and error of 12 parameters for one sensor."""

    median: FloatArray
    spread: FloatArray
    truth: FloatArray | None
    n_seeds: int
    estimates: tuple[Estimate, ...]

    @property
    def error(self) -> FloatArray | None:
        return None if self.truth is None else self.median - self.truth


def aggregate(estimates: Sequence[Estimate]) -> Cell:
    """Median and spread over the seeds of one (sensor, formulation, optimiser)."""
    V = np.stack([e.values for e in estimates])
    truths = [e.truth for e in estimates if e.truth is not None]
    truth = np.median(np.stack(truths), axis=0) if truths else None
    return Cell(np.median(V, axis=0), V.max(axis=0) - V.min(axis=0), truth, len(estimates), tuple(estimates))


def cells(estimates: Sequence[Estimate]) -> dict[tuple[str, str], dict[str, Cell]]:
    """``{(formulation, optimizer): {sensor: Cell}}``."""
    groups: dict[tuple[str, str, str], list[Estimate]] = {}
    for e in estimates:
        groups.setdefault((e.formulation, e.optimizer, e.sensor), []).append(e)
    out: dict[tuple[str, str], dict[str, Cell]] = {}
    for (form, opt, sensor), es in sorted(groups.items()):
        out.setdefault((form, opt), {})[sensor] = aggregate(sorted(es, key=lambda e: e.seed))
    return out


# -- rendering -------------------------------------------------------------------------------
def _columns(group: dict[str, Cell]) -> list[tuple[str, str]]:
    cols = []
    for sensor in SENSORS:
        if sensor not in group:
            continue
        parts = ["median", "spread"] + (["truth", "error"] if group[sensor].truth is not None else [])
        cols += [(sensor, p) for p in parts]
    return cols


def table_rows(group: dict[str, Cell]) -> tuple[list[str], list[list[Any]]]:
    """Header and 12 rows (floats at full precision) of one table."""
    cols = _columns(group)
    header = ["parameter", "unit"] + [f"{s}_{p}" for s, p in cols]
    rows = []
    for i, name in enumerate(ROWS):
        row: list[Any] = [name, UNITS[name[0]]]
        for sensor, part in cols:
            arr = getattr(group[sensor], part)
            row.append(float(arr[i]))
        rows.append(row)
    return header, rows


def table_csv(group: dict[str, Cell]) -> str:
    header, rows = table_rows(group)
    lines = [",".join(header)] + [",".join([r[0], f'"{r[1]}"'] + [repr(v) for v in r[2:]]) for r in rows]
    return "\n".join(lines) + "\n"


def _fmt(v: float, part: str) -> str:
    return f"{v:.3g}" if part in ("spread", "error") else f"{v:.6g}"


def table_markdown(group: dict[str, Cell]) -> str:
    cols = _columns(group)
    head = ["parameter"] + [f"{s[:5]}. {p}" for s, p in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + ["---:"] * len(cols)) + "|"]
    for i, name in enumerate(ROWS):
        vals = [_fmt(float(getattr(group[s], p)[i]), p) for s, p in cols]
        lines.append(f"| {name} | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def _median_or_none(values: Sequence[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def summary_rows(all_cells: dict[tuple[str, str], dict[str, Cell]]) -> list[dict[str, Any]]:
    """One row per (formulation, optimiser, sensor): seeds, evaluations, median cost and residual."""
    rows = []
    for (form, opt), group in all_cells.items():
        for sensor, cell in group.items():
            es = cell.estimates
            truth_note = "truth" if cell.truth is not None else "no truth"
            rows.append(
                {
                    "formulation": form,
                    "optimizer": opt,
                    "sensor": sensor,
                    "problem": sorted({e.problem for e in es})[0] if len({e.problem for e in es}) == 1 else "mixed",
                    "seeds": cell.n_seeds,
                    "evaluations": int(np.median([e.evals for e in es])),
                    "median_f": _median_or_none([e.f for e in es]),
                    "median_residual": _median_or_none([e.residual for e in es]),
                    "residual_unit": "m/s^2 (RMS ||a|| - g, static)"
                    if sensor == "accelerometer"
                    else "deg (RMS direction residual per transition)",
                    "median_scale_over_nominal": _median_or_none([e.scale_over_nominal for e in es]),
                    "median_KtK_relative_error": _median_or_none([e.invariant_error for e in es]),
                    "median_floor_ratio": _median_or_none([e.floor_ratio for e in es]),
                    "verdicts": _verdict_counts([e.verdict for e in es]),
                    "data": ", ".join(sorted({e.source for e in es})) + f" ({truth_note})",
                }
            )
    return rows


def _verdict_counts(verdicts: Sequence[str | None]) -> str:
    """``"3 at the noise floor, 2 close"``: how many seeds got each verdict, most common first."""
    counts: dict[str, int] = {}
    for v in verdicts:
        counts[v or "no verdict"] = counts.get(v or "no verdict", 0) + 1
    return ", ".join(f"{n} {v}" for v, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def _summary_markdown(rows: list[dict[str, Any]]) -> str:
    head = (
        "| formulation | optimiser | sensor | problem | seeds | evals | median f | median residual | unit "
        "| residual / floor | verdicts | K^T K rel. error | scale / nominal |"
    )
    lines = [head, "|---|---|---|---|---:|---:|---:|---:|---|---:|---|---:|---:|"]

    def num(v: float | None) -> str:
        return "-" if v is None else f"{v:.4g}"

    for r in rows:
        unit = r["residual_unit"].replace("|", "\\|")  # a pipe would end the Markdown cell
        lines.append(
            f"| {r['formulation']} | {r['optimizer']} | {r['sensor']} | {r['problem']} | {r['seeds']} | "
            f"{r['evaluations']} | {num(r['median_f'])} | {num(r['median_residual'])} | {unit} | "
            f"{num(r['median_floor_ratio'])} | {r['verdicts']} | "
            f"{num(r['median_KtK_relative_error'])} | {num(r['median_scale_over_nominal'])} |"
        )
    return "\n".join(lines)


def _summary_csv(rows: list[dict[str, Any]]) -> str:
    keys = list(rows[0]) if rows else []
    out = [",".join(keys)]
    for r in rows:
        out.append(",".join("" if r[k] is None else f'"{r[k]}"' if isinstance(r[k], str) else repr(r[k]) for k in keys))
    return "\n".join(out) + "\n"


def _title(form: str, opt: str) -> tuple[str, str]:
    """(heading, file stem) of a table."""
    if form == "paper":
        n = PAPER_TABLE_NUMBER.get(opt)
        if n is not None:
            return f"Table {n} ({opt.upper()}): the paper's 12-parameter formulation", f"table{n}_{opt}"
        return f"The paper's 12-parameter formulation, {opt.upper()}", f"paper_{opt}"
    return f"Identifiable formulations (accelerometer tri9, gyroscope gravity directions), {opt.upper()}", (
        f"identifiable_{opt}"
    )


def _meaning(all_cells: dict[tuple[str, str], dict[str, Cell]]) -> str:
    """The paragraph on what the tables mean, with this sweep's spread of s_x and gyro scale shrinkage."""
    acc_spread = [
        (opt, float(c["accelerometer"].spread[3]), float(c["accelerometer"].median[3]))
        for (form, opt), c in all_cells.items()
        if form == "paper" and "accelerometer" in c and c["accelerometer"].n_seeds > 1
    ]
    acc_note = ""
    if acc_spread:
        opt, spread, med = acc_spread[0]
        acc_note = f"; here s_x by {opt} spreads over {spread:.3g} around {med:.4g}"
    son = [
        e.scale_over_nominal
        for (form, _), c in all_cells.items()
        if form == "paper" and "gyroscope" in c
        for e in c["gyroscope"].estimates
        if e.scale_over_nominal is not None
    ]
    gyro_note = f" (here to a median {np.median(son):.3g} of the nominal scale)" if son else ""
    return MEANING.format(acc_note=acc_note, gyro_note=gyro_note)


def build_tables(sweep: str | Path, out: str | Path | None = None) -> list[Path]:
    """Write the tables of the sweep in ``out`` (default ``<sweep>/paper_tables``); return the files written.

    ``paper_tables.md`` (every table, the summary and the paragraph on their meaning), one
    ``.md`` and one ``.csv`` per table (``table2_pso``, ``table3_hod``, ``identifiable_<opt>``),
    and ``summary.csv``.
    """
    sweep = Path(sweep)
    outdir = sweep / DEFAULT_OUT if out is None else Path(out)
    estimates, failed = load_estimates(sweep)
    all_cells = cells(estimates)
    order = sorted(all_cells, key=lambda k: (FORMULATIONS.index(k[0]), PAPER_TABLE_NUMBER.get(k[1], 9), k[1]))
    written: list[Path] = []
    doc = [
        "# The seed paper's Tables 2 and 3, reproduced",
        "",
        f"Sweep: `{sweep}`. Rows in the paper's order (Eq. 10 and 15). Each cell: the **median over seeds**; "
        "`spread` = max - min over seeds; on synthetic data `truth` and `error` = median - truth. Biases in the "
        "recording's raw units (counts for the synthetic data), scales in m/s^2 (accelerometer) or rad/s "
        "(gyroscope) per raw unit, misalignments dimensionless.",
        "",
    ]
    if failed:
        doc += [f"**{failed} IMU job(s) failed** and are not in the tables (see their result.json).", ""]
    for key in order:
        title, stem = _title(*key)
        md = f"## {title}\n\n{table_markdown(all_cells[key])}\n"
        for name, text in ((f"{stem}.md", md), (f"{stem}.csv", table_csv(all_cells[key]))):
            write_atomic(outdir / name, text)
            written.append(outdir / name)
        doc += [md]
    ordered = {k: all_cells[k] for k in order}
    rows = summary_rows(ordered)
    doc += ["## Cost and residuals", "", _summary_markdown(rows), "", _meaning(ordered)]
    write_atomic(outdir / "summary.csv", _summary_csv(rows))
    write_atomic(outdir / "paper_tables.md", "\n".join(doc))
    return [outdir / "paper_tables.md", *written, outdir / "summary.csv"]


# -- command line -------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> None:
    """``python -m problems.imu.tables SWEEP_DIR [--out DIR]``; bad input: one line, exit code 2."""
    p = argparse.ArgumentParser(prog="python -m problems.imu.tables", description=__doc__.split("\n")[0])
    p.add_argument("sweep", help="sweep directory of python -m metaopt -m +experiment=paper_tables")
    p.add_argument("--out", default=None, help=f"output directory (default SWEEP/{DEFAULT_OUT})")
    args = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        files = build_tables(args.sweep, args.out)
    except MetaoptError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    print(files[0].read_text())
    print("written  " + ", ".join(str(f) for f in files))


if __name__ == "__main__":
    main()
