"""minimize() refuses bad input with a MetaoptError that says what was wrong, before anything runs,
and a run's memory does not grow with budget it does not use (issue 9)."""

import tracemalloc

import numpy as np
import pytest

import metaopt
from metaopt import MetaoptError, Optimizer, Problem, minimize


class Counting(Problem):
    """A 3-D shifted sphere that counts its evaluations; ``out`` replaces the values it returns."""

    name = "counting"

    def __init__(self, out=None) -> None:
        super().__init__([-1.0, -1.0, -1.0], [1.0, 2.0, 3.0])
        self.calls = 0
        self.out = out

    def _evaluate(self, X):
        self.calls += 1
        f = np.sum((X - 0.25) ** 2, axis=1)
        return f if self.out is None else self.out(f)

    def _residuals(self, X):
        self.calls += 1
        R = X - 0.25
        return R if self.out is None else self.out(R)


class Leaky(Optimizer):
    """Asks uniform points, then (from ask number ``after``) one coordinate ``by`` box widths past the upper bound."""

    name = "leaky"

    def __init__(self, after: int = 0, by: float = 0.5) -> None:
        self.after = after
        self.by = by

    def _setup(self) -> None:
        self.n_asks = 0

    def _ask(self):
        X = self.rng.uniform(self.lower, self.upper, size=(4, self.dim))
        if self.n_asks >= self.after:
            X[2, 1] = self.upper[1] + self.by * (self.upper[1] - self.lower[1])
        self.n_asks += 1
        return X

    def _tell(self, X, f) -> None:
        pass


NUMBER_CASES = [
    # (argument, bad values, fragment of the message)
    ("budget", ["abc", 1.5, float("nan"), 0, -3, None, True], "budget must be a positive integer"),
    ("seed", ["abc", -1, 1.5, None, True], "seed must be a non-negative integer"),
    (
        "time_limit",
        [0, 0.0, -1.0, float("nan"), float("inf"), "abc", "2", True, [1.0]],
        "time_limit must be a positive, finite number",
    ),
    ("max_iterations", [0, -3, 2.5, float("nan"), "abc", True], "max_iterations must be a positive integer"),
    ("stagnation", [0, -1, 1.5, "abc", False], "stagnation must be a positive integer"),
    ("stagnation_tol", [-1e-3, float("nan"), float("inf"), "abc", None], "stagnation_tol must be a finite number"),
    ("target", [float("nan"), np.float64("nan"), "abc", "1.0", True, [0.0]], "target must be a number"),
    ("space", ["cube", None], "space must be 'unit' or 'native'"),
    ("x0", [[0.0, np.nan, 0.0], [np.inf, 0.0, 0.0], [0.0, -np.inf, 1.0]], "x0 must be finite"),
    ("x0", [[0.0, 0.0], [0.0] * 4, [[0.0, 0.0, 0.0]], 0.5], "x0 must have 3 entries"),
    ("x0", ["abc", ["a", "b", "c"], [1j, 0.0, 0.0]], "x0 must be 3 real numbers"),
    ("callbacks", [[1], ["stop"]], "callbacks must be functions"),
]
SETTING_CASES = [(arg, bad, fragment) for arg, values, fragment in NUMBER_CASES for bad in values]


@pytest.mark.parametrize(("arg", "bad", "fragment"), SETTING_CASES, ids=[f"{a}={b!r}" for a, b, _ in SETTING_CASES])
def test_bad_setting_is_refused_before_anything_runs(arg, bad, fragment):
    prob = Counting()
    kwargs = {"budget": 100, "seed": 0, arg: bad}
    with pytest.raises(MetaoptError, match=fragment) as err:
        minimize(prob, "random_search", **kwargs)
    assert repr(bad) in str(err.value) or arg in ("x0", "callbacks")  # the message shows the value it refused
    assert prob.calls == 0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"time_limit": 1e-9},
        {"time_limit": 5, "max_iterations": np.int64(2)},
        {"stagnation": 1, "stagnation_tol": 0},
        {"target": -np.inf},
        {"target": np.float32(1.0)},
        {"x0": (0.0, 0.5, 1.0)},
    ],
)
def test_good_settings_are_still_accepted(kwargs):
    res = minimize(Counting(), "random_search", budget=200, seed=0, **kwargs)
    assert res.n_evals >= 1


