"""Accuracy of the HOD variants against the paper's pso and hod: IMU calibration and the standard suite.

Three parts (``--part``), each a Markdown table:

``accel``
    The shared Xsens recording, accelerometer ``model=tri9``, 20,000 evaluations, no
    polish: the residual RMS of ``||a|| - g`` over the static samples as a multiple of the
    floor, the residual of the Levenberg-Marquardt solution (``optimizer=lm``,
    ``cost=squared``), for ``cost=moments`` and ``cost=paper`` (the paper's mean sqrt
    fitness). Target: the best HOD variant <= 1.02 x floor on >= 9/10 seeds on both costs.
``gyro``
    The 9-parameter gravity-direction gyro problem (``imu_gyro method=gravity``, with the
    LM accelerometer calibration), 10,000 evaluations: RMS direction residual per
    transition as a multiple of LM's. Each evaluation costs ~15 ms here, so few seeds.
``suite``
    Every shifted function of problems/functions (sphere ... styblinski_tang) in 10-D and
    30-D, budget ``budget_per_dim * dim`` (default 1,000 x dim), final error ``f - f_opt``;
    mean ranks (median error over seeds per setting) by metaopt.analysis.ranking with the
    Friedman test and the Nemenyi critical difference.

Everything runs in-process through ``metaopt.minimize`` (unit-cube search space, default
hyperparameters), g = 9.81744 m/s^2.

Usage::

    python benchmarks/bench_hod_variants.py --part accel --seeds 10 --out benchmarks/results/hod_variants_accel.md
    python benchmarks/bench_hod_variants.py --part gyro --gyro-seeds 2 --out ...
    python benchmarks/bench_hod_variants.py --part suite --suite-seeds 15 --out ...
    python benchmarks/bench_hod_variants.py --quick        # a short run of every part
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np
import pandas as pd
from _imu_common import GRAVITY, header, table, write_output, xsens_files

import metaopt
from metaopt.analysis.ranking import rank_tests
from problems.functions import STANDARD_FUNCTIONS

TOLERANCE = 1.02
VARIANTS = ("hod_adaptive", "hod_annealed")
PAPER = ("hod", "pso")
SUITE_FUNCTIONS = STANDARD_FUNCTIONS  # every shifted standard function of problems/functions
SUITE_OPTIMIZERS = ("hod_adaptive", "hod_annealed", "hod", "pso", "pyswarms_gbest", "scipy_de", "ng_cma")


def lm_local() -> metaopt.Optimizer:
    return metaopt.get_optimizer("lm", restarts=False)


def _summary(ratios: list[float]) -> list[str]:
    ok = sum(r <= TOLERANCE for r in ratios)
    return [
        f"{statistics.median(ratios):.4f}",
        f"{min(ratios):.4f}",
        f"{max(ratios):.4f}",
        f"{ok}/{len(ratios)}",
    ]


def lm_accel(files: dict[str, str]) -> tuple[float, Any]:
    """The floor: LM's residual RMS(||a|| - g) on the squared cost, and its solution."""
    sq = metaopt.get_problem("imu_accel", model="tri9", cost="squared", gravity=GRAVITY, static_k=6.0, **files)
    lm = metaopt.minimize(sq, lm_local(), budget=5000, seed=0)
    return sq.static_norm_rms(lm.x), lm.x


