"""Every registered optimiser passes the conformance suite shipped in metaopt.testing."""

import numpy as np
import pytest

import metaopt
from metaopt.testing import OPTIMIZER_CHECKS, RecordingProblem


@pytest.mark.parametrize("check", OPTIMIZER_CHECKS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", metaopt.list_optimizers())
def test_registered_optimizer_conforms(name, check):
    check(metaopt.get_optimizer(name))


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


def test_recording_problem_counts_each_point_once():
    prob = RecordingProblem()
    prob.evaluate(np.zeros((4, 3)))
    prob.evaluate_residuals(np.zeros((2, 3)))
    assert prob.n_seen == 6
