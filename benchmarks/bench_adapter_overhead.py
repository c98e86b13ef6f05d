"""Per-evaluation overhead of every registered optimiser, adapters beside their native libraries.

Overhead = (total wall time - time inside the objective) / evaluations, in microseconds,
on a cheap vectorised, shifted 10-D Rastrigin. Every optimiser registered after
``import metaopt.baselines`` runs through :func:`metaopt.minimize` with its default
hyperparameters; where a library has a native way to run the same algorithm it runs
that way too, with the same budget and population, on the same timed objective:

* pyswarms: ``GlobalBestPSO.optimize`` / ``LocalBestPSO.optimize`` (also the reference for
  the project's own population methods ``pso``, ``hod``, ``random_search``);
* nevergrad: its own ask/tell loop (``num_workers = popsize`` candidates asked, one
  vectorised evaluation, each told), the loop the adapter replaces;
* pymoo: ``pymoo.optimize.minimize(problem, algorithm, ("n_eval", budget), seed)``;
* pycma: its own ask/tell loop (``es.ask()``, one vectorised evaluation, ``es.tell``);
* scipy: the same functions called directly on a scalar (Nelder-Mead, L-BFGS-B with
  scipy's own finite differences, dual annealing) or vectorised (differential evolution)
  objective, restarted until the budget is spent as the adapters do.

The adapters run with ``space="native"`` by default (``--space unit`` for the project's
default): the same box as the native calls, since some libraries are not scale-free
(pyswarms draws initial velocities in ``[0, 1)`` whatever the box).

Ratio = adapter overhead / native overhead. Each repeat runs adapter and native back to
back (interleaved over optimisers), medians over repeats are reported. Wall time
includes building the optimiser (setup) but not importing the library (a warm-up run
imports everything first).

Usage::

    python benchmarks/bench_adapter_overhead.py [--budget 6000] [--repeats 5] [--only ng_cma,pso] [--space native]
"""

from __future__ import annotations

import os

# One BLAS thread unless the caller says otherwise (set before numpy loads OpenBLAS). On a
# small shared machine OpenBLAS' threads make tiny linear algebra (L-BFGS-B's setulb, pycma's
# eigendecompositions) many times slower and the timings erratic.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib.metadata  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from _machine import cpu_model, utc_now  # noqa: E402

import metaopt  # noqa: E402
import metaopt.baselines  # noqa: E402
from metaopt import minimize  # noqa: E402
from metaopt.baselines._common import library_seed  # noqa: E402
from metaopt.minimize import make_rng  # noqa: E402
from metaopt.optimizer import Optimizer  # noqa: E402
from metaopt.problem import Problem  # noqa: E402

DIM = 10
LOWER, UPPER = np.full(DIM, -5.12), np.full(DIM, 5.12)
SHIFT = np.random.default_rng(2024).uniform(-4.0, 4.0, DIM)  # the instance: optimum off-centre


def rastrigin_terms(X: np.ndarray) -> np.ndarray:
    """Shifted Rastrigin terms ``(n, d)``, each ``>= 0``; the value is their sum, 0 at ``SHIFT``."""
    Z = X - SHIFT
    return 10.0 + Z * Z - 10.0 * np.cos(2.0 * np.pi * Z)


class TimedRastrigin(Problem):
    """Vectorised shifted Rastrigin ``(n, d) -> (n,)`` that times itself and counts evaluations.

    It also has a residual form (``sqrt`` of the terms) so least-squares optimisers run.
    """

    def __init__(self) -> None:
        super().__init__(LOWER, UPPER, x_opt=SHIFT, f_opt=0.0)
        self.seconds = 0.0
        self.evals = 0

    def __call__(self, X: Any) -> np.ndarray:  # raw batch entry for native runs
        t = time.perf_counter()
        out = np.sum(rastrigin_terms(np.asarray(X, dtype=float)), axis=1)
        self.seconds += time.perf_counter() - t
        self.evals += len(out)
        return out

    def scalar(self, x: np.ndarray) -> float:
        t = time.perf_counter()
        out = float(np.sum(rastrigin_terms(x[None, :])))
        self.seconds += time.perf_counter() - t
        self.evals += 1
        return out

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return self(X)

    def _residuals(self, X: np.ndarray) -> np.ndarray:
        t = time.perf_counter()
        R = np.sqrt(rastrigin_terms(X))
        self.seconds += time.perf_counter() - t
        return R