def accel_part(
    files: dict[str, str],
    seeds: int,
    budget: int,
    optimizers: tuple[str, ...],
    costs: tuple[str, ...] = ("moments", "paper"),
) -> str:
    floor, _ = lm_accel(files)
    rows: list[list[Any]] = []
    verdicts: dict[str, dict[str, int]] = {}
    for cost in costs:
        prob = metaopt.get_problem("imu_accel", model="tri9", cost=cost, gravity=GRAVITY, static_k=6.0, **files)
        for opt in optimizers:
            t0 = time.perf_counter()
            ratios = [
                prob.static_norm_rms(metaopt.minimize(prob, opt, budget=budget, seed=s).x) / floor for s in range(seeds)
            ]
            wall = (time.perf_counter() - t0) / seeds
            rows.append([opt, cost, seeds, budget, f"{wall:.1f}", *_summary(ratios)])
            verdicts.setdefault(opt, {})[cost] = sum(r <= TOLERANCE for r in ratios)
            print(" | ".join(str(c) for c in rows[-1]), flush=True)
    cols = ["optimizer", "cost", "seeds", "budget", "wall s/run", "median ratio", "min", "max", "seeds ≤ 1.02"]
    text = (
        f"## Accelerometer (tri9), {budget} evaluations, no polish\n\n"
        f"Floor: LM (`optimizer=lm`, `cost=squared`, no restarts) residual RMS(‖a‖-g) = {floor:.6f} m/s². "
        "Ratio = the run's RMS(‖a‖-g) over the static samples / floor; seeds 0..n-1.\n\n"
    )
    text += table(cols, rows)
    need = int(np.ceil(0.9 * seeds))
    lines = []
    for opt in optimizers:
        v = verdicts[opt]
        ok = all(v[c] >= need for c in v)
        lines.append(
            f"- {opt}: "
            + ", ".join(f"{c} {v[c]}/{seeds}" for c in costs)
            + ": "
            + ("**target reached**" if ok else "target not reached")
        )
    text += f"\nTarget ≤ {TOLERANCE} x floor on ≥ {need}/{seeds} seeds on every cost run:\n\n" + "\n".join(lines) + "\n"
    return text


def gyro_part(files: dict[str, str], acc_x: Any, seeds: int, budget: int, optimizers: tuple[str, ...]) -> str:
    prob = metaopt.get_problem("imu_gyro", method="gravity", gravity=GRAVITY, acc_params=list(acc_x), **files)
    lm = metaopt.minimize(prob, lm_local(), budget=5000, seed=0, x0=prob.initial_guess())

    def rms(x: Any) -> float:
        return float(np.sqrt(np.mean(prob.direction_residuals_deg(x) ** 2)))

    floor = rms(lm.x)
    rows = []
    for opt in optimizers:
        t0 = time.perf_counter()
        ratios = [rms(metaopt.minimize(prob, opt, budget=budget, seed=s).x) / floor for s in range(seeds)]
        wall = (time.perf_counter() - t0) / seeds
        rows.append([opt, seeds, budget, f"{wall:.0f}", *_summary(ratios)])
        print(" | ".join(str(c) for c in rows[-1]), flush=True)
    cols = ["optimizer", "seeds", "budget", "wall s/run", "median ratio", "min", "max", "seeds ≤ 1.02"]
    text = (
        f"## Gyroscope, gravity direction (9 parameters), {budget} evaluations, no polish\n\n"
        f"Floor: LM (no restarts, from the problem's initial guess) RMS direction residual = {floor:.4f}° per "
        "transition, with the LM accelerometer calibration (tri9, squared). Ratio = the run's RMS / floor.\n\n"
    )
    return text + table(cols, rows)


def _suite_error(task: tuple[str, int, int, str, int]) -> float:
    """One run of the suite: final error f - f_opt of ``opt`` on ``fn`` in ``dim`` D, seed ``seed``."""
    fn, dim, budget, opt, seed = task
    prob = metaopt.get_problem(fn, dim=dim)
    f_opt = float(prob.f_opt) if prob.f_opt is not None else 0.0
    return float(metaopt.minimize(prob, opt, budget=budget, seed=seed).f - f_opt)


