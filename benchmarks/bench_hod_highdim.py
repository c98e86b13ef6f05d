"""Does ``hod_scaled`` converge in higher dimensions? Shifted Sphere, the shifted suite and COCO's bbob.

Three parts (``--part``, default all), each a Markdown table:

``sphere``
    Shifted Sphere at 10, 20 and 40-D, budget 1,000 x dim, every seed: the final error
    ``f - f_opt`` of ``hod_scaled`` beside ``hod_adaptive`` and ``hod_annealed``.
    Target: ``hod_scaled`` below 1e-8 on every seed at every dimension.
``suite``
    Every shifted function of problems/functions in 10-D and 30-D, 1,000 x dim evaluations:
    median and range (min ... max) of the final error over seeds for ``hod_scaled``,
    ``hod_adaptive``, ``hod_annealed``, ``pso``, ``pyswarms_gbest`` and ``cma`` (pycma), and
    the mean rank of the medians with the Friedman test and Nemenyi critical difference.
``bbob``
    COCO's ``bbob`` suite (cocoex), all 24 functions, instances 1-5, dimensions 5, 10 and
    20, 1,000 x dim evaluations, the same optimisers but ``hod_annealed``. The error is
    ``max(f - f_opt, 1e-8)`` (COCO's final target: below it every run ties). Per dimension
    the mean rank over the 24 functions (each ranked by the median over the 5 instances),
    Friedman test and Nemenyi critical difference. Target: ``hod_scaled`` ranked ahead of
    ``pso`` and ``pyswarms_gbest`` and within the critical difference of ``cma``.

Each cocoex function is wrapped as a metaopt Problem (:class:`CocoProblem`) and run through
``metaopt.minimize`` (unit-cube search space, default hyperparameters, budget counted by
metaopt); ``f_opt`` is the function's value at the optimum cocoex reports
(``Problem._best_parameter("print")``, the only way cocoex 2.8 exposes it).

Usage::

    python benchmarks/bench_hod_highdim.py --seeds 5 --workers 2 --out benchmarks/results/hod_highdim.md
    python benchmarks/bench_hod_highdim.py --quick        # a short run of every part
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd
from _imu_common import header, table, write_output

import metaopt
from metaopt.analysis.ranking import rank_tests
from metaopt.problem import Problem
from metaopt.space import FloatArray
from problems.functions import STANDARD_FUNCTIONS

TARGET = 1e-8
SPHERE_OPTIMIZERS = ("hod_scaled", "hod_adaptive", "hod_annealed")
SUITE_OPTIMIZERS = ("hod_scaled", "hod_adaptive", "hod_annealed", "pso", "pyswarms_gbest", "cma")
BBOB_OPTIMIZERS = ("hod_scaled", "hod_adaptive", "pso", "pyswarms_gbest", "cma")
COCO_TARGET = 1e-8  # COCO's last target: errors below it are all "solved"


class CocoProblem(Problem):
    """One cocoex ``bbob`` function as a metaopt Problem (box [-5, 5]^d, ``f_opt`` known)."""

    def __init__(self, function: int, instance: int, dim: int) -> None:
        import cocoex

        suite = cocoex.Suite("bbob", "", f"dimensions:{dim} function_indices:{function} instance_indices:{instance}")
        self._fun = suite.get_problem(0)
        self._suite = suite  # keeps the problem's suite alive
        super().__init__(self._fun.lower_bounds, self._fun.upper_bounds, f_opt=self._optimum_value())

    def _optimum_value(self) -> float:
        cwd = os.getcwd()
        with tempfile.TemporaryDirectory() as tmp:  # cocoex writes x_opt to a file in the working directory
            os.chdir(tmp)
            try:
                self._fun._best_parameter("print")
                x_opt = np.loadtxt("._bbob_problem_best_parameter.txt", ndmin=1)
            finally:
                os.chdir(cwd)
        return float(self._fun(x_opt))

    def _evaluate(self, X: FloatArray) -> FloatArray:
        return np.array([self._fun(x) for x in X])


def _run(task: tuple[str, Any, int, str, int]) -> float:
    """One run: final error of ``opt``; ``kind`` 'fn' (problems/functions, key = (name, dim)) or 'bbob'."""
    kind, key, budget, opt, seed = task
    prob: Problem = metaopt.get_problem(key[0], dim=key[1]) if kind == "fn" else CocoProblem(*key)
    f_opt = float(prob.f_opt) if prob.f_opt is not None else 0.0
    return float(metaopt.minimize(prob, opt, budget=budget, seed=seed).f - f_opt)


def _map(fn: Callable[[Any], float], tasks: Sequence[Any], workers: int) -> list[float]:
    if workers > 1:  # independent seeded runs in worker processes: the same numbers as in one process
        import multiprocessing

        with multiprocessing.get_context("fork").Pool(workers) as pool:
            return pool.map(fn, tasks, chunksize=1)
    return [fn(t) for t in tasks]


def _rank_text(matrix: pd.DataFrame, optimizers: Sequence[str]) -> str:
    tests = rank_tests(matrix)
    ranks = tests.mean_ranks
    text = "\nMean rank (1 = best; per setting ranked by the median, ties averaged):\n\n"
    text += table(["optimizer", "mean rank"], [[o, f"{r:.2f}"] for o, r in ranks.items()])
    if tests.skipped:
        return text + f"\nRank tests skipped: {tests.skipped}\n"
    cd = tests.cd or 0.0
    text += (
        f"\nFriedman chi² = {tests.friedman_statistic:.2f}, p = {tests.friedman_p:.2g}; Nemenyi critical "
        f"difference CD = {cd:.2f} (alpha {tests.alpha}, {tests.n_settings} settings, {len(optimizers)} optimisers).\n"
    )
    if "hod_scaled" in ranks.index:
        own = ranks["hod_scaled"]
        text += "hod_scaled against the others: " + "; ".join(
            f"{o} {r - own:+.2f} ({'significant' if abs(r - own) > cd else 'within CD'})"
            for o, r in ranks.items()
            if o != "hod_scaled"
        )
        text += " (positive: hod_scaled ranks better).\n"
    return text


def sphere_part(
    seeds: int, dims: Sequence[int], per_dim: int, workers: int, optimizers: Sequence[str] = SPHERE_OPTIMIZERS
) -> str:
    tasks = [("fn", ("sphere", d), per_dim * d, o, s) for d in dims for o in optimizers for s in range(seeds)]
    t0 = time.perf_counter()
    errors = iter(_map(_run, tasks, workers))
    rows = []
    verdicts = []
    for d in dims:
        for o in optimizers:
            errs = [next(errors) for _ in range(seeds)]
            ok = sum(e < TARGET for e in errs)
            rows.append([f"sphere-{d}D", o, f"{np.median(errs):.3g}", f"{max(errs):.3g}", f"{ok}/{seeds}"])
            if o == "hod_scaled":
                verdicts.append(ok == seeds)
            print(f"sphere-{d}D {o} worst {max(errs):.3g}", flush=True)
    text = (
        f"## Shifted Sphere, budget {per_dim} x dim, {seeds} seeds ({time.perf_counter() - t0:.0f} s)\n\n"
        f"Final error f - f_opt; target: hod_scaled below {TARGET:g} on every seed.\n\n"
    )
    text += table(["setting", "optimizer", "median", "worst", f"< {TARGET:g}"], rows, "llrrr")
    text += f"\nTarget {'met' if all(verdicts) else '**not met**'} for hod_scaled at {list(dims)}-D.\n"
    return text


def _spread_table(kind: str, keys: Sequence[Any], names: Sequence[str], optimizers: Sequence[str], errs) -> tuple:
    records, rows = [], []
    for key, name in zip(keys, names, strict=True):
        cells = [name]
        for o in optimizers:
            e = errs[(key, o)]
            med = float(np.median(e))
            records.append({"setting": name, "optimizer": o, "median": med})
            cells.append(f"{med:.3g} [{min(e):.2g}, {max(e):.2g}]")
        rows.append(cells)
    matrix = pd.DataFrame(records).pivot(index="setting", columns="optimizer", values="median")[list(optimizers)]
    return table(["setting", *optimizers], rows), matrix


def suite_part(seeds: int, dims: Sequence[int], per_dim: int, functions: Sequence[str], workers: int) -> str:
    keys = [(fn, d) for d in dims for fn in functions]
    tasks = [("fn", k, per_dim * k[1], o, s) for k in keys for o in SUITE_OPTIMIZERS for s in range(seeds)]
    t0 = time.perf_counter()
    flat = iter(_map(_run, tasks, workers))
    errs = {(k, o): [next(flat) for _ in range(seeds)] for k in keys for o in SUITE_OPTIMIZERS}
    wall = time.perf_counter() - t0
    text = (
        f"## Shifted suite: {len(functions)} functions x dims {list(dims)}, budget {per_dim} x dim, {seeds} seeds "
        f"({len(tasks)} runs, {wall / 60:.1f} min, {workers} worker process(es))\n\n"
        "Final error f - f_opt: median [min, max] over seeds.\n\n"
    )
    tab, matrix = _spread_table("fn", keys, [f"{fn}-{d}D" for fn, d in keys], SUITE_OPTIMIZERS, errs)
    text += tab + _rank_text(matrix, SUITE_OPTIMIZERS)
    for d in dims:
        sub = matrix.loc[[f"{fn}-{d}D" for fn in functions]]
        text += f"\n{d}-D only:" + _rank_text(sub, SUITE_OPTIMIZERS)
    return text


def bbob_part(
    dims: Sequence[int], instances: Sequence[int], per_dim: int, functions: Sequence[int], workers: int
) -> str:
    text = (
        f"## COCO bbob: functions {functions[0]}-{functions[-1]}, instances {list(instances)}, "
        f"budget {per_dim} x dim\n\n"
        f"Error max(f - f_opt, {COCO_TARGET:g}); cells: median [min, max] over the instances (run i uses seed i).\n"
    )
    for d in dims:
        keys = [(f, i, d) for f in functions for i in instances]
        tasks = [("bbob", k, per_dim * d, o, k[1]) for k in keys for o in BBOB_OPTIMIZERS]
        t0 = time.perf_counter()
        flat = iter(_map(_run, tasks, workers))
        raw = {(k, o): max(next(flat), COCO_TARGET) for k in keys for o in BBOB_OPTIMIZERS}
        wall = time.perf_counter() - t0
        errs = {((f, d), o): [raw[((f, i, d), o)] for i in instances] for f in functions for o in BBOB_OPTIMIZERS}
        tab, matrix = _spread_table(
            "bbob", [(f, d) for f in functions], [f"f{f}-{d}D" for f in functions], BBOB_OPTIMIZERS, errs
        )
        text += f"\n### {d}-D ({len(tasks)} runs, {wall / 60:.1f} min)\n\n" + tab + _rank_text(matrix, BBOB_OPTIMIZERS)
        print(f"bbob {d}-D done in {wall:.0f} s", flush=True)
    return text


def _dims(text: str) -> tuple[int, ...]:
    return tuple(int(t) for t in text.split(","))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--part", choices=("sphere", "suite", "bbob", "all"), default="all")
    ap.add_argument("--seeds", type=int, default=5, help="seeds per setting (sphere, suite)")
    ap.add_argument("--sphere-optimizers", default=",".join(SPHERE_OPTIMIZERS), help="comma-separated")
    ap.add_argument("--per-dim", type=int, default=1000, help="budget per dimension")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--suite-dims", default="10,30", help="comma-separated dimensions of the suite part")
    ap.add_argument("--bbob-dims", default="5,10,20", help="comma-separated dimensions of the bbob part")
    ap.add_argument("--bbob-instances", type=int, default=5, help="bbob instances 1 ... N")
    ap.add_argument("--quick", action="store_true", help="a short run of every part")
    ap.add_argument("--out", help="write the Markdown here")
    args = ap.parse_args(argv)
    parts = [header("HOD in higher dimensions: hod_scaled against the HOD variants, PSO and CMA-ES")]
    quick = args.quick
    if args.part in ("sphere", "all"):
        parts.append(
            sphere_part(
                2 if quick else args.seeds,
                (10,) if quick else (10, 20, 40),
                args.per_dim,
                args.workers,
                tuple(o for o in args.sphere_optimizers.split(",") if o),
            )
        )
    if args.part in ("suite", "all"):
        fns = ("sphere", "ackley") if quick else STANDARD_FUNCTIONS
        parts.append(
            suite_part(
                2 if quick else args.seeds, (10,) if quick else _dims(args.suite_dims), args.per_dim, fns, args.workers
            )
        )
    if args.part in ("bbob", "all"):
        funcs = tuple(range(1, 4)) if quick else tuple(range(1, 25))
        parts.append(
            bbob_part(
                (5,) if quick else _dims(args.bbob_dims),
                tuple(range(1, 3 if quick else args.bbob_instances + 1)),
                args.per_dim,
                funcs,
                args.workers,
            )
        )
    text = "\n".join(parts)
    print(text)
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
