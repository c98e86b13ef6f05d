"""Every registered optimiser and problem passes the conformance suite shipped in metaopt.testing."""

import numpy as np
import pytest

import metaopt
from metaopt.testing import OPTIMIZER_CHECKS, PROBLEM_CHECKS, RecordingProblem

# other test modules register throw-away plugins named test_*; they are not part of the product
OPTIMIZERS = [n for n in metaopt.list_optimizers() if not n.startswith("test_")]
PROBLEMS = [n for n in metaopt.list_problems() if not n.startswith("test_")]


@pytest.mark.parametrize("check", OPTIMIZER_CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", OPTIMIZERS)
def test_registered_optimizer_conforms(name, check):
    check(metaopt.get_optimizer(name))


@pytest.fixture(scope="module")
def problem_instances():
    return {}


@pytest.mark.parametrize("check", PROBLEM_CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", PROBLEMS)
def test_registered_problem_conforms(name, check, problem_instances):
    if name not in problem_instances:  # build each problem once (the IMU ones generate data)
        problem_instances[name] = metaopt.get_problem(name)
    check(problem_instances[name])


def test_suite_catches_an_optimizer_that_breaks_the_rules():
    """The checks are not vacuous: a rule-breaking optimiser fails several of them."""

    class Sloppy(metaopt.Optimizer):
        def __init__(self, popsize: int = 10) -> None:
            self.popsize = popsize

        def _setup(self) -> None:
            pass

        def _ask(self):
            # global RNG, and points up to 50 % outside the box
            width = self.upper - self.lower
            return self.lower - 0.5 * width + 2 * width * np.random.random((self.popsize, self.dim))  # noqa: NPY002

        def _tell(self, X, f) -> None:
            pass

    failed = []
    for check in OPTIMIZER_CHECKS:
        try:
            check(Sloppy())
        except AssertionError:
            failed.append(check.__name__)
    assert {"check_points_inside_bounds", "check_same_seed_same_result", "check_global_rng_untouched"} <= set(failed)


def test_problem_suite_catches_a_wrong_optimum_and_a_loop_bug():
    calls = []

    def f(X):
        calls.append(len(X))
        return np.sum(X**2, axis=1) + (len(calls) % 2) * 1e-3  # value depends on call order

    wrong = metaopt.FunctionProblem(f, [-1, -1], [1, 1], x_opt=[0.5, 0.5], f_opt=0.0)
    failed = []
    for check in PROBLEM_CHECKS:
        try:
            check(wrong)
        except AssertionError:
            failed.append(check.__name__)
    assert {"check_problem_vectorised_equals_pointwise", "check_problem_known_optimum"} <= set(failed)


def test_recording_problem_counts_each_point_once():
    prob = RecordingProblem()
    prob.evaluate(np.zeros((4, 3)))
    prob.evaluate_residuals(np.zeros((2, 3)))
    assert prob.n_seen == 6