VALUE_CASES = [
    # (problem output transform, optimiser, fragment)
    (lambda f: f + 1e-3j, "random_search", "problem 'counting' returned complex objective values"),
    (lambda f: f.astype(complex), "random_search", "problem 'counting' returned complex objective values"),
    (lambda R: R * (1 + 0j), "lm", "problem 'counting' returned complex residuals"),
    (lambda f: np.array(["x"] * len(f)), "random_search", "problem 'counting' returned objective values that are not"),
    (lambda f: [{}] * len(f), "random_search", "problem 'counting' returned objective values that are not"),
]


@pytest.mark.parametrize(("out", "opt", "fragment"), VALUE_CASES)
def test_bad_objective_values_are_refused_naming_the_problem(out, opt, fragment):
    with pytest.raises(MetaoptError, match=fragment):
        minimize(Counting(out=out), opt, budget=50, seed=0)


@pytest.mark.parametrize("space", ["native", "unit"])
@pytest.mark.parametrize(
    ("opt", "where"),
    [
        (Leaky(after=0), "point 2, coordinate 1"),
        (Leaky(after=3), "point 2, coordinate 1"),  # a later ask: refused there, nothing more evaluated
        (Leaky(by=1e-9), "point 2, coordinate 1"),
        (Leaky(by=np.nan), "point 2, coordinate 1 = nan"),
    ],
)
def test_optimizer_asking_outside_its_box_is_refused_naming_it(space, opt, where):
    prob = Counting()
    with pytest.raises(MetaoptError, match="optimizer 'leaky' asked 1 coordinate") as err:
        minimize(prob, opt, budget=1000, seed=0, space=space)
    assert where in str(err.value) and "bug in that optimiser" in str(err.value)
    assert prob.calls == opt.after  # the bad batch was never evaluated


def test_unit_space_box_is_checked_in_unit_coordinates():
    """An optimiser at exactly the box's corners is fine in either space (the box is closed)."""

    class Corners(Leaky):
        name = "corners"

        def _ask(self):
            return np.stack([self.lower, self.upper])

    for space in ("unit", "native"):
        res = minimize(Counting(), Corners(), budget=10, seed=0, space=space)
        assert res.n_evals == 10


def _peak_memory(**kwargs):
    minimize(Counting(), "random_search", budget=10, seed=0)  # imports and caches outside the measurement
    tracemalloc.start()
    try:
        res = minimize(Counting(), "random_search", seed=0, **kwargs)
        return res, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize(
    "stop", [{"max_iterations": 3}, {"time_limit": 0.05}, {"target": 1.0}, {"stagnation": 2, "stagnation_tol": 1e9}]
)
def test_huge_budget_costs_no_memory_it_does_not_use(stop):
    """budget=1e12 allocated an 8 TB history up front (MemoryError); now memory follows the evaluations made."""
    res, peak = _peak_memory(budget=10**12, **stop)
    assert res.stop_reason == next(iter(stop)) and res.budget == 10**12
    assert len(res.history) == res.n_evals < 10**6
    _, peak_exact = _peak_memory(budget=res.n_evals)  # the same evaluations with a budget that fits them
    assert peak < 4 * peak_exact + 2**20, f"peak {peak} B with budget 1e12, {peak_exact} B with budget {res.n_evals}"


@pytest.mark.parametrize(("budget", "popsize"), [(4096, 64), (4097, 64), (9999, 50), (20000, 7), (3, 50)])
def test_growing_history_is_the_best_so_far_of_every_evaluation(budget, popsize):
    seen = []

    class Rec(Counting):
        def _evaluate(self, X):
            f = super()._evaluate(X)
            seen.append(f)
            return f

    res = minimize(Rec(), metaopt.get_optimizer("random_search", popsize=popsize), budget=budget, seed=1)
    np.testing.assert_array_equal(res.history, np.minimum.accumulate(np.concatenate(seen)))
    assert len(res.history) == res.n_evals == budget and res.history.base is None
