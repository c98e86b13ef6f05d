"""Issue 20's rank target on COCO's bbob: the HOD candidate(s) against pso, pyswarms_gbest and cma.

Every run goes through metaopt's public API, ``metaopt.minimize(get_problem("bbob", function=f,
instance=i, dim=d), optimizer, budget=per_dim * d, seed=0)``: COCO's 24 noiseless functions,
instances 1-5 (COCO's repetitions: every run uses seed 0), dimensions 5, 10 and 20, default
hyperparameters, budget counted by metaopt. The error is ``max(f - f_opt, 1e-8)`` (COCO's last
target: below it every run ties).

Per dimension, each function is ranked by the median error over the instances (ties averaged)
and the table gives the mean rank over the 24 functions of every optimiser run, the Friedman test
with the Nemenyi critical difference (:func:`metaopt.analysis.ranking.rank_tests`) and the mean
rank per bbob function group. The verdict ranks each candidate among the references only (so
that candidates do not shift each other's ranks) and tests it against ``cma`` by a Wilcoxon
signed-rank test over the 24 functions of the per-function rank difference (scipy, two-sided,
zero differences dropped).

Target (issue 20): the candidate's mean rank ahead of ``pso`` and ``pyswarms_gbest`` at every
dimension and not significantly behind ``cma`` (Wilcoxon p >= 0.05 or the candidate ahead).

The issue's protocol is instances 1-5. ``--instances 6-15`` runs the same test on COCO instances
no setting was chosen on (a held-out set): a verdict that holds on 1-5 alone was fitted to them.

The reference optimisers' errors are cached in a JSON file per dimension (``--cache-dir``,
keyed by optimiser, function, instance, budget and seed), so iterating on a candidate reruns the
candidate only; candidates are rerun unless ``--candidate-cache`` names a file to reuse
(for regenerating a report while their code is unchanged).

Usage::

    python benchmarks/bench_hod_bbob.py --workers 2 --out benchmarks/results/hod_bbob.md
    python benchmarks/bench_hod_bbob.py --dims 10 --instances 1      # a quick look while iterating
    python benchmarks/bench_hod_bbob.py --instances 6-15 --workers 2 # the held-out instances
    python benchmarks/bench_hod_bbob.py --dims 5 --candidates "hod_scaled;hod_annealed:popsize=10"  # with parameters
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from _imu_common import header, table, write_output
from scipy import stats

import metaopt
from metaopt.analysis.ranking import rank_matrix, rank_tests

COCO_TARGET = 1e-8
REFERENCES = ("pso", "pyswarms_gbest", "cma")
SEED = 0
GROUPS = {  # COCO's five function groups
    "separable f1-5": range(1, 6),
    "low/moderate conditioning f6-9": range(6, 10),
    "high conditioning f10-14": range(10, 15),
    "multimodal, global structure f15-19": range(15, 20),
    "multimodal, weak structure f20-24": range(20, 25),
}
HERE = Path(__file__).resolve().parent


def optimizer_from_spec(spec: str) -> metaopt.Optimizer:
    """``name`` or ``name:key=value,key=value`` (values as Python literals), e.g. ``hod_annealed:popsize=16``."""
    name, _, params = spec.partition(":")
    kwargs = {k: ast.literal_eval(v) for k, v in (p.split("=", 1) for p in params.split(",") if p)}
    return metaopt.get_optimizer(name, **kwargs)


def run_one(task: tuple[str, int, int, int, int]) -> float:
    """The final error ``f - f_opt`` of one run (floored at COCO's last target)."""
    opt, function, instance, dim, budget = task
    prob = metaopt.get_problem("bbob", function=function, instance=instance, dim=dim)
    res = metaopt.minimize(prob, optimizer_from_spec(opt), budget=budget, seed=SEED)
    return max(float(res.f - prob.f_opt), COCO_TARGET)


def _key(task: tuple[str, int, int, int, int]) -> str:
    opt, function, instance, dim, budget = task
    return f"{opt}|f{function}|i{instance}|d{dim}|b{budget}|s{SEED}"


def run_all(tasks: list[tuple[str, int, int, int, int]], workers: int) -> Iterator[float]:
    """The errors of ``tasks``, in order, as they come."""
    if workers > 1:  # independent seeded runs: the same numbers as in one process
        import multiprocessing

        with multiprocessing.get_context("fork").Pool(workers) as pool:
            yield from pool.imap(run_one, tasks, chunksize=1)
    else:
        yield from (run_one(t) for t in tasks)


def _save(cache: Path, errors: dict[str, float]) -> None:
    refs = {k: v for k, v in errors.items() if k.split("|")[0] in REFERENCES}
    tmp = cache.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(sorted(refs.items())), indent=0) + "\n")
    tmp.replace(cache)  # never a half-written cache


