"""The small measurements quoted in the docstrings of the run-loop helpers, the adapters, HOD and LM.

Each section measures one claim and names the docstring that quotes it:

1. :mod:`metaopt.library_loop`: one greenlet switch round trip (run loop -> library ->
   run loop) against the same handoff through a worker thread and two queues.
2. :mod:`metaopt.baselines._common`: ``np.random.get_state`` + ``set_state`` against one
   entry and exit of ``GlobalRandomSandbox`` (with and without the Gaussian-cache handling).
3. :func:`metaopt.baselines._common.clip_to_box` against ``np.clip`` on a (50, 10) batch.
4. :func:`metaopt.optimizers.hod.opinion_distances` (``scipy.spatial.distance.cdist``)
   against the ``(n, n, d)`` broadcast, n = 50, d = 10.
5. :mod:`metaopt.baselines._pymoo`: one tell through pymoo's ``StaticProblem`` against the
   adapter's told-values problem (pymoo GA, population 50, d = 10), and
   ``Population.get("X")`` against a list comprehension over the individuals.
6. :mod:`metaopt.optimizers.lm`: ``scipy.optimize.least_squares`` (``trf``, the unit box,
   tolerances 1e-10, 2-point Jacobian) on the 10 moment residuals of the 12-parameter
   ``imu_accel`` model (synthetic data, seed 0) from the box centre, as they are and padded
   with zeros to 12, with at most 1200 residual evaluations.
7. :class:`metaopt.baselines._pyswarms.PySwarmsGlobalBest` defaults (Clerc and Kennedy's
   constriction values) against pyswarms' README example (c1 = 0.5, c2 = 0.3, w = 0.9) and
   random search on
   the shifted 4-D ``sphere``, 1000 evaluations, population 50 (the adapter's default),
   seeds 0..9: median best value.

Timings are the fastest of repeated blocks of calls (``--repeats``), in microseconds per
operation.

Usage::

    python benchmarks/bench_micro_claims.py [--repeats 7] [--quick] [--out FILE]
"""

from __future__ import annotations

import argparse
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

import greenlet
import numpy as np
from _imu_common import header, table, write_output
from scipy.optimize import least_squares

import metaopt
import metaopt.baselines  # registers pyswarms_gbest
from metaopt.baselines._common import GlobalRandomSandbox, clip_to_box
from metaopt.optimizers.hod import opinion_distances


def per_op_us(fn: Callable[[], Any], n: int, repeats: int) -> float:
    """Fastest of ``repeats`` blocks of ``n`` calls of ``fn``, microseconds per call.

    The minimum, as ``timeit`` advises: on a shared machine the slower blocks measure the
    other jobs, not the code.
    """
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n * 1e6)
    return min(times)


def greenlet_round_trip(n: int, repeats: int) -> float:
    main = greenlet.getcurrent()

    def library(value: Any) -> None:
        while True:
            value = main.switch(value)

    g = greenlet.greenlet(library)
    return per_op_us(lambda: g.switch(1), n, repeats)


def thread_round_trip(n: int, repeats: int) -> float:
    to_lib: queue.Queue[Any] = queue.Queue()
    to_loop: queue.Queue[Any] = queue.Queue()

    def library() -> None:
        while (item := to_lib.get()) is not None:
            to_loop.put(item)

    th = threading.Thread(target=library, daemon=True)
    th.start()

    def handoff() -> None:
        to_lib.put(1)
        to_loop.get()

    try:
        return per_op_us(handoff, n, repeats)
    finally:
        to_lib.put(None)
        th.join()


def get_set_state() -> None:
    np.random.set_state(np.random.get_state())  # noqa: NPY002 (the cost being measured)


def sandbox_cost(gaussian: bool, n: int, repeats: int) -> float:
    sb = GlobalRandomSandbox(np.random.default_rng(0), gaussian=gaussian)

    def enter_exit() -> None:
        with sb:
            pass

    return per_op_us(enter_exit, n, repeats)


