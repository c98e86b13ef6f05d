"""The core contracts: Problem, Optimizer base, minimize, Result, registry."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import metaopt
from metaopt import FunctionProblem, MetaoptError, Optimizer, Problem, Result, RunRecord, minimize
from metaopt.registry import Registry
from metaopt.result import expand_history, history_improvements, read_history_csv
from metaopt.space import UnitCubeMap, validate_bounds


def sphere_problem(dim=3, lo=-5.0, hi=5.0, centre=1.0):
    c = np.full(dim, centre)
    return FunctionProblem(lambda X: np.sum((X - c) ** 2, axis=1), np.full(dim, lo), np.full(dim, hi), x_opt=c, f_opt=0)


# -- bounds and problems -----------------------------------------------------------------
@pytest.mark.parametrize(
    ("lower", "upper", "fragment"),
    [
        ([0, 1], [1, 1], "below upper"),
        ([0], [1, 2], "same non-zero length"),
        ([0, np.nan], [1, 1], "finite"),
        ([], [], "non-zero"),
        ([[0]], [[1]], "1-D"),
    ],
)
def test_invalid_bounds_raise_with_reason(lower, upper, fragment):
    with pytest.raises(MetaoptError, match=fragment):
        validate_bounds(lower, upper)


def test_evaluate_validates_shape_once_at_the_boundary():
    p = sphere_problem()
    assert p.evaluate(np.ones((4, 3))).shape == (4,)
    assert p.evaluate(np.ones(3)).shape == (1,)
    with pytest.raises(MetaoptError, match=r"shape \(n, 3\)"):
        p.evaluate(np.ones((4, 2)))


def test_evaluate_rejects_wrong_output_shape():
    bad = FunctionProblem(lambda X: X, [0, 0], [1, 1])
    with pytest.raises(TypeError, match="expected"):
        bad.evaluate(np.zeros((3, 2)))


def test_problem_without_residuals_says_so():
    p = sphere_problem()
    assert not p.has_residuals
    with pytest.raises(MetaoptError, match="no residual form"):
        p.residuals(np.zeros((1, 3)))


def test_param_names_must_match_dimension():
    with pytest.raises(MetaoptError, match="2 parameter names"):
        FunctionProblem(lambda X: X[:, 0], [0, 0, 0], [1, 1, 1], param_names=["a", "b"])


@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=5), st.floats(1e-3, 1e6))
@settings(max_examples=50, deadline=None)
def test_unit_cube_map_round_trip(lo, width):
    lower = np.array(lo)
    cube = UnitCubeMap(lower, lower + width)
    U = np.linspace(0, 1, 7)[:, None] * np.ones(len(lo))
    X = cube.to_native(U)
    assert np.all(X >= cube.lower) and np.all(X <= cube.upper)
    # round-off of x is relative to |x|, and dividing by the width magnifies it
    tol = 8 * np.finfo(float).eps * (np.max(np.abs(lower)) + width) / width
    np.testing.assert_allclose(cube.to_unit(X), U, atol=tol + 1e-12)


# -- minimize ------------------------------------------------------------------------------
@pytest.mark.parametrize("budget", [1, 49, 50, 51, 1234])
def test_budget_is_exact_and_history_is_monotone(budget):
    res = minimize(sphere_problem(), "random_search", budget=budget, seed=0)
    assert res.n_evals == budget and len(res.history) == budget
    assert np.all(np.diff(res.history) <= 0)
    assert res.history[-1] == res.f and res.stop_reason == "budget"
    assert res.f == pytest.approx(sphere_problem().evaluate(res.x)[0])


def test_history_is_best_so_far_per_evaluation():
    values = iter(np.array([5.0, 3.0, 4.0, 1.0, 2.0, 0.5]))
    p = FunctionProblem(lambda X: np.array([next(values) for _ in X]), [0], [1])
    res = minimize(p, metaopt.get_optimizer("random_search", popsize=2), budget=6, seed=0)
    np.testing.assert_array_equal(res.history, [5, 3, 3, 1, 1, 0.5])
    assert res.n_iterations == 3


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        ({"target": 10.0}, "target"),
        ({"max_iterations": 3}, "max_iterations"),
        ({"stagnation": 2, "stagnation_tol": 1e9}, "stagnation"),
        ({"time_limit": 1e-9}, "time_limit"),
        ({"callbacks": [lambda s: s.iteration >= 2]}, "callback"),
    ],
)
def test_stop_reasons(kwargs, reason):
    res = minimize(sphere_problem(), "random_search", budget=100_000, seed=0, **kwargs)
    assert res.stop_reason == reason and res.n_evals < 100_000


def test_callbacks_see_every_iteration():
    seen = []
    minimize(sphere_problem(), "random_search", budget=500, seed=0, callbacks=[lambda s: seen.append(s.n_evals)])
    assert seen == list(range(50, 501, 50))


def test_unit_space_maps_onto_the_box_and_native_does_not():
    class Spy(Optimizer):
        def __init__(self) -> None:
            pass

        def _setup(self):
            type(self).box = (self.lower.copy(), self.upper.copy())

        def _ask(self):
            return np.full((1, self.dim), 0.5 * (self.lower + self.upper))

        def _tell(self, X, f):
            pass

    p = sphere_problem(lo=10.0, hi=30.0)
    res = minimize(p, Spy(), budget=1, seed=0)
    assert Spy.box[1].tolist() == [1, 1, 1] and res.x.tolist() == [20, 20, 20]
    minimize(p, Spy(), budget=1, seed=0, space="native")
    assert Spy.box[0].tolist() == [10, 10, 10]


def test_nonfinite_values_never_become_best():
    p = FunctionProblem(lambda X: np.where(X[:, 0] > 0.5, np.nan, -X[:, 0]), [0], [1])
    res = minimize(p, "random_search", budget=200, seed=1)
    assert res.x[0] <= 0.5 and np.isfinite(res.f)


def test_all_nonfinite_gives_inf_and_a_point():
    p = FunctionProblem(lambda X: np.full(len(X), np.inf), [0], [1])
    res = minimize(p, "random_search", budget=10, seed=0)
    assert res.f == np.inf and res.x.shape == (1,)
    assert json.loads(json.dumps(res.to_dict()))["f"] is None


@pytest.mark.parametrize("bad", [0, -1, 2.5, "10", True])
def test_bad_budget_is_a_clear_error(bad):
    with pytest.raises(MetaoptError, match="budget must be a positive integer"):
        minimize(sphere_problem(), "random_search", budget=bad, seed=0)


@pytest.mark.parametrize("bad", [-1, 1.5, "x", None])
def test_bad_seed_is_a_clear_error(bad):
    with pytest.raises(MetaoptError, match="seed must be"):
        minimize(sphere_problem(), "random_search", budget=10, seed=bad)


@pytest.mark.parametrize(("name", "minimum"), [("random_search", 1), ("pso", 1), ("hod", 2)])
@pytest.mark.parametrize("bad", [0, 2.5, "10", True, None])
def test_bad_popsize_is_refused_by_the_one_validator(name, minimum, bad):
    opt = metaopt.get_optimizer(name, popsize=minimum - 1 if bad == 0 else bad)
    with pytest.raises(MetaoptError, match=rf"optimizer '{name}': popsize must be an integer >= {minimum}, got"):
        minimize(sphere_problem(), opt, budget=50, seed=0)


def test_float_array_is_defined_once_in_metaopt():
    """``FloatArray`` lives in metaopt/space.py; no other module under metaopt/ defines its own."""
    import ast
    from pathlib import Path

    root = Path(metaopt.__file__).parent
    defined = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
            if any(isinstance(t, ast.Name) and t.id == "FloatArray" for t in targets):
                defined.append(path.relative_to(root).as_posix())
    assert defined == ["space.py"]


def test_optimizer_instance_is_not_mutated_by_a_run():
    opt = metaopt.get_optimizer("random_search", popsize=7)
    minimize(sphere_problem(), opt, budget=20, seed=0)
    assert not hasattr(opt, "rng") and opt.get_params() == {"popsize": 7}


def test_x0_reaches_the_optimizer_in_its_own_space():
    class Start(Optimizer):
        def __init__(self) -> None:
            pass

        def _setup(self):
            pass

        def _ask(self):
            return self.x0[None, :]

        def _tell(self, X, f):
            pass

    res = minimize(sphere_problem(lo=0, hi=10), Start(), budget=1, seed=0, x0=[2.0, 4.0, 6.0])
    np.testing.assert_allclose(res.x, [2, 4, 6])


def test_residual_optimizer_on_problem_without_residuals_is_refused():
    class Needs(Optimizer):
        wants_residuals = True

        def __init__(self) -> None:
            pass

    with pytest.raises(MetaoptError, match="no residual form"):
        minimize(sphere_problem(), Needs(), budget=5, seed=0)


# -- Result ----------------------------------------------------------------------------------
def test_result_round_trips_through_json(tmp_path):
    res = minimize(sphere_problem(), "random_search", budget=120, seed=4)
    res.save_json(tmp_path / "r.json", extra_key=1)
    d = json.loads((tmp_path / "r.json").read_text())
    assert d["extra_key"] == 1 and d["error"] == pytest.approx(res.f)
    back = Result.from_dict(d)
    assert back.f == res.f and np.array_equal(back.history, res.history) and back.params == res.params
    assert len(d["history"]["evaluation"]) < 120  # stored as its improvements
    res.save_history_csv(tmp_path / "h.csv")
    lines = (tmp_path / "h.csv").read_text().splitlines()
    assert lines[0] == "evaluation,best_f" and lines[-1].split(",")[0] == "120"
    assert float(lines[-1].split(",")[1]) == res.f
    assert np.array_equal(read_history_csv(tmp_path / "h.csv"), res.history)


def test_history_improvements_expand_back_exactly():
    h = np.array([np.inf, np.inf, 5.0, 5.0, 3.0, 3.0, 3.0, 1.0, 1.0])
    e, v = history_improvements(h)
    assert e.tolist() == [1, 3, 5, 8, 9] and v.tolist() == [np.inf, 5.0, 3.0, 1.0, 1.0]
    assert np.array_equal(expand_history(e, v, h.size), h)
    assert np.array_equal(expand_history(*history_improvements(np.zeros(0)), 0), np.zeros(0))


def test_a_long_run_stores_a_small_history(tmp_path):
    res = minimize(sphere_problem(), "pso", budget=300_000, seed=0)
    RunRecord.from_run(sphere_problem(), res).save(tmp_path)
    assert (tmp_path / "result.json").stat().st_size < 20_000
    assert (tmp_path / "history.csv").stat().st_size < 0.05 * 300_000 * 20
    back = RunRecord.load(tmp_path)
    assert back.result is not None and np.array_equal(back.result.history, res.history)


def test_result_is_frozen():
    res = minimize(sphere_problem(), "random_search", budget=10, seed=0)
    with pytest.raises(AttributeError):
        res.f = 0.0


# -- registry ----------------------------------------------------------------------------------
def test_unknown_name_lists_choices_and_closest_match():
    with pytest.raises(metaopt.UnknownNameError, match=r"Did you mean random_search\?.*Available: .*hod"):
        metaopt.get_optimizer("random_serch")


def test_unknown_parameter_names_the_valid_ones():
    with pytest.raises(MetaoptError, match=r"has no parameter 'popsze'.*popsize"):
        metaopt.get_optimizer("random_search", popsze=3)


def test_name_clash_is_an_error_and_same_class_is_idempotent():
    reg = Registry("thing", "metaopt.none", Problem)

    class A(Problem):
        pass

    class B(Problem):
        pass

    reg.add("a", A)
    reg.add("a", A)
    with pytest.raises(MetaoptError, match="already registered"):
        reg.add("a", B)
    with pytest.raises(MetaoptError, match="lower-case"):
        reg.add("Bad-Name", B)
    with pytest.raises(TypeError, match="subclass of Problem"):
        reg.add("c", int)


def test_builtins_are_registered():
    assert {"pso", "hod", "random_search"} <= set(metaopt.list_optimizers())
    assert {"sphere", "rastrigin", "rosenbrock", "ackley", "griewank", "schwefel", "styblinski_tang"} <= set(
        metaopt.list_problems()
    )


# -- libraries that own their loop ----------------------------------------------------------------
def test_library_loop_runs_a_library_behind_ask_tell_and_propagates_its_errors():
    from metaopt.library_loop import LibraryLoopOptimizer

    class TwoThenFail(LibraryLoopOptimizer):
        def __init__(self, fail: bool = False) -> None:
            self.fail = fail

        def _run_library(self, evaluate):
            seen = [float(evaluate(np.full(3, 0.25))[0]), float(evaluate(np.full((2, 3), 0.75))[1])]
            type(self).seen = seen
            if self.fail:
                raise ValueError("library blew up")

    res = minimize(sphere_problem(lo=0, hi=1, centre=0), TwoThenFail(), budget=100, seed=0, space="native")
    assert res.n_evals == 3 and res.stop_reason == "optimizer"
    assert TwoThenFail.seen == [pytest.approx(3 * 0.25**2), pytest.approx(3 * 0.75**2)]
    with pytest.raises(ValueError, match="library blew up"):
        minimize(sphere_problem(), TwoThenFail(fail=True), budget=100, seed=0)
    # stopped by the budget in the middle of the library's loop: unwound, nothing left running
    res = minimize(sphere_problem(), TwoThenFail(), budget=2, seed=0)
    assert res.n_evals == 2 and res.stop_reason == "budget"