def errors_for_dim(
    dim: int,
    functions: Sequence[int],
    instances: Sequence[int],
    optimizers: Sequence[str],
    per_dim: int,
    workers: int,
    cache: Path | None,
    candidate_cache: Path | None = None,
) -> tuple[dict[tuple[str, int, int], float], float]:
    """``{(opt, f, i): error}`` and the wall time of the runs not found in the cache.

    Instance by instance, so that an interrupted run leaves whole instances in the cache,
    which is written after every reference run. Candidates are rerun unless a
    ``candidate_cache`` is given (for regenerating a report of unchanged code only).
    """
    errors: dict[str, float] = json.loads(cache.read_text()) if cache and cache.exists() else {}
    tasks = [(o, f, i, dim, per_dim * dim) for i in instances for f in functions for o in optimizers]
    if candidate_cache and candidate_cache.exists():
        errors.update(json.loads(candidate_cache.read_text()))
    todo = [t for t in tasks if _key(t) not in errors or (t[0] not in REFERENCES and not candidate_cache)]
    t0 = time.perf_counter()
    for t, e in zip(todo, run_all(todo, workers), strict=True):
        errors[_key(t)] = e
        if cache and t[0] in REFERENCES:
            _save(cache, errors)
        elif candidate_cache:
            mine = {k: v for k, v in errors.items() if k.split("|")[0] not in REFERENCES}
            candidate_cache.write_text(json.dumps(dict(sorted(mine.items())), indent=0) + "\n")
    return {(t[0], t[1], t[2]): errors[_key(t)] for t in tasks}, time.perf_counter() - t0


