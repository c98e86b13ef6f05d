"""The library baselines (metaopt.baselines) obey the project's rules and really optimise.

Every adapter runs through metaopt.minimize on a shifted sphere; the rules checked are
exact budget, bounds, determinism, untouched global np.random, NaN handling, and the
adapters drive the libraries faithfully (pyswarms and pymoo reproduce their native runs).
"""

import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import metaopt
import metaopt.baselines
from metaopt import FunctionProblem, MetaoptError, minimize
from metaopt.baselines._common import GlobalRandomSandbox, library_seed
from metaopt.baselines._pyswarms import pyswarms_logging_untouched
from metaopt.baselines._scipy import forward_difference_gradient
from metaopt.minimize import make_rng
from metaopt.optimizer import forward_difference_stencil

REPO = Path(__file__).resolve().parents[1]

BASELINES = [
    "pyswarms_gbest",
    "pyswarms_lbest",
    "ng",
    "ng_cma",
    "ng_de",
    "ng_pso",
    "ng_oneplusone",
    "ng_ngopt",
    "pymoo_ga",
    "pymoo_de",
    "pymoo_pso",
    "pymoo_cmaes",
    "cma",
    "nelder_mead",
    "lbfgsb",
    "scipy_de",
    "dual_annealing",
]
# nevergrad costs about 1 ms per evaluation here, NGOpt (a MetaModel at these budgets) 10-20 ms:
# small budgets, enough to show progress
IMPROVE_BUDGET = {"pyswarms_gbest": 1000, "pyswarms_lbest": 3000, "pymoo_ga": 1500, "pymoo_de": 1500}
IMPROVE_BUDGET |= {"scipy_de": 1500, "ng_pso": 2000, "ng_de": 600, "ng_ngopt": 60}
RULES_BUDGET = {"ng_ngopt": 37}  # other budgets: 137; neither is a multiple of any population size
NAN_BUDGET = {"ng_ngopt": 60}  # others: 250
# the generic nevergrad adapter is run with another method than its default (NGOpt, tested as ng_ngopt)
PARAMS = {"ng": {"method": "DiagonalCMA", "popsize": 7}}


def make(name: str) -> metaopt.Optimizer:
    return metaopt.get_optimizer(name, **PARAMS.get(name, {}))


LOWER = np.array([-5.0, -1.0, 0.0, 10.0])
UPPER = np.array([5.0, 3.0, 2.0, 30.0])
X_OPT = np.array([1.7, -0.4, 1.3, 24.0])  # off-centre in every coordinate
SCALE = 1.0 / (UPPER - LOWER)


class CountingSphere(FunctionProblem):
    """Shifted, scaled sphere on an asymmetric box; counts and records every point it evaluates.

    With ``nan_region`` the value is NaN where ``x_0 > 2`` (30 % of the box) and ``+inf``
    where ``x_1 > 2.5``, both away from the optimum.
    """

    def __init__(self, nan_region: bool = False) -> None:
        super().__init__(self._f, LOWER, UPPER, x_opt=X_OPT, f_opt=0.0)
        self.nan_region = nan_region
        self.seen: list[np.ndarray] = []

    def _f(self, X: np.ndarray) -> np.ndarray:
        self.seen.append(X.copy())
        f = np.sum(((X - X_OPT) * SCALE * 10) ** 2, axis=1)
        if self.nan_region:
            f = np.where(X[:, 0] > 2.0, np.nan, f)
            f = np.where(X[:, 1] > 2.5, np.inf, f)
        return f

    @property
    def points(self) -> np.ndarray:
        return np.concatenate(self.seen)


def first_batch_size(name: str) -> int:
    opt = make(name)
    opt.setup(np.zeros(4), np.ones(4), make_rng(0), budget=1000)
    try:
        return opt.ask().shape[0]
    finally:
        opt.close()


def global_state_with_cached_gauss() -> tuple:
    np.random.seed(1234)  # noqa: NPY002 (the test sets the caller's global state on purpose)
    np.random.standard_normal()  # noqa: NPY002 (leaves a cached Gaussian: the hardest case)
    return np.random.get_state()  # noqa: NPY002


def same_state(a: tuple, b: tuple) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_all_baselines_registered():
    assert set(BASELINES) <= set(metaopt.list_optimizers())


