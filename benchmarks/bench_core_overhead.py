"""Per-evaluation overhead of the project's ``pso`` and ``hod`` against pyswarms' GlobalBestPSO.

Overhead = (total wall time - time inside the objective) / evaluations, in microseconds.
All three run on the same vectorised 10-D Rastrigin with the same population and budget;
``pso`` and ``hod`` go through :func:`metaopt.minimize` (so the framework's books count as
overhead), pyswarms through its own ``optimize`` loop. The objective is timed by the same
wrapper for all three. Several repeats, medians reported; the optimisers are interleaved
within each repeat so that load on a shared machine affects them alike.

pyswarms 1.3.0 draws from the global ``np.random``: it is seeded per repeat and the global
state is restored afterwards.

Usage::

    python benchmarks/bench_core_overhead.py [--popsize 50] [--budget 50000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from _machine import cpu_model, utc_now

import metaopt
from metaopt import FunctionProblem, minimize
from metaopt.optimizers.hod import HOD
from metaopt.optimizers.pso import PSO

DIM = 10
LOWER, UPPER = -5.12, 5.12


def rastrigin(X: np.ndarray) -> np.ndarray:
    """Vectorised Rastrigin: ``X`` ``(n, d)`` -> ``(n,)``; minimum 0 at the origin."""
    return 10.0 * X.shape[1] + np.sum(X * X - 10.0 * np.cos(2.0 * np.pi * X), axis=1)


class TimedObjective:
    """Wraps an objective and accumulates the seconds spent inside it and the evaluations."""

    def __init__(self, func: Callable[[np.ndarray], np.ndarray]) -> None:
        self.func = func
        self.seconds = 0.0
        self.evals = 0

    def __call__(self, X: np.ndarray) -> np.ndarray:
        t = time.perf_counter()
        out = self.func(X)
        self.seconds += time.perf_counter() - t
        self.evals += len(out)
        return out


def run_metaopt(optimizer: metaopt.Optimizer, popsize: int, budget: int, seed: int) -> tuple[float, float, int]:
    obj = TimedObjective(rastrigin)
    problem = FunctionProblem(obj, np.full(DIM, LOWER), np.full(DIM, UPPER))
    t0 = time.perf_counter()
    res = minimize(problem, optimizer, budget=budget, seed=seed)
    wall = time.perf_counter() - t0
    assert res.n_evals == obj.evals == budget, (res.n_evals, obj.evals)
    return wall, obj.seconds, obj.evals


def run_pyswarms(popsize: int, budget: int, seed: int) -> tuple[float, float, int]:
    import pyswarms as ps

    logging.getLogger("pyswarms").setLevel(logging.WARNING)
    obj = TimedObjective(rastrigin)
    iters = budget // popsize
    state = np.random.get_state()  # noqa: NPY002  (pyswarms reads the global legacy RNG)
    np.random.seed(seed)  # noqa: NPY002  (pyswarms has no seed argument; restored below)
    try:
        t0 = time.perf_counter()
        opt = ps.single.GlobalBestPSO(
            n_particles=popsize,
            dimensions=DIM,
            options={"c1": 2.0, "c2": 2.0, "w": 0.9},
            bounds=(np.full(DIM, LOWER), np.full(DIM, UPPER)),
            velocity_clamp=(-0.2 * (UPPER - LOWER), 0.2 * (UPPER - LOWER)),
            oh_strategy={"w": "lin_variation"},
        )
        opt.optimize(obj, iters=iters, verbose=False)
        wall = time.perf_counter() - t0
    finally:
        np.random.set_state(state)  # noqa: NPY002
    return wall, obj.seconds, obj.evals


def machine_info() -> dict[str, Any]:
    cpu = cpu_model()
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "date": utc_now(),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--popsize", type=int, default=50)
    parser.add_argument("--budget", type=int, default=50_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    popsize, budget = args.popsize, args.budget - args.budget % args.popsize  # whole pyswarms iterations
    import pyswarms

    runners: dict[str, Callable[[int], tuple[float, float, int]]] = {
        "pyswarms GlobalBestPSO": lambda s: run_pyswarms(popsize, budget, s),
        "metaopt pso": lambda s: run_metaopt(PSO(popsize=popsize), popsize, budget, s),
        "metaopt hod": lambda s: run_metaopt(HOD(popsize=popsize), popsize, budget, s),
    }
    runs: dict[str, list[tuple[float, float, int]]] = {k: [] for k in runners}
    for seed in range(args.repeats):
        for name, run in runners.items():
            runs[name].append(run(seed))

    rows = []
    for name, rs in runs.items():
        wall = statistics.median(r[0] for r in rs)
        obj = statistics.median(r[1] for r in rs)
        overhead = statistics.median((r[0] - r[1]) / r[2] * 1e6 for r in rs)
        rows.append((name, popsize, rs[0][2], wall, obj, overhead))
    ref = rows[0][5]
    info = machine_info()
    print(f"## Per-evaluation overhead, 10-D Rastrigin, population {popsize}, {budget} evaluations\n")
    print(
        f"Machine: {info['cpu']}, {info['cores']} cores; Python {info['python']}, numpy {info['numpy']}, "
        f"pyswarms {pyswarms.__version__}; {info['date']}. Median of {args.repeats} repeats.\n"
    )
    cols = ["optimizer", "population", "evaluations", "median wall s", "median objective s", "overhead us/eval"]
    print("| " + " | ".join([*cols, "ratio to pyswarms"]) + " |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, n, ev, wall, obj, overhead in rows:
        print(f"| {name} | {n} | {ev} | {wall:.3f} | {obj:.3f} | {overhead:.2f} | {overhead / ref:.2f} |")


if __name__ == "__main__":
    main()