Timing = tuple[float, float, int]  # wall s, objective s, evaluations


# -- adapter runs ---------------------------------------------------------------------------
def run_adapter(name: str, budget: int, seed: int, space: str = "native") -> Timing:
    prob = TimedRastrigin()
    opt = metaopt.get_optimizer(name)
    t0 = time.perf_counter()
    res = minimize(prob, opt, budget=budget, seed=seed, space=space)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    assert res.n_evals == prob.evals, (name, res.n_evals, prob.evals)
    return wall, prob.seconds, prob.evals


# -- native runs ----------------------------------------------------------------------------
class _BudgetSpent(Exception):
    pass


class MatchedStreams:
    """The random streams an adapter derives from ``seed``, for the native run of the same library.

    The adapters draw, from ``make_rng(seed)``: first the seed of their private global
    ``np.random`` stream, then the library's own seed (nevergrad's RandomState, pymoo's
    seed); scipy gets the generator itself. Giving the native run the same streams makes
    it follow the same trajectory, so the two timings differ by the adapter's work only
    (libraries whose cost depends on the trajectory, nevergrad's archive scans, would
    otherwise add noise of +-30 %). Inside the ``with`` block the global ``np.random`` is
    the adapter's private stream; the caller's state is restored afterwards.
    """

    def __init__(self, seed: int) -> None:
        self.rng = make_rng(seed)
        self._global: dict[str, Any] = dict(np.random.MT19937(library_seed(self.rng)).state)

    def library_seed(self) -> int:
        return library_seed(self.rng)

    def reset_global(self) -> None:
        np.random.set_state(self._global)  # noqa: NPY002 (benchmark: the native library reads the global RNG)

    def __enter__(self) -> MatchedStreams:
        self._saved = np.random.get_state()  # noqa: NPY002
        self.reset_global()
        return self

    def __exit__(self, *exc: object) -> None:
        np.random.set_state(self._saved)  # noqa: NPY002


def _budgeted(func: Callable[[np.ndarray], Any], prob: TimedRastrigin, budget: int) -> Callable[[np.ndarray], Any]:
    def f(x: np.ndarray) -> Any:
        if prob.evals >= budget:
            raise _BudgetSpent
        return func(x)

    return f