@pytest.mark.parametrize("name", BASELINES)
def test_improves_clearly_on_shifted_sphere(name):
    budget = IMPROVE_BUDGET.get(name, 400)
    res = minimize(CountingSphere(), make(name), budget=budget, seed=3)
    k = first_batch_size(name)
    first = res.history[k - 1]  # best of the first population (or first point)
    assert res.n_evals == budget
    assert np.isfinite(res.f)
    assert res.f < 0.1 * first, f"{name}: {res.f} not clearly below first-population best {first}"
    assert res.f == pytest.approx(float(CountingSphere()._f(res.x[None])[0]))


@pytest.mark.parametrize("name", BASELINES)
def test_rules_budget_bounds_seed_global_rng(name):
    """Exact odd budget, points in the (native, asymmetric) box, same seed = same run bit for bit,
    another seed = another run, and the caller's global np.random state (with a cached
    Gaussian) unchanged."""
    budget = RULES_BUDGET.get(name, 137)
    state0 = global_state_with_cached_gauss()
    runs = []
    for seed in (5, 5, 6):
        prob = CountingSphere()
        res = minimize(prob, make(name), budget=budget, seed=seed, space="native")
        P = prob.points
        assert res.n_evals == budget and len(P) == budget and res.stop_reason == "budget"
        assert np.all(P >= LOWER) and np.all(P <= UPPER)
        runs.append((res, P))
    (a, Pa), (b, Pb), (_, Pc) = runs
    assert np.array_equal(Pa, Pb) and np.array_equal(a.history, b.history) and a.f == b.f
    assert not np.array_equal(Pa, Pc)
    assert same_state(np.random.get_state(), state0)  # noqa: NPY002


@pytest.mark.parametrize("name", BASELINES)
def test_nan_and_inf_never_best(name):
    prob = CountingSphere(nan_region=True)
    budget = NAN_BUDGET.get(name, 250)
    res = minimize(prob, make(name), budget=budget, seed=2)
    assert res.n_evals == budget
    assert np.isfinite(res.f) and res.x[0] <= 2.0 and res.x[1] <= 2.5
    h = res.history[np.isfinite(res.history)]
    assert h.size and np.all(np.diff(h) <= 0) and h[-1] == res.f


def test_unknown_nevergrad_name_lists_close_matches():
    with pytest.raises(MetaoptError, match="TwoPointsDE") as err:
        minimize(CountingSphere(), metaopt.get_optimizer("ng", method="TwoPointDE"), budget=10, seed=0)
    assert "method" in str(err.value)


def test_nevergrad_generic_adapter_takes_any_registry_name():
    res = minimize(CountingSphere(), metaopt.get_optimizer("ng", method="DiagonalCMA", popsize=8), budget=160, seed=0)
    assert res.n_evals == 160 and res.f < res.history[7]