def dim_report(
    dim: int,
    functions: Sequence[int],
    instances: Sequence[int],
    optimizers: Sequence[str],
    candidates: Sequence[str],
    errs: dict[tuple[str, int, int], float],
) -> tuple[str, list[str]]:
    rows, med = [], {}
    for f in functions:
        cells = [f"f{f}"]
        for o in optimizers:
            e = [errs[(o, f, i)] for i in instances]
            med[(f, o)] = float(np.median(e))
            cells.append(f"{med[(f, o)]:.3g} [{min(e):.2g}, {max(e):.2g}]")
        rows.append(cells)
    matrix = pd.DataFrame([[med[(f, o)] for o in optimizers] for f in functions], index=functions, columns=optimizers)
    text = table(["function", *optimizers], rows)
    tests = rank_tests(matrix)
    ranks = tests.mean_ranks
    text += "\nMean rank over the functions (1 = best; each function ranked by the median, ties averaged):\n\n"
    text += table(["optimizer", "mean rank"], [[o, f"{r:.2f}"] for o, r in ranks.items()])
    if tests.friedman_p is not None:
        text += (
            f"\nFriedman chi² = {tests.friedman_statistic:.2f}, p = {tests.friedman_p:.2g}; Nemenyi CD = "
            f"{tests.cd:.2f} (alpha {tests.alpha}, {tests.n_settings} functions, {len(optimizers)} optimisers).\n"
        )
    per_fn = rank_matrix(matrix)
    group_rows = [
        [g, *(f"{per_fn.loc[[f for f in fs if f in functions], o].mean():.2f}" for o in optimizers)]
        for g, fs in GROUPS.items()
        if any(f in functions for f in fs)
    ]
    text += "\nMean rank per function group:\n\n" + table(["group", *optimizers], group_rows)
    verdicts = []
    refs = [r for r in REFERENCES if r in optimizers]
    for c in candidates:  # each candidate ranked among the references only, so candidates do not shift each other
        own = rank_matrix(matrix[[c, *refs]])
        ranks = own.mean()
        diff = (own["cma"] - own[c]).to_numpy()  # positive: the candidate ranks better
        p = float(stats.wilcoxon(diff).pvalue) if np.any(diff != 0) and len(diff) > 1 else float("nan")
        behind = diff.mean() < 0 and p < 0.05
        ahead = all(ranks[c] < ranks[r] for r in ("pso", "pyswarms_gbest") if r in ranks.index)
        ok = ahead and not behind
        versus = "significantly behind" if behind else "not significantly behind" if diff.mean() < 0 else "not behind"
        text += (
            f"\n{c} at {dim}-D, ranked with the references only: mean rank {ranks[c]:.2f}; "
            + "; ".join(f"{r} {ranks[r]:.2f}" for r in refs)
            + f". Against cma: mean rank difference {diff.mean():+.2f} (positive: {c} better), Wilcoxon signed-rank "
            f"p = {p:.2g} ({versus}). Target {'**met**' if ok else '**not met**'}.\n"
        )
        verdicts.append(
            f"{c} {dim}-D: {'met' if ok else 'not met'} (mean rank {ranks[c]:.2f}, "
            + ", ".join(f"{r} {ranks[r]:.2f}" for r in refs)
            + f"; Wilcoxon p against cma {p:.2g})"
        )
    return text, verdicts


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument(
        "--candidates", default="hod_scaled", help="';'-separated optimisers to test, each name[:key=value,...]"
    )
    ap.add_argument("--references", default=",".join(REFERENCES), help="comma-separated reference optimisers")
    ap.add_argument("--dims", default="5,10,20")
    ap.add_argument("--functions", default="1-24", help="'1-24' or a comma-separated list")
    ap.add_argument("--instances", default="5", help="N for instances 1 ... N, or 'A-B' (6-15: held out)")
    ap.add_argument("--per-dim", type=int, default=1000, help="budget per dimension")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--cache-dir", default=str(HERE / "results"), help="where hod_bbob_reference_<d>D.json live")
    ap.add_argument("--no-cache", action="store_true")
    ap.add_argument(
        "--candidate-cache", help="JSON file of candidate errors to reuse (only while their code is unchanged)"
    )
    ap.add_argument("--out", help="write the Markdown here")
    args = ap.parse_args(argv)
    lo, _, hi = args.functions.partition("-")
    functions = tuple(range(int(lo), int(hi) + 1)) if hi else tuple(int(f) for f in args.functions.split(","))
    candidates = [c for c in args.candidates.split(";") if c]
    references = [r for r in args.references.split(",") if r]
    optimizers = [*candidates, *references]
    first, _, last = args.instances.partition("-")
    instances = tuple(range(int(first), int(last) + 1)) if last else tuple(range(1, int(first) + 1))
    parts = [
        header("HOD on COCO's bbob: the candidate against pso, pyswarms_gbest and cma (issue 20)"),
        f"Functions f{functions[0]}-f{functions[-1]}, instances {list(instances)}, budget {args.per_dim} x dim, "
        f"seed {SEED}; error max(f - f_opt, {COCO_TARGET:g}); cells: median [min, max] over the instances.\n",
    ]
    verdicts: list[str] = []
    for d in (int(x) for x in args.dims.split(",")):
        cache = None if args.no_cache else Path(args.cache_dir) / f"hod_bbob_reference_{d}D.json"
        cand_cache = Path(args.candidate_cache.replace("{d}", str(d))) if args.candidate_cache else None
        errs, wall = errors_for_dim(d, functions, instances, optimizers, args.per_dim, args.workers, cache, cand_cache)
        text, v = dim_report(d, functions, instances, optimizers, candidates, errs)
        parts.append(f"## {d}-D (runs not cached: {wall / 60:.1f} min wall, {args.workers} worker(s))\n\n" + text)
        verdicts += v
        print(f"{d}-D done ({wall:.0f} s): {v}", flush=True)
    parts.append("## Verdict\n\n" + "\n".join(f"- {v}" for v in verdicts) + "\n")
    print("\n".join(parts))
    write_output(parts, args.out)


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
