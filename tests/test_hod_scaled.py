"""Tests of metaopt.optimizers.hod_scaled: the population rule, the annealed dynamics kept, convergence."""

from __future__ import annotations

import numpy as np
import pytest

from metaopt import MetaoptError, get_optimizer, get_problem, minimize
from metaopt.minimize import make_rng
from metaopt.optimizers.hod_annealed import HODAnnealed
from metaopt.optimizers.hod_scaled import MAX_POPSIZE, HODScaled, scaled_popsize
from metaopt.testing import OPTIMIZER_CHECKS


@pytest.mark.parametrize("check", OPTIMIZER_CHECKS, ids=lambda c: c.__name__)
def test_conformance(check) -> None:
    check(HODScaled())


def test_scaled_popsize_by_hand() -> None:
    assert scaled_popsize(None, 600, 10) == MAX_POPSIZE == 50
    assert scaled_popsize(10_000, 600, 10) == 16  # 10-D at 1,000 x dim
    assert scaled_popsize(20_000, 600, 10) == 33
    assert scaled_popsize(40_000, 600, 10) == 50  # capped
    assert scaled_popsize(157, 600, 10) == 10  # floored at min_popsize


def test_setup_sizes_the_society_from_the_budget_and_leaves_the_parameter_alone() -> None:
    opt = HODScaled().setup(np.zeros(10), np.ones(10), make_rng(0), budget=10_000)
    assert opt.n == 16 and opt.O.shape == (16, 10) and opt.generations == 625
    assert opt.popsize is None  # the rule's choice is run state, not a changed hyperparameter
    assert HODScaled(popsize=7).setup(np.zeros(3), np.ones(3), make_rng(0), budget=10_000).O.shape == (7, 3)


def test_registered_with_defaults() -> None:
    opt = get_optimizer("hod_scaled")
    assert isinstance(opt, HODScaled) and opt.popsize is None and opt.min_generations == 600


def test_same_dynamics_as_hod_annealed_for_the_same_population() -> None:
    prob = get_problem("rastrigin", dim=4)
    a = minimize(prob, HODScaled(popsize=12), budget=1200, seed=3)
    b = minimize(prob, HODAnnealed(popsize=12), budget=1200, seed=3)
    assert a.f == b.f and np.array_equal(a.history, b.history)


@pytest.mark.parametrize(
    "params",
    [{"popsize": 1}, {"popsize": 2.5}, {"min_generations": 0}, {"min_popsize": 1}, {"strength": 0.0}, {"tau": -1.0}],
)
def test_bad_hyperparameters_are_refused(params) -> None:
    with pytest.raises(MetaoptError, match="hod_scaled"):
        HODScaled(**params).setup(np.zeros(2), np.ones(2), make_rng(0), budget=100)


def test_seeded_runs_are_reproducible() -> None:
    prob = get_problem("ackley", dim=5)
    a, b = (minimize(prob, "hod_scaled", budget=2000, seed=11) for _ in range(2))
    c = minimize(prob, "hod_scaled", budget=2000, seed=12)
    assert a.f == b.f and np.array_equal(a.x, b.x) and np.array_equal(a.history, b.history)
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("seed", range(2))
def test_reaches_1e_8_on_shifted_10d_sphere_in_10000_evaluations(seed) -> None:
    prob = get_problem("sphere", dim=10)
    assert minimize(prob, "hod_scaled", budget=10_000, seed=seed).f - prob.f_opt < 1e-8


def test_hod_annealed_with_its_fixed_population_does_not() -> None:
    """The check above is not vacuous: 50 individuals leave the schedule 200 generations, too few."""
    prob = get_problem("sphere", dim=10)
    assert minimize(prob, "hod_annealed", budget=10_000, seed=0).f - prob.f_opt > 1e-3