def test_import_is_cheap_and_lazy():
    code = (
        "import sys, metaopt.baselines, metaopt;"
        "assert 'pyswarms_gbest' in metaopt.list_optimizers();"
        "print(sorted(m for m in ('nevergrad', 'pymoo', 'pyswarms') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]"


def test_pyswarms_leaves_logging_and_cwd_alone(tmp_path):
    """pyswarms' import and objects call logging.config.dictConfig (./report.log, root handler); the
    adapter suspends that. Checked in a fresh process, where pyswarms is imported for the first time."""
    code = (
        "import logging, os, metaopt.baselines;"
        "from metaopt import FunctionProblem, minimize;"
        "p = FunctionProblem(lambda X: (X ** 2).sum(1), [-1.0, -1.0], [1.0, 1.0]);"
        "minimize(p, 'pyswarms_lbest', budget=100, seed=0);"
        "print(logging.getLogger().handlers, logging.getLogger().level, os.path.exists('report.log'))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60, check=True
    )
    assert out.stdout.split() == ["[]", str(logging.WARNING), "False"]


def test_pyswarms_adapter_reproduces_native_global_best_pso():
    """Same private stream -> GlobalBestPSO.optimize finds exactly the same best."""
    with pyswarms_logging_untouched():  # importing pyswarms or building its optimisers configures logging
        from pyswarms.single import GlobalBestPSO

    seed, n, iters = 11, 20, 15
    prob = CountingSphere()
    opt = metaopt.get_optimizer("pyswarms_gbest", popsize=n, bound_handler="nearest")
    ours = minimize(prob, opt, budget=n * iters, seed=seed, space="native")

    saved = np.random.get_state()  # noqa: NPY002
    try:
        options = {"c1": opt.c1, "c2": opt.c2, "w": opt.w}
        with pyswarms_logging_untouched():
            native = GlobalBestPSO(n, 4, options=options, bounds=(LOWER, UPPER), bh_strategy="nearest")
        # the adapter's private stream (the first draw of the run's generator seeds it); the
        # constructor drew its swarm twice (SwarmOptimizer.__init__ and GlobalBestPSO.__init__
        # both reset), so draw it once more from the start of that stream
        np.random.set_state(np.random.MT19937(library_seed(make_rng(seed))).state)  # noqa: NPY002
        native.reset()
        cost, _ = native.optimize(CountingSphere()._f, iters=iters, verbose=False)
    finally:
        np.random.set_state(saved)  # noqa: NPY002
    assert ours.f == cost


def test_pymoo_adapter_reproduces_native_minimize():
    from pymoo.algorithms.soo.nonconvex.de import DE
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize as pymoo_minimize

    class Sphere(PymooProblem):
        def __init__(self):
            super().__init__(n_var=4, n_obj=1, xl=LOWER, xu=UPPER)

        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = CountingSphere()._f(x)

    seed, pop, gens = 4, 20, 10
    ours = minimize(
        CountingSphere(), metaopt.get_optimizer("pymoo_de", popsize=pop), budget=pop * gens, seed=seed, space="native"
    )
    rng = make_rng(seed)
    library_seed(rng)  # the sandbox's draw comes first
    native = pymoo_minimize(Sphere(), DE(pop_size=pop), ("n_eval", pop * gens), seed=library_seed(rng), verbose=False)
    assert ours.f == float(native.F[0])


def test_nevergrad_adapter_reproduces_native_ask_tell():
    """The points the adapter evaluates are exactly those of nevergrad's own ask/tell loop."""
    import nevergrad as ng

    seed, pop, budget = 8, 6, 60
    prob = CountingSphere()
    minimize(prob, metaopt.get_optimizer("ng_cma", popsize=pop), budget=budget, seed=seed, space="native")
    rng = make_rng(seed)
    library_seed(rng)  # the sandbox's seed comes first, then nevergrad's RandomState
    param = ng.p.Array(shape=(4,), lower=LOWER, upper=UPPER)
    param.random_state = np.random.RandomState(library_seed(rng))
    opt = ng.optimizers.registry["CMA"](parametrization=param, budget=budget, num_workers=pop)
    native = []
    for _ in range(budget // pop):
        cands = [opt.ask() for _ in range(pop)]
        X = np.array([c.value for c in cands])
        native.append(X)
        for c, v in zip(cands, CountingSphere()._f(X), strict=True):
            opt.tell(c, float(v))
    assert np.array_equal(prob.points, np.concatenate(native))


@pytest.mark.parametrize("popsize", [None, 7])
def test_pycma_adapter_reproduces_pycmas_own_loop(popsize):
    """The points the adapter evaluates are those of pycma's ask/tell loop with the same seed, and
    the caller's global np.random state is left alone (pycma reseeds it)."""
    import cma

    seed, budget = 5, 120
    prob = CountingSphere()
    before = global_state_with_cached_gauss()
    res = minimize(prob, metaopt.get_optimizer("cma", popsize=popsize), budget=budget, seed=seed, space="native")
    assert same_state(before, np.random.get_state())  # noqa: NPY002
    opts = {"bounds": [LOWER.tolist(), UPPER.tolist()], "CMA_stds": (UPPER - LOWER).tolist(), "verbose": -9}
    opts |= {"seed": library_seed(make_rng(seed))} | ({"popsize": popsize} if popsize else {})
    es = cma.CMAEvolutionStrategy(((LOWER + UPPER) / 2).tolist(), 0.3, opts)
    native, n = [], 0
    while n < budget:
        X = es.ask()
        native.append(np.asarray(X)[: budget - n])
        n += len(X)
        if n <= budget:
            es.tell(X, CountingSphere()._f(np.asarray(X)).tolist())
    assert np.array_equal(prob.points, np.concatenate(native))
    assert res.f == float(np.min(CountingSphere()._f(np.concatenate(native))))


@pytest.mark.parametrize("name", ["nelder_mead", "scipy_de"])
def test_scipy_adapters_reproduce_native_calls(name):
    """Same generator -> the same points as calling scipy directly."""
    import scipy.optimize as so

    seed, budget = 1, 300
    prob = CountingSphere()
    minimize(prob, name, budget=budget, seed=seed, space="native")
    rng, seen = make_rng(seed), []

    def f(X):
        seen.append(np.atleast_2d(X).copy())
        return CountingSphere()._f(np.atleast_2d(X))

    bounds = so.Bounds(LOWER, UPPER)
    if name == "nelder_mead":
        options = {"xatol": 1e-4, "fatol": 1e-4, "maxfev": budget}
        so.minimize(
            lambda x: float(f(x)[0]), rng.uniform(LOWER, UPPER), method="Nelder-Mead", bounds=bounds, options=options
        )
    else:
        so.differential_evolution(
            lambda xT: f(xT.T), bounds, rng=rng, polish=False, updating="deferred", vectorized=True, maxiter=3
        )
    native = np.concatenate(seen)
    n = min(len(native), budget)
    assert np.array_equal(prob.points[:n], native[:n])


def test_sandbox_is_exact_and_private():
    state0 = global_state_with_cached_gauss()
    streams = []
    for _ in range(2):
        box = GlobalRandomSandbox(make_rng(9))
        draws = []
        for i in range(5):
            with box:
                draws.append(np.random.randn(1 + i % 2).sum() + np.random.uniform())  # noqa: NPY002
        streams.append(draws)
        assert same_state(np.random.get_state(), state0)  # noqa: NPY002
    assert streams[0] == streams[1]
    np.random.seed(0)  # noqa: NPY002 (another caller state: the private stream does not depend on it)
    box = GlobalRandomSandbox(make_rng(9))
    with box:
        first = np.random.randn(1).sum() + np.random.uniform()  # noqa: NPY002
    assert first == streams[0][0]


def test_sandbox_follows_a_replaced_global_bit_generator():
    """The sandbox finds the global generator through the public np.random.get_bit_generator each time."""
    saved = np.random.get_bit_generator()
    try:
        np.random.set_bit_generator(np.random.MT19937(3))
        state0 = np.random.get_state()  # noqa: NPY002
        box = GlobalRandomSandbox(make_rng(9), gaussian=False)
        with box:
            inside = np.random.uniform()  # noqa: NPY002
        assert same_state(np.random.get_state(), state0)  # noqa: NPY002
        np.random.set_bit_generator(np.random.PCG64(3))
        with pytest.raises(RuntimeError, match="PCG64, not MT19937"), box:
            pass
    finally:
        np.random.set_bit_generator(saved)
    with GlobalRandomSandbox(make_rng(9), gaussian=False):
        assert np.random.uniform() == inside  # noqa: NPY002 (the private stream does not depend on the global)


def test_forward_difference_stencil_and_gradient():
    lower, upper = np.zeros(3), np.ones(3)
    x = np.array([0.2, 0.5, 1.0])  # the last coordinate sits on the upper bound: backward step
    X, h = forward_difference_stencil(x, lower, upper, 1e-6)
    assert X.shape == (4, 3) and np.all(X >= lower) and np.all(X <= upper)
    assert h[2] < 0 < h[0]
    A = np.array([1.0, 2.0, 3.0])
    F = np.sum(A * X**2, axis=1)
    assert forward_difference_gradient(F, h) == pytest.approx(2 * A * x, rel=1e-4)
    F[2] = np.inf
    g = forward_difference_gradient(F, h)
    assert g[1] == 0.0 and np.isfinite(g).all()


POPSIZE_MINIMUM = [
    ("pyswarms_gbest", 2),
    ("pyswarms_lbest", 2),
    ("ng_de", 1),
    ("pymoo_de", 4),
    ("pymoo_cmaes", 2),
    ("scipy_de", 1),
]


@pytest.mark.parametrize(("name", "minimum"), POPSIZE_MINIMUM)
@pytest.mark.parametrize("bad", [0, 2.5, "10", True])
def test_bad_popsize_is_refused_by_the_one_validator(name, minimum, bad):
    opt = metaopt.get_optimizer(name, popsize=minimum - 1 if bad == 0 else bad)
    with pytest.raises(MetaoptError, match=rf"optimizer '{name}': popsize must be an integer >= {minimum}, got"):
        minimize(CountingSphere(), opt, budget=50, seed=0)
