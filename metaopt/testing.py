"""Conformance checks that every optimiser and every problem must pass, shipped for plugin authors.

Each check takes an optimiser *instance* (un-set-up) and raises ``AssertionError`` with
a readable message when the rule is broken. Run them all in a plugin's own tests::

    import pytest
    from metaopt.testing import OPTIMIZER_CHECKS

    @pytest.mark.parametrize("check", OPTIMIZER_CHECKS, ids=lambda c: c.__name__)
    def test_conformance(check):
        check(MyOptimizer())

The same lists (``OPTIMIZER_CHECKS``, ``PROBLEM_CHECKS``) run over every registered
optimiser and problem in this project's test suite.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.minimize import make_rng, minimize
from metaopt.optimizer import Optimizer
from metaopt.problem import Problem
from metaopt.space import FloatArray

_DIM = 3
_BUDGET = 157  # deliberately not a multiple of any usual population size


class RecordingProblem(Problem):
    """Shifted, anisotropic sum of squares on an asymmetric box; keeps every point it sees.

    It has a residual form, so least-squares optimisers run on it too. With ``nan_region``
    the objective (and residuals) are NaN where ``x0 > 0`` and ``+inf`` where
    ``x1 > 2``, so a check can tell whether a non-finite value ever became the best.
    """

    def __init__(self, nan_region: bool = False) -> None:
        super().__init__([-3.0, -1.0, 10.0], [1.0, 4.0, 30.0], x_opt=[-1.0, 0.5, 21.0], f_opt=0.0)
        self.scale = np.array([1.0, 2.0, 0.1])
        self.nan_region = nan_region
        self.seen: list[FloatArray] = []

    @property
    def n_seen(self) -> int:
        return sum(len(x) for x in self.seen)

    def _raw(self, X: FloatArray) -> FloatArray:
        assert self.x_opt is not None
        R = (X - self.x_opt) * self.scale
        if self.nan_region:
            R = np.where(X[:, :1] > 0.0, np.nan, R)
            R = np.where(X[:, 1:2] > 2.0, np.inf, R)
        return R

    def _residuals(self, X: FloatArray) -> FloatArray:
        return self._raw(X)

    def _evaluate(self, X: FloatArray) -> FloatArray:
        self.seen.append(X.copy())
        return np.sum(self._raw(X) ** 2, axis=1)

    def evaluate_residuals(self, X: FloatArray) -> tuple[FloatArray, FloatArray]:  # type: ignore[override]
        f = self.evaluate(X)  # recorded once, here
        return f, self._raw(self._check_points(X))


def _run(opt: Optimizer, seed: int = 0, problem: Problem | None = None, budget: int = _BUDGET, space: str = "unit"):
    prob = problem if problem is not None else RecordingProblem()
    try:
        return minimize(prob, opt, budget=budget, seed=seed, space=space)  # type: ignore[arg-type]
    except MetaoptError as err:  # e.g. the run loop refuses an optimiser that asks points outside its box
        raise AssertionError(f"space={space}: minimize refused the run: {err}") from err


def check_ask_shapes(opt: Optimizer) -> None:
    """``ask`` returns a non-empty ``(k, d)`` float array of finite numbers, twice in a row."""
    o = opt.clone().setup(np.zeros(_DIM), np.ones(_DIM), make_rng(0), budget=100)
    try:
        for _ in range(2):
            X = o.ask()
            assert X.ndim == 2 and X.shape[1] == _DIM and X.shape[0] >= 1, f"ask() returned shape {X.shape}"
            assert np.all(np.isfinite(X)), "ask() returned non-finite coordinates"
            f = np.sum((X - 0.3) ** 2, axis=1)
            o.tell(X, f, X - 0.3)
    finally:
        o.close()


def check_points_inside_bounds(opt: Optimizer) -> None:
    """Every asked and every evaluated point lies in the box, in unit and in native search space."""
    for space in ("unit", "native"):
        prob = RecordingProblem()
        _run(opt, problem=prob, space=space)
        X = np.concatenate(prob.seen)
        assert np.all(X >= prob.lower) and np.all(X <= prob.upper), (
            f"space={space}: {int(np.sum((X < prob.lower) | (X > prob.upper)))} coordinates outside the bounds"
        )


def check_exact_budget(opt: Optimizer) -> None:
    """The run spends exactly the budget (counted at the problem) unless it stops early."""
    for budget in (_BUDGET, 1):
        prob = RecordingProblem()
        res = _run(opt, problem=prob, budget=budget)
        assert res.n_evals == prob.n_seen, f"Result says {res.n_evals} evaluations, the problem saw {prob.n_seen}"
        assert res.n_evals <= budget, f"{res.n_evals} evaluations for a budget of {budget}"
        if res.stop_reason == "budget":
            assert res.n_evals == budget, f"stopped for budget after {res.n_evals} of {budget} evaluations"
        assert len(res.history) == res.n_evals


def check_same_seed_same_result(opt: Optimizer) -> None:
    """Two runs with the same seed give identical points, values and history, bit for bit."""
    a, b = _run(opt, seed=7), _run(opt, seed=7)
    assert np.array_equal(a.x, b.x) and a.f == b.f, f"seed 7 gave f={a.f!r} then f={b.f!r}"
    assert np.array_equal(a.history, b.history), "same seed, different best-so-far history"


def check_other_seed_other_result(opt: Optimizer) -> None:
    """Another seed explores differently (the optimiser uses the run's generator)."""
    a, b = _run(opt, seed=1), _run(opt, seed=2)
    assert not np.array_equal(a.history, b.history) or not np.array_equal(a.x, b.x), (
        "seeds 1 and 2 gave identical runs: is the optimiser ignoring its rng?"
    )


def check_global_rng_untouched(opt: Optimizer) -> None:
    """Neither the run nor the library inside touches the global ``np.random`` state."""
    np.random.seed(12345)  # noqa: NPY002 - the point is to watch the global state
    before = np.random.get_state(legacy=False)  # noqa: NPY002
    _run(opt, seed=3)
    after = np.random.get_state(legacy=False)  # noqa: NPY002
    assert repr(before) == repr(after), "the global np.random state changed during the run"


def check_nonfinite_never_best(opt: Optimizer) -> None:
    """NaN and inf values never become the best; the best is the least finite value seen."""
    prob = RecordingProblem(nan_region=True)
    res = _run(opt, problem=prob)
    X = np.concatenate(prob.seen)
    f = RecordingProblem().evaluate(X)
    f[(X[:, 0] > 0.0) | (X[:, 1] > 2.0)] = np.inf
    assert not np.any(np.isnan(res.history)), "NaN in the best-so-far history"
    if np.isfinite(f).any():
        assert np.isfinite(res.f) and res.f == np.min(f), f"best f {res.f!r} but least finite value {np.min(f)!r}"
        assert res.x[0] <= 0.0 and res.x[1] <= 2.0, "the best point lies in the NaN/inf region"


def check_params_stored_unchanged(opt: Optimizer) -> None:
    """Hyperparameters are stored under their own names; a clone has the same ones."""
    params = opt.get_params()
    assert set(params) == set(opt.param_names())
    clone = opt.clone()
    assert repr(clone.get_params()) == repr(params), "clone() changed the hyperparameters"


OPTIMIZER_CHECKS: tuple[Callable[[Optimizer], None], ...] = (
    check_params_stored_unchanged,
    check_ask_shapes,
    check_points_inside_bounds,
    check_exact_budget,
    check_same_seed_same_result,
    check_other_seed_other_result,
    check_global_rng_untouched,
    check_nonfinite_never_best,
)


def check_line(check: Callable[..., None]) -> str:
    """``check_exact_budget: <the first line of its docstring>``."""
    return f"{check.__name__}: {(check.__doc__ or '').strip().splitlines()[0]}"


def _passed(checks: tuple[Callable[[Any], None], ...], plugin: Any, verbose: bool) -> list[str]:
    passed = []
    for check in checks:
        check(plugin)  # an AssertionError names the rule broken
        line = f"passed  {check_line(check)}"
        if verbose:
            print(line, flush=True)
        passed.append(line)
    return passed


def check_optimizer(opt: Optimizer, verbose: bool = False) -> list[str]:
    """Run every conformance check on ``opt`` (:data:`OPTIMIZER_CHECKS`); the first that fails raises
    ``AssertionError``. Returns a line per check passed (``passed  check_exact_budget: ...``), printed
    as it passes with ``verbose``."""
    return _passed(OPTIMIZER_CHECKS, opt, verbose)


# -- problems ------------------------------------------------------------------------------------
def _sample(problem: Problem, n: int = 16, seed: int = 0) -> FloatArray:
    return make_rng(seed).uniform(problem.lower, problem.upper, size=(n, problem.dim))


def check_problem_shapes(problem: Problem) -> None:
    """``evaluate`` maps ``(n, d)`` to ``(n,)`` floats and one point ``(d,)`` to ``(1,)``."""
    X = _sample(problem)
    f = problem.evaluate(X)
    assert f.shape == (len(X),) and f.dtype == float, f"evaluate returned {f.shape} {f.dtype}"
    assert problem.evaluate(X[0]).shape == (1,)
    assert np.all(~np.isnan(f)), "NaN inside the box"


def check_problem_vectorised_equals_pointwise(problem: Problem) -> None:
    """A batch gives the same values as the same points one at a time, and twice the same."""
    X = _sample(problem, n=6, seed=1)
    batch = problem.evaluate(X)
    single = np.array([problem.evaluate(x)[0] for x in X])
    np.testing.assert_allclose(batch, single, rtol=1e-9, atol=1e-12, err_msg="batch != point by point")
    np.testing.assert_array_equal(batch, problem.evaluate(X), err_msg="evaluation is not deterministic")


def check_problem_metadata(problem: Problem) -> None:
    """Bounds, names and the known optimum are consistent with the dimension."""
    assert problem.lower.shape == problem.upper.shape == (problem.dim,)
    assert np.all(problem.lower < problem.upper)
    if problem.param_names is not None:
        assert len(problem.param_names) == problem.dim
    info = problem.info()
    assert info["dim"] == problem.dim and isinstance(info["description"], str)


def check_problem_known_optimum(problem: Problem) -> None:
    """``x_opt`` lies in the box, ``f(x_opt) == f_opt`` and no sampled point beats it."""
    if problem.x_opt is None or problem.f_opt is None:
        return
    x, f_opt = problem.x_opt, problem.f_opt
    assert np.all(x >= problem.lower) and np.all(x <= problem.upper), "x_opt outside the bounds"
    tol = 1e-9 * max(1.0, abs(f_opt))
    assert abs(problem.evaluate(x)[0] - f_opt) <= tol, f"f(x_opt) = {problem.evaluate(x)[0]!r} != f_opt {f_opt!r}"
    assert np.all(problem.evaluate(_sample(problem, n=256, seed=2)) >= f_opt - tol), "a random point beats f_opt"


def check_problem_residuals(problem: Problem) -> None:
    """With a residual form, the objective equals the sum of squared residuals."""
    if not problem.has_residuals:
        return
    X = _sample(problem, n=8, seed=3)
    R = problem.residuals(X)
    assert R.ndim == 2 and R.shape[0] == len(X)
    np.testing.assert_allclose(problem.evaluate(X), np.sum(R**2, axis=1), rtol=1e-9, err_msg="f != sum(r**2)")
    f, R_again = problem.evaluate_residuals(X)
    np.testing.assert_array_equal(R_again, R, err_msg="evaluate_residuals gives other residuals")
    np.testing.assert_allclose(f, problem.evaluate(X), rtol=1e-9, err_msg="evaluate_residuals disagrees")


PROBLEM_CHECKS: tuple[Callable[[Problem], None], ...] = (
    check_problem_shapes,
    check_problem_vectorised_equals_pointwise,
    check_problem_metadata,
    check_problem_known_optimum,
    check_problem_residuals,
)


def check_problem(problem: Problem, verbose: bool = False) -> list[str]:
    """Run every problem conformance check on ``problem`` (:data:`PROBLEM_CHECKS`); the first that fails
    raises ``AssertionError``. Returns a line per check passed, printed as it passes with ``verbose``."""
    return _passed(PROBLEM_CHECKS, problem, verbose)