def suite_part(
    seeds: int,
    dims: tuple[int, ...],
    per_dim: int,
    optimizers: tuple[str, ...],
    functions: tuple[str, ...],
    workers: int = 1,
) -> str:
    cells = [(fn, dim, opt) for dim in dims for fn in functions for opt in optimizers]
    tasks = [(fn, dim, per_dim * dim, opt, s) for fn, dim, opt in cells for s in range(seeds)]
    t0 = time.perf_counter()
    if workers > 1:  # independent runs in worker processes (each run is seeded, so the same numbers)
        import multiprocessing

        with multiprocessing.get_context("fork").Pool(workers) as pool:
            errors = pool.map(_suite_error, tasks, chunksize=1)
    else:
        errors = [_suite_error(t) for t in tasks]
    wall = time.perf_counter() - t0
    records = []
    for i, (fn, dim, opt) in enumerate(cells):
        errs = errors[i * seeds : (i + 1) * seeds]
        records.append({"setting": f"{fn}-{dim}D", "optimizer": opt, "median": float(np.median(errs))})
        print(f"{fn}-{dim}D {opt} median error {records[-1]['median']:.3g}", flush=True)
    df = pd.DataFrame(records)
    matrix = df.pivot(index="setting", columns="optimizer", values="median")[list(optimizers)]
    tests = rank_tests(matrix)
    rows = [[s, *(f"{matrix.loc[s, o]:.3g}" for o in optimizers)] for s in matrix.index]
    text = (
        f"## Standard suite: {len(functions)} shifted functions x dims {list(dims)}, "
        f"budget {per_dim} x dim, {seeds} seeds ({len(tasks)} runs, {wall / 60:.1f} min with {workers} "
        f"worker process{'es' if workers > 1 else ''})\n\nMedian final error f - f_opt over seeds:\n\n"
    )
    text += table(["setting", *optimizers], rows)
    ranks = tests.mean_ranks
    text += "\nMean rank (1 = best; per setting ranked by median error, ties averaged):\n\n"
    text += table(["optimizer", "mean rank"], [[o, f"{r:.2f}"] for o, r in ranks.items()])
    if tests.skipped:
        text += f"\nRank tests skipped: {tests.skipped}\n"
    else:
        text += (
            f"\nFriedman chi² = {tests.friedman_statistic:.2f}, p = {tests.friedman_p:.2g}; Nemenyi critical "
            f"difference CD = {tests.cd:.2f} (alpha {tests.alpha}, {tests.n_settings} settings, "
            f"{len(optimizers)} optimisers).\n"
        )
        best = ranks.index[0]
        text += f"Best mean rank: {best} ({ranks.iloc[0]:.2f}); "
        text += "; ".join(
            f"{o} {'differs significantly' if abs(r - ranks.iloc[0]) > (tests.cd or 0) else 'within CD'} "
            f"({r - ranks.iloc[0]:+.2f})"
            for o, r in ranks.iloc[1:].items()
        )
        text += ".\n"
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--part", choices=("accel", "gyro", "suite", "all"), default="all")
    parser.add_argument("--seeds", type=int, default=10, help="seeds of the accelerometer part")
    parser.add_argument("--accel-optimizers", default=",".join((*VARIANTS, *PAPER)), help="comma-separated")
    parser.add_argument("--accel-costs", default="moments,paper", help="comma-separated: moments, paper")
    parser.add_argument("--gyro-seeds", type=int, default=2)
    parser.add_argument("--gyro-optimizers", default="hod_adaptive,pso", help="comma-separated")
    parser.add_argument("--suite-seeds", type=int, default=15)
    parser.add_argument("--suite-dims", default="10,30", help="comma-separated")
    parser.add_argument("--budget-per-dim", type=int, default=1000)
    parser.add_argument("--suite-functions", default=",".join(SUITE_FUNCTIONS), help="comma-separated subset")
    parser.add_argument("--workers", type=int, default=1, help="processes for the suite's runs")
    parser.add_argument("--quick", action="store_true", help="2 seeds, small budgets: a smoke run")
    parser.add_argument("--out", help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    acc_budget, gyro_budget = 20_000, 10_000
    if args.quick:
        args.seeds, args.gyro_seeds, args.suite_seeds, args.suite_dims = 2, 1, 2, "10"
        acc_budget, gyro_budget, args.budget_per_dim = 4000, 500, 300
    parts = [header("HOD variants against the paper's optimisers")]
    if args.quick:
        parts.append("**Quick run** (--quick): 2 seeds, small budgets; not the targets' figures.\n")
    print("\n".join(parts), flush=True)
    if args.part in ("accel", "all"):
        accel_opts = tuple(o for o in args.accel_optimizers.split(",") if o)
        costs = tuple(c for c in args.accel_costs.split(",") if c)
        parts.append(accel_part(xsens_files(), args.seeds, acc_budget, accel_opts, costs))
    if args.part in ("gyro", "all"):
        files = xsens_files()
        opts = tuple(o for o in args.gyro_optimizers.split(",") if o)
        parts.append(gyro_part(files, lm_accel(files)[1], args.gyro_seeds, gyro_budget, opts))
    if args.part in ("suite", "all"):
        dims = tuple(int(d) for d in args.suite_dims.split(","))
        functions = tuple(f for f in args.suite_functions.split(",") if f)
        parts.append(suite_part(args.suite_seeds, dims, args.budget_per_dim, SUITE_OPTIMIZERS, functions, args.workers))
    print("\n".join(parts[1:]), flush=True)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
