"""Tests of metaopt.optimizers.hod_annealed: the schedule, the paper's dynamics kept, convergence."""

from __future__ import annotations

import numpy as np
import pytest

from metaopt import MetaoptError, get_optimizer, get_problem, minimize
from metaopt.minimize import make_rng
from metaopt.optimizers.hod_annealed import HODAnnealed, geometric_schedule


def test_geometric_schedule_endpoints_and_midpoint() -> None:
    assert geometric_schedule(0, 11, 0.1, 1e-5) == pytest.approx(0.1)
    assert geometric_schedule(10, 11, 0.1, 1e-5) == pytest.approx(1e-5)
    assert geometric_schedule(5, 11, 0.1, 1e-5) == pytest.approx(1e-3)
    assert geometric_schedule(50, 11, 0.1, 1e-5) == pytest.approx(1e-5)  # held after the end
    assert geometric_schedule(0, 1, 0.1, 1e-5) == 1e-5


def test_registered_with_defaults() -> None:
    opt = get_optimizer("hod_annealed")
    assert isinstance(opt, HODAnnealed) and opt.popsize == 50


@pytest.mark.parametrize("params", [{"popsize": 1}, {"strength": 0.0}, {"strength_end": -1.0}, {"tau": 0.0}])
def test_bad_hyperparameters_are_refused(params) -> None:
    with pytest.raises(MetaoptError):
        HODAnnealed(**params).setup(np.zeros(2), np.ones(2), make_rng(0), budget=100)


def test_strength_decays_to_the_end_value_over_the_budget_and_the_best_does_not_move() -> None:
    prob = get_problem("sphere", dim=4)
    opt = HODAnnealed(popsize=10, strength=0.1, strength_end=1e-6).setup(np.zeros(4), np.ones(4), make_rng(0), 200)
    S = []
    for _ in range(opt.generations):
        X = opt.ask()
        f = prob.evaluate(prob.lower + X * (prob.upper - prob.lower))
        opt.tell(X, f)
        S.append(opt.S)
        b = int(np.argmin(f))
        np.testing.assert_array_equal(opt.O[b], X[b])  # elitism, as the paper
    assert S[0] == pytest.approx(0.1) and S[-1] == pytest.approx(1e-6)
    assert np.all(np.diff(S) < 0)


@pytest.mark.parametrize("seed", range(5))
def test_reaches_1e_6_on_shifted_10d_sphere_in_20000_evaluations(seed) -> None:
    res = minimize(get_problem("sphere", dim=10), "hod_annealed", budget=20_000, seed=seed)
    assert res.f < 1e-6, res.f
