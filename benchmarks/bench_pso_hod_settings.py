"""The settings study behind the defaults of ``pso`` (``vmax``, ``bound``) and ``hod`` (``strength``).

Reproduces the figures quoted in the docstrings of :mod:`metaopt.optimizers.pso` and
:mod:`metaopt.optimizers.hod`. Problems: the registered ``rastrigin`` (and, for HOD's
strength, ``sphere``) in 10-D, instances 1..N with the seeded random shift of
:mod:`problems.functions.instance` (optimum uniform in the central 80 % of the box, about
U[-4.1, 4.1]^10); run ``i`` uses instance ``i`` and seed ``i``. Every run goes through
:func:`metaopt.minimize` with its default unit-cube map and an exact budget (default
6000 evaluations). The cell is the **median best f** over the N runs (``f_opt = 0``, so
this is the error), with the range min-max in brackets.

1. HOD: ``strength`` S in 1e-3, 0.03, 0.1, 0.3, 1 (full topology, ``popsize=50``), the
   authors' lattice (``topology="lattice"``, ``popsize=49``) at S = 0.1, and the
   normalised-fitness variant at S = 0.1.
2. PSO: ``vmax`` (fraction of the box width) x ``bound`` rule, ``popsize=50``, the paper's
   w 0.9 -> 0.4 and c1 = c2 = 2; beside it pyswarms' own ``GlobalBestPSO.optimize`` with the
   same paper settings (``oh_strategy={"w": "lin_variation"}``) on the same shifted
   instances in their native box, without and with a 0.2-width velocity clamp. pyswarms
   draws from the global ``np.random``: it is seeded with ``i`` per run and the global
   state is restored afterwards.
3. Why the instances are shifted: ``hod``, ``pso``, ``random_search`` and nevergrad's
   ``OnePlusOne`` (which starts at the centre of the box) on the textbook Rastrigin
   (``shift=False``, optimum at the centre) and on the shifted instances, seeds 1..M
   (``--shift-instances``, default 5: nevergrad costs about 1 ms per evaluation).

Usage::

    python benchmarks/bench_pso_hod_settings.py [--instances 100] [--shift-instances 5] [--budget 6000]
        [--quick] [--out FILE]

``--quick``: 5 instances and 2 for table 3 (a smoke test of the script, not the published figures).
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time
from typing import Any

import numpy as np
from _imu_common import header, table, write_output

import metaopt
import metaopt.baselines  # registers ng_oneplusone

DIM = 10
HOD_STRENGTHS = (1e-3, 0.03, 0.1, 0.3, 1.0)
PSO_SETTINGS: tuple[tuple[float | None, str], ...] = (
    (0.2, "clip"),
    (0.2, "reflect"),
    (0.1, "clip"),
    (None, "clip"),
    (None, "reflect"),
)


def final_best(problem_name: str, optimizer: metaopt.Optimizer, instance: int, budget: int) -> float:
    """Best f of one run: instance ``instance`` of the 10-D problem, seed ``instance``."""
    prob = metaopt.get_problem(problem_name, dim=DIM, instance=instance)
    res = metaopt.minimize(prob, optimizer, budget=budget, seed=instance)
    assert res.n_evals == budget, (res.n_evals, budget)
    return float(res.f - (prob.f_opt or 0.0))


def pyswarms_paper(instance: int, budget: int, clamp: float | None) -> float:
    """pyswarms GlobalBestPSO.optimize with the paper's settings on the shifted instance (native box)."""
    import pyswarms as ps

    logging.getLogger("pyswarms").setLevel(logging.WARNING)
    prob = metaopt.get_problem("rastrigin", dim=DIM, instance=instance)
    lo, hi = prob.lower, prob.upper
    vclamp = None if clamp is None else (-clamp * (hi - lo), clamp * (hi - lo))
    state = np.random.get_state()  # noqa: NPY002  (pyswarms reads the global legacy RNG)
    np.random.seed(instance)  # noqa: NPY002  (pyswarms has no seed argument; restored below)
    try:
        opt = ps.single.GlobalBestPSO(
            n_particles=50,
            dimensions=DIM,
            options={"c1": 2.0, "c2": 2.0, "w": 0.9},
            bounds=(lo, hi),
            velocity_clamp=vclamp,
            oh_strategy={"w": "lin_variation"},
        )
        cost, _ = opt.optimize(prob.evaluate, iters=budget // 50, verbose=False)
    finally:
        np.random.set_state(state)  # noqa: NPY002
    return float(cost - (prob.f_opt or 0.0))


def cell(values: list[float]) -> str:
    return f"{statistics.median(values):.1f} ({min(values):.1f}-{max(values):.1f})"


def cell_small(values: list[float]) -> str:
    return f"{statistics.median(values):.2e} ({min(values):.1e}-{max(values):.1e})"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--instances", type=int, default=100)
    parser.add_argument("--shift-instances", type=int, default=5)
    parser.add_argument("--budget", type=int, default=6000)
    parser.add_argument("--quick", action="store_true", help="5 instances: a smoke test, not the figures")
    parser.add_argument("--out", default=None, help="also write the Markdown to this file")
    args = parser.parse_args(argv)
    n = 5 if args.quick else args.instances
    n_shift = 2 if args.quick else args.shift_instances
    instances = list(range(1, n + 1))
    budget = args.budget
    t0 = time.perf_counter()
    parts = [header(f"PSO and HOD settings on shifted 10-D functions ({n} instances, {budget} evaluations)")]

    # 1. HOD strength
    hod_rows: list[list[Any]] = []
    for S in HOD_STRENGTHS:
        opt = metaopt.get_optimizer("hod", strength=S)
        ras = [final_best("rastrigin", opt, i, budget) for i in instances]
        sph = [final_best("sphere", opt, i, budget) for i in instances]
        hod_rows.append([f"full, popsize 50, S = {S:g}", cell(ras), cell_small(sph)])
    variants = (
        ("lattice (radius 2), popsize 49, S = 0.1", {"topology": "lattice", "popsize": 49, "strength": 0.1}),
        ("full, popsize 50, S = 0.1, fitness_scale=normalized", {"fitness_scale": "normalized", "strength": 0.1}),
    )
    for label, params in variants:
        opt = metaopt.get_optimizer("hod", **params)
        ras = [final_best("rastrigin", opt, i, budget) for i in instances]
        sph = [final_best("sphere", opt, i, budget) for i in instances]
        hod_rows.append([label, cell(ras), cell_small(sph)])
    parts.append("\n## 1. HOD: strength S of the disintegrating force (Eq. 23)\n")
    parts.append(
        table(["hod setting", "rastrigin: median best (min-max)", "sphere: median best (min-max)"], hod_rows, "lll")
    )

    # 2. PSO clamp and bound rule, pyswarms beside it
    pso_rows: list[list[Any]] = []
    for vmax, bound in PSO_SETTINGS:
        opt = metaopt.get_optimizer("pso", vmax=vmax, bound=bound)
        ras = [final_best("rastrigin", opt, i, budget) for i in instances]
        pso_rows.append([f"metaopt pso, vmax = {vmax}, bound = {bound}", cell(ras)])
    for clamp in (None, 0.2):
        ras = [pyswarms_paper(i, budget, clamp) for i in instances]
        pso_rows.append([f"pyswarms GlobalBestPSO.optimize, paper settings, velocity clamp {clamp}", cell(ras)])
    parts.append("\n## 2. PSO: velocity clamp and bound rule (paper's w 0.9 -> 0.4, c1 = c2 = 2, popsize 50)\n")
    parts.append(table(["pso setting", "rastrigin: median best (min-max)"], pso_rows, "ll"))

    # 3. textbook (centred) against shifted optimum
    shift_rows: list[list[Any]] = []
    for name in ("hod", "pso", "random_search", "ng_oneplusone"):
        cells = []
        for shift in (False, True):
            vals = []
            for i in range(1, n_shift + 1):
                prob = metaopt.get_problem("rastrigin", dim=DIM, instance=i, shift=shift)
                res = metaopt.minimize(prob, name, budget=budget, seed=i)
                vals.append(float(res.f - (prob.f_opt or 0.0)))
            cells.append(cell(vals))
        shift_rows.append([name, *cells])
    parts.append(f"\n## 3. Textbook (optimum at the centre) against shifted Rastrigin, {n_shift} seeds\n")
    parts.append(table(["optimizer (defaults)", "shift=False: median best (min-max)", "shift=True"], shift_rows, "lll"))
    parts.append(
        f"\nRun i: instance i, seed i, i = 1..{n} (tables 1-2), 1..{n_shift} (table 3); "
        f"best f after exactly {budget} evaluations (f_opt = 0). "
        f"metaopt runs search the unit cube (the default map); pyswarms runs its own loop in the native box. "
        f"Total time {time.perf_counter() - t0:.0f} s.\n"
    )
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    main()