def native_pyswarms(opt: Optimizer, budget: int, seed: int) -> Timing:
    from metaopt.baselines._pyswarms import pyswarms_logging_untouched

    with pyswarms_logging_untouched():  # importing pyswarms would create ./report.log
        from pyswarms.single import GlobalBestPSO, LocalBestPSO

    p = opt.get_params()
    popsize = p.get("popsize", 50)
    options = {"c1": p.get("c1", 1.49618), "c2": p.get("c2", 1.49618), "w": p.get("w", 0.7298)}
    if "k" in p:
        options |= {"k": p["k"], "p": p["p"]}
    prob = TimedRastrigin()
    bh = p.get("bound_handler", "periodic")
    with MatchedStreams(seed) as streams:
        t0 = time.perf_counter()
        with pyswarms_logging_untouched():  # no ./report.log, no root handler
            cls = LocalBestPSO if "k" in p else GlobalBestPSO
            swarm = cls(popsize, DIM, options=options, bounds=(LOWER, UPPER), bh_strategy=bh)
        streams.reset_global()  # the constructor drew its swarm twice (both __init__s reset); draw it again
        swarm.reset()
        swarm.optimize(prob, iters=budget // popsize, verbose=False)
        wall = time.perf_counter() - t0
    return wall, prob.seconds, prob.evals


def native_nevergrad(opt: Optimizer, budget: int, seed: int) -> Timing:
    import nevergrad as ng

    method, popsize = opt.get_params()["method"], opt.get_params()["popsize"]
    prob = TimedRastrigin()
    with MatchedStreams(seed) as streams:
        t0 = time.perf_counter()
        param = ng.p.Array(shape=(DIM,), lower=LOWER, upper=UPPER)
        param.random_state = np.random.RandomState(streams.library_seed())
        o = ng.optimizers.registry[method](parametrization=param, budget=budget, num_workers=popsize)
        n = 0
        while n < budget:
            k = min(popsize, budget - n)
            cands = [o.ask() for _ in range(k)]
            f = prob(np.array([c.value for c in cands]))
            for c, v in zip(cands, f, strict=True):
                o.tell(c, float(v))
            n += k
        wall = time.perf_counter() - t0
    return wall, prob.seconds, prob.evals


def native_pycma(opt: Optimizer, budget: int, seed: int) -> Timing:
    """pycma's own ask/tell loop, with the strategy the adapter builds (the same seed and options)."""
    import cma

    p = opt.get_params()
    prob = TimedRastrigin()
    rng = make_rng(seed)
    opts: dict[str, Any] = {"bounds": [LOWER.tolist(), UPPER.tolist()], "CMA_stds": (UPPER - LOWER).tolist()}
    opts |= {"seed": library_seed(rng), "verbose": -9} | ({"popsize": p["popsize"]} if p["popsize"] else {})
    saved = np.random.get_state()  # noqa: NPY002 (pycma reseeds the global stream)
    t0 = time.perf_counter()
    es = cma.CMAEvolutionStrategy(((LOWER + UPPER) / 2).tolist(), p["sigma0"], opts)
    n = 0
    while n < budget:
        X = es.ask()
        k = min(len(X), budget - n)
        f = prob(np.asarray(X[:k]))
        n += k
        if k == len(X):
            es.tell(X, f.tolist())
    wall = time.perf_counter() - t0
    np.random.set_state(saved)  # noqa: NPY002
    return wall, prob.seconds, prob.evals


def native_pymoo(opt: Optimizer, budget: int, seed: int) -> Timing:
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize as pymoo_minimize

    prob = TimedRastrigin()

    class Rastrigin(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=DIM, n_obj=1, xl=LOWER, xu=UPPER)

        def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            out["F"] = prob(x)

    opt.x0 = None  # the adapter builds its pymoo algorithm from its hyperparameters (and x0)
    with MatchedStreams(seed) as streams:
        t0 = time.perf_counter()
        algorithm = opt._algorithm()  # type: ignore[attr-defined]
        pymoo_minimize(Rastrigin(), algorithm, ("n_eval", budget), seed=streams.library_seed(), verbose=False)
        wall = time.perf_counter() - t0
    return wall, prob.seconds, prob.evals


def native_scipy(opt: Optimizer, budget: int, seed: int) -> Timing:
    import scipy.optimize as so

    p = opt.get_params()
    prob = TimedRastrigin()
    rng = make_rng(seed)  # what the adapter hands to scipy
    bounds = so.Bounds(LOWER, UPPER)
    t0 = time.perf_counter()
    try:
        with np.errstate(invalid="ignore", over="ignore"):
            while True:
                if opt.name == "nelder_mead":
                    options = {"xatol": p["xatol"], "fatol": p["fatol"], "adaptive": p["adaptive"]}
                    x0 = rng.uniform(LOWER, UPPER)
                    so.minimize(
                        _budgeted(prob.scalar, prob, budget), x0, method="Nelder-Mead", bounds=bounds, options=options
                    )
                elif opt.name == "lbfgsb":
                    options = {"maxcor": p["maxcor"], "ftol": p["ftol"], "gtol": p["gtol"], "maxls": p["maxls"]}
                    x0 = rng.uniform(LOWER, UPPER)
                    so.minimize(
                        _budgeted(prob.scalar, prob, budget), x0, method="L-BFGS-B", bounds=bounds, options=options
                    )
                elif opt.name == "scipy_de":
                    mutation = p["mutation"] if isinstance(p["mutation"], float) else tuple(p["mutation"])
                    so.differential_evolution(
                        _budgeted(lambda xT: prob(np.atleast_2d(xT.T)), prob, budget),
                        bounds,
                        strategy=p["strategy"],
                        maxiter=p["maxiter"],
                        popsize=p["popsize"],
                        tol=p["tol"],
                        atol=p["atol"],
                        mutation=mutation,
                        recombination=p["recombination"],
                        rng=rng,
                        polish=p["polish"],
                        init=p["init"],
                        updating="deferred",
                        vectorized=True,
                    )
                elif opt.name == "dual_annealing":
                    so.dual_annealing(
                        _budgeted(prob.scalar, prob, budget),
                        bounds,
                        maxiter=p["maxiter"],
                        initial_temp=p["initial_temp"],
                        restart_temp_ratio=p["restart_temp_ratio"],
                        visit=p["visit"],
                        accept=p["accept"],
                        no_local_search=p["no_local_search"],
                        rng=rng,
                    )
                else:  # pragma: no cover
                    raise KeyError(opt.name)
    except _BudgetSpent:
        pass
    return time.perf_counter() - t0, prob.seconds, prob.evals


def native_runner(name: str) -> tuple[str, Callable[[Optimizer, int, int], Timing]] | None:
    """(label, runner) of the native counterpart of optimiser ``name``, or None."""
    module = type(metaopt.get_optimizer(name)).__module__
    if module.endswith("_pyswarms"):
        cls = "LocalBestPSO" if name == "pyswarms_lbest" else "GlobalBestPSO"
        return f"pyswarms {cls}.optimize", native_pyswarms
    if module.endswith("_nevergrad"):
        return "nevergrad ask/tell loop", native_nevergrad
    if module.endswith("_pymoo"):
        return "pymoo.optimize.minimize", native_pymoo
    if module.endswith("_pycma"):
        return "pycma ask/tell loop", native_pycma
    if module.endswith("_scipy"):
        return "scipy.optimize directly", native_scipy
    if module.startswith("metaopt.optimizers.") and "popsize" in metaopt.get_optimizer(name).get_params():
        return "reference: pyswarms GlobalBestPSO.optimize", native_pyswarms
    return None


# -- report ---------------------------------------------------------------------------------
def machine_info() -> dict[str, Any]:
    cpu = cpu_model()
    versions = {}
    for dist in ("numpy", "scipy", "pyswarms", "nevergrad", "pymoo", "cma"):
        try:
            versions[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            versions[dist] = "absent"
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "versions": versions,
        "date": utc_now(),
    }


def _overhead(run: Timing) -> float:
    wall, obj, n = run
    return (wall - obj) / n * 1e6


class _Null(Optimizer):
    """Asks the same ``(k, d)`` batch forever: what :func:`metaopt.minimize`'s own loop costs."""

    def __init__(self, popsize: int = 1) -> None:
        self.popsize = popsize

    def _setup(self) -> None:
        self._X = self.rng.uniform(self.lower, self.upper, size=(self.popsize, self.dim))

    def _ask(self) -> np.ndarray:
        return self._X

    def _tell(self, X: np.ndarray, f: np.ndarray) -> None:
        pass


def batch_size(name: str) -> int:
    """Rows of the optimiser's first ask (its population, 1 for point-wise solvers)."""
    opt = metaopt.get_optimizer(name)
    opt.setup(LOWER, UPPER, make_rng(0), budget=1000)
    try:
        return int(opt.ask().shape[0])
    finally:
        opt.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget", type=int, default=6000, help="evaluations per run (default 6000)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats; medians are reported (default 5)")
    parser.add_argument("--only", default="", help="comma-separated optimiser names (default: all registered)")
    parser.add_argument(
        "--space",
        choices=("native", "unit"),
        default="native",
        help="search space of the adapters (default native: the same box as the native calls, so that "
        "scale-dependent libraries, e.g. pyswarms' initial velocities in [0, 1), behave alike)",
    )
    args = parser.parse_args(argv)
    names = [n for n in metaopt.list_optimizers() if not n.startswith("test_")]
    if args.only:
        wanted = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = sorted(set(wanted) - set(names))
        if unknown:
            parser.error(f"unknown optimiser(s) {', '.join(unknown)}; registered: {', '.join(names)}")
        names = wanted
    warnings.filterwarnings("ignore")  # nevergrad/pymoo chatter; not timed anyway

    # warm-up: import every library and touch every code path once
    batches = {name: batch_size(name) for name in names}
    for name in names:
        run_adapter(name, 60, 0, args.space)
        nat = native_runner(name)
        if nat is not None:
            nat[1](metaopt.get_optimizer(name), 60, 0)

    adapter_runs: dict[str, list[Timing]] = {n: [] for n in names}
    native_runs: dict[str, list[Timing]] = {n: [] for n in names}
    loop_runs: dict[str, list[Timing]] = {n: [] for n in names}
    for seed in range(args.repeats):
        for name in names:
            print(f"repeat {seed + 1}/{args.repeats}: {name}", file=sys.stderr, flush=True)
            adapter_runs[name].append(run_adapter(name, args.budget, seed, args.space))
            nat = native_runner(name)
            if nat is not None:
                native_runs[name].append(nat[1](metaopt.get_optimizer(name), args.budget, seed))
            prob = TimedRastrigin()
            t0 = time.perf_counter()
            minimize(prob, _Null(batches[name]), budget=args.budget, seed=seed)
            loop_runs[name].append((time.perf_counter() - t0, prob.seconds, prob.evals))

    info = machine_info()
    v = info["versions"]
    print(f"## Per-evaluation overhead of every registered optimiser, shifted 10-D Rastrigin, budget {args.budget}\n")
    print(
        f"Machine: {info['cpu']}, {info['cores']} cores (shared with other jobs); Python {info['python']}, "
        f"numpy {v['numpy']}, scipy {v['scipy']}, pyswarms {v['pyswarms']}, nevergrad {v['nevergrad']}, "
        f"pymoo {v['pymoo']}, cma {v['cma']}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"{info['date']}. Command: "
        f"`python benchmarks/bench_adapter_overhead.py {' '.join(argv if argv is not None else sys.argv[1:])}`.\n"
    )
    print(
        f"Overhead = (wall - time in the objective) / evaluations, in us; median of {args.repeats} repeats. "
        f"Adapters in space={args.space!r}, native runs on the same box with the same random streams (same "
        "trajectory). *ratio* and *added* are medians of the per-repeat adapter/native ratio and difference "
        "(paired, robust to load changes between repeats). *loop*: what metaopt.minimize itself costs per "
        "evaluation with a do-nothing optimiser asking batches of the same size (included in the adapter "
        "column).\n"
    )
    print("| optimizer | batch | adapter us/eval | native | native us/eval | ratio | added us/eval | loop us/eval |")
    print("|---|---:|---:|---|---:|---:|---:|---:|")
    for name in names:
        a = [_overhead(r) for r in adapter_runs[name]]
        loop = statistics.median(_overhead(r) for r in loop_runs[name])
        nat = native_runner(name)
        if nat is None or not native_runs[name]:
            print(f"| {name} | {batches[name]} | {statistics.median(a):.1f} | - | - | - | - | {loop:.2f} |")
            continue
        n = [_overhead(r) for r in native_runs[name]]
        ratio = statistics.median(x / y for x, y in zip(a, n, strict=True))
        added = statistics.median(x - y for x, y in zip(a, n, strict=True))
        print(
            f"| {name} | {batches[name]} | {statistics.median(a):.1f} | {nat[0]} | {statistics.median(n):.1f} | "
            f"{ratio:.2f} | {added:+.1f} | {loop:.2f} |"
        )


if __name__ == "__main__":
    main()