def pymoo_tells(n: int, repeats: int) -> tuple[float, float, float, float]:
    """us per tell (StaticProblem, told-values problem) and per X extraction (get, list)."""
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.core.termination import NoTermination
    from pymoo.problems.static import StaticProblem

    from metaopt.baselines._pymoo import _told_values_problem

    d = 10
    lo, hi = np.zeros(d), np.ones(d)
    told = _told_values_problem(d, lo, hi)
    plain = PymooProblem(n_var=d, n_obj=1, xl=lo, xu=hi)
    alg = GA(pop_size=50)
    alg.setup(told, termination=NoTermination(), seed=1, verbose=False)
    pop = alg.ask()
    F = np.random.default_rng(0).random((len(pop), 1))

    def static_tell() -> None:
        alg.evaluator.eval(StaticProblem(plain, F=F), pop, skip_already_evaluated=False)

    def told_tell() -> None:
        told.told_F = F
        alg.evaluator.eval(told, pop, skip_already_evaluated=False)

    t_static = per_op_us(static_tell, n, repeats)
    t_told = per_op_us(told_tell, n, repeats)
    t_get = per_op_us(lambda: pop.get("X"), n * 10, repeats)
    t_list = per_op_us(lambda: np.array([ind.X for ind in pop], dtype=float), n * 10, repeats)
    return t_static, t_told, t_get, t_list


def lm_padding(max_nfev: int) -> list[list[Any]]:
    prob = metaopt.get_problem("imu_accel", model="paper12", cost="moments")
    lo, width = prob.lower, prob.upper - prob.lower
    rows = []
    for pad in (False, True):

        def fun(u: np.ndarray, pad: bool = pad) -> np.ndarray:
            r = prob.residuals(lo + u * width)[0]
            return np.concatenate([r, np.zeros(prob.dim - r.size)]) if pad else r

        sol = least_squares(
            fun, np.full(prob.dim, 0.5), bounds=(0.0, 1.0), method="trf", ftol=1e-10, xtol=1e-10, gtol=1e-10,
            max_nfev=max_nfev,
        )  # fmt: skip
        evals = sol.nfev + sol.njev * prob.dim  # residual evaluations: trial points and the 2-point stencils
        rows.append(
            [
                "padded to 12" if pad else "10 residuals as they are",
                sol.nfev,
                sol.njev,
                evals,
                "yes" if sol.status > 0 else f"no ({sol.message})",
                f"{2 * sol.cost:.6g}",
            ]
        )
    return rows


def pyswarms_presets(seeds: int) -> list[list[Any]]:
    rows = []
    presets: tuple[tuple[str, dict[str, float] | None], ...] = (
        ("adapter defaults: c1 = c2 = 1.49618, w = 0.7298", {}),
        ("pyswarms README example: c1 = 0.5, c2 = 0.3, w = 0.9", {"c1": 0.5, "c2": 0.3, "w": 0.9}),
        ("random_search (reference)", None),
    )
    for label, params in presets:
        best = []
        for seed in range(seeds):
            prob = metaopt.get_problem("sphere", dim=4, instance=1)
            opt = (
                metaopt.get_optimizer("random_search")
                if params is None
                else metaopt.get_optimizer("pyswarms_gbest", **params)
            )
            res = metaopt.minimize(prob, opt, budget=1000, seed=seed)
            best.append(res.f)
        first = metaopt.get_problem("sphere", dim=4, instance=1)
        start = float(np.median(first.evaluate(np.random.default_rng(0).uniform(first.lower, first.upper, (50, 4)))))
        rows.append([label, f"{np.median(best):.3g}", f"{min(best):.3g}-{max(best):.3g}", f"{start:.3g}"])
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--quick", action="store_true", help="fewer calls per block (a smoke test)")
    parser.add_argument("--out", default=None, help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    n = 200 if args.quick else 2000
    reps = 3 if args.quick else args.repeats
    parts = [header("Micro-measurements quoted in docstrings")]

    g, t = greenlet_round_trip(n, reps), thread_round_trip(n, reps)
    parts.append("\n## 1. Library loop: one ask/tell handoff (metaopt/library_loop.py)\n")
    parts.append(
        table(["mechanism", "us per round trip"], [["greenlet switch", f"{g:.2f}"], ["thread + 2 queues", f"{t:.1f}"]])
    )

    s_state = per_op_us(get_set_state, n, reps)
    s_sb, s_sb_u = sandbox_cost(True, n, reps), sandbox_cost(False, n, reps)
    parts.append("\n## 2. Keeping the global np.random untouched (metaopt/baselines/_common.py)\n")
    rows2 = [
        ["np.random.get_state() + set_state()", f"{s_state:.1f}"],
        ["GlobalRandomSandbox enter + exit (gaussian=True)", f"{s_sb:.2f}"],
        ["GlobalRandomSandbox enter + exit (gaussian=False, pyswarms)", f"{s_sb_u:.2f}"],
    ]
    parts.append(table(["operation", "us"], rows2))

    X = np.random.default_rng(0).normal(0.5, 0.5, (50, 10))
    lo, hi = np.zeros(10), np.ones(10)
    c_np = per_op_us(lambda: np.clip(X, lo, hi), n, reps)
    c_box = per_op_us(lambda: clip_to_box(X, lo, hi), n, reps)
    parts.append("\n## 3. Clipping a (50, 10) batch (metaopt/baselines/_common.py)\n")
    parts.append(
        table(["function", "us"], [["np.clip", f"{c_np:.2f}"], ["clip_to_box (minimum/maximum)", f"{c_box:.2f}"]])
    )

    O = np.random.default_rng(1).random((50, 10))
    d_cd = per_op_us(lambda: opinion_distances(O), n, reps)
    d_bc = per_op_us(lambda: np.linalg.norm(O[:, None, :] - O[None, :, :], axis=2), n, reps)
    parts.append("\n## 4. HOD distances d_ij, n = 50, d = 10 (metaopt/optimizers/hod.py)\n")
    rows4 = [["cdist (opinion_distances)", f"{d_cd:.1f}"], ["(n, n, d) broadcast + norm", f"{d_bc:.1f}"]]
    parts.append(table(["method", "us"], rows4) + f"\nbroadcast / cdist = {d_bc / d_cd:.1f}\n")

    p_static, p_told, p_get, p_list = pymoo_tells(max(20, n // 20), reps)
    parts.append("\n## 5. pymoo tell and X extraction, GA population 50, d = 10 (metaopt/baselines/_pymoo.py)\n")
    rows5 = [
        ["evaluator.eval(StaticProblem(problem, F=...), pop)", f"{p_static:.0f}"],
        ["evaluator.eval(told-values problem, pop) (the adapter)", f"{p_told:.0f}"],
        ['pop.get("X")', f"{p_get:.1f}"],
        ["np.array([ind.X for ind in pop])", f"{p_list:.1f}"],
    ]
    parts.append(table(["operation", "us"], rows5))

    parts.append("\n## 6. LM with fewer residuals than parameters (metaopt/optimizers/lm.py)\n")
    cols6 = ["residuals", "nfev", "njev", "residual evaluations", "converged", "sum of squares"]
    parts.append(table(cols6, lm_padding(1200)))
    parts.append(
        "\nimu_accel, model=paper12, cost=moments (10 residuals, 12 parameters), synthetic data seed 0, from the "
        "centre of the unit box; max_nfev = 1200. Residual evaluations = nfev + njev x 12 (the 2-point stencil).\n"
        f"\nFastest of {reps} blocks of calls (the slower blocks measure the machine's other jobs); "
        "compare rows within a table.\n"
    )
    parts.append("\n## 7. pyswarms_gbest defaults (metaopt/baselines/_pyswarms.py)\n")
    cols7 = ["parameters", "median best", "min-max", "median f of a random population (for scale)"]
    n7 = 3 if args.quick else 10
    parts.append(table(cols7, pyswarms_presets(n7), "lrrr"))
    parts.append(f"\nShifted 4-D sphere (instance 1, f_opt = 0), 1000 evaluations, population 50, seeds 0..{n7 - 1}.\n")
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
