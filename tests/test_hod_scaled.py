"""Tests of metaopt.optimizers.hod_scaled: the population rule, the shrunk covariance, convergence."""

from __future__ import annotations

import numpy as np
import pytest

from metaopt import MetaoptError, get_optimizer, get_problem, minimize
from metaopt.minimize import make_rng
from metaopt.optimizers.hod_adaptive import HODAdaptive
from metaopt.optimizers.hod_scaled import (
    FLAT_TOLERANCE,
    MAX_POPSIZE,
    HODScaled,
    scaled_popsize,
    shrunk_covariance_factor,
    stagnated,
)
from metaopt.testing import OPTIMIZER_CHECKS


@pytest.mark.parametrize("check", OPTIMIZER_CHECKS, ids=lambda c: c.__name__)
def test_conformance(check) -> None:
    check(HODScaled())


def test_scaled_popsize_by_hand() -> None:
    assert scaled_popsize(5, 4.0, 10) == 20
    assert scaled_popsize(10, 4.0, 10) == 40
    assert scaled_popsize(20, 4.0, 10) == MAX_POPSIZE == 50  # capped
    assert scaled_popsize(2, 4.0, 10) == 10  # floored at min_popsize


def test_setup_sizes_the_society_and_shrinks_only_when_the_cap_leaves_too_few() -> None:
    opt = HODScaled().setup(np.zeros(10), np.ones(10), make_rng(0), budget=10_000)
    assert opt.n == 40 and opt.O.shape == (40, 10) and opt.shrink_used == 0.0
    assert opt.popsize is None  # the rule's choice is run state, not a changed hyperparameter
    opt = HODScaled().setup(np.zeros(20), np.ones(20), make_rng(0), budget=20_000)
    assert opt.n == 50 and opt.shrink_used == 0.1  # 50 < 4 x 20
    assert HODScaled(popsize=7).setup(np.zeros(3), np.ones(3), make_rng(0), budget=10_000).O.shape == (7, 3)


def test_registered_with_defaults() -> None:
    opt = get_optimizer("hod_scaled")
    assert isinstance(opt, HODScaled) and opt.popsize is None and opt.popsize_per_dim == 4.0 and opt.shrink == 0.1


def test_shrunk_covariance_by_hand_and_full_rank_for_a_flat_society() -> None:
    rng = np.random.default_rng(1)
    O = rng.normal(size=(4, 6))  # 4 opinions in 6-D: the covariance has rank 3
    floor = np.zeros(6)
    C = np.cov(O.T, ddof=0)
    spread, L = shrunk_covariance_factor(O, floor, 0.1)
    assert L is not None
    np.testing.assert_allclose(L @ L.T, C + 0.1 * np.diag(np.diag(C)), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(spread, np.sqrt(1.1 * np.diag(C)), rtol=1e-12)
    assert np.linalg.matrix_rank(L @ L.T) == 6
    _, L0 = shrunk_covariance_factor(O, floor, 0.0)  # unshrunk: singular, no factor (or a rank-3 one)
    assert L0 is None or np.linalg.matrix_rank(L0 @ L0.T, tol=1e-8) < 6


def test_without_shrinkage_and_restarts_it_is_hod_adaptive_run_for_run() -> None:
    prob = get_problem("rastrigin", dim=4)
    a = minimize(prob, HODScaled(popsize=12, shrink=0.0, restart=False), budget=1200, seed=3)
    b = minimize(prob, HODAdaptive(popsize=12), budget=1200, seed=3)
    assert a.f == b.f and np.array_equal(a.history, b.history)


@pytest.mark.parametrize(
    "params",
    [
        {"popsize": 1},
        {"popsize": 2.5},
        {"popsize_per_dim": 0},
        {"min_popsize": 1},
        {"strength": 0.0},
        {"tau": -1.0},
        {"target_success": 1.0},
        {"adaptation": -1.0},
        {"shrink": -0.1},
        {"spread_floor": -1.0},
        {"restart": "yes"},
    ],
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


def test_the_shrinkage_is_what_converges_at_20d() -> None:
    """Shifted 20-D Sphere in 20,000 evaluations: below 1e-8 with the shrunk covariance, stalled without."""
    prob = get_problem("sphere", dim=20)
    assert minimize(prob, "hod_scaled", budget=20_000, seed=0).f - prob.f_opt < 1e-8
    assert minimize(prob, HODScaled(shrink=0.0, restart=False), budget=20_000, seed=0).f - prob.f_opt > 1e-3


def test_stagnation_by_hand() -> None:
    window = 10 + 3  # 10 + ceil(30 d / n), d = 4, n = 40
    moving = [1.0 - 0.01 * g for g in range(window + 1)]
    flat = [1.0] * (window + 1)
    gathered = {"spread_share": 1e-3, "start_share": 0.3}
    assert not stagnated(moving, 4, 40, dead_for=0, **gathered)
    assert not stagnated(flat[:-1], 4, 40, dead_for=0, **gathered)  # not a whole window yet
    assert stagnated(flat, 4, 40, dead_for=0, **gathered)  # flat over the window, the society gathered
    assert not stagnated(flat, 4, 40, dead_for=0, spread_share=0.1, start_share=0.3)  # still spread out
    assert not stagnated([1.0 + 2 * FLAT_TOLERANCE, *flat[1:]], 4, 40, dead_for=0, **gathered)
    tiny = [1.5e-6 + 1e-12 * (window - g) for g in range(window + 1)]  # refining by 1e-12 per generation
    assert not stagnated(tiny, 4, 40, dead_for=0, **gathered)  # relative: the units of f do not decide
    assert stagnated(moving, 4, 40, dead_for=5, **gathered)  # the noise has died
    assert stagnated(moving, 4, 40, dead_for=0, spread_share=1e-10, start_share=0.3)  # the spread is gone


def _trace(opt: HODScaled, prob, generations: int) -> tuple[list[np.ndarray], list[int]]:
    opt.setup(prob.lower, prob.upper, make_rng(0), budget=generations * 40)
    asked, restarts = [], []
    for _ in range(generations):
        X = opt.ask()
        opt.tell(X, prob.evaluate(X))
        asked.append(X)
        restarts.append(opt.restarts)
    return asked, restarts


def test_a_stalled_society_restarts_and_until_then_the_run_is_the_one_without_restarts() -> None:
    """COCO's f16 (Weierstrass) at 10-D: the success rule drives S to its floor and the society stops; a new
    random one is started, and the run is bit for bit ``restart=False``'s until that generation."""
    prob = get_problem("bbob", function=16, instance=1, dim=10)
    on, restarts = _trace(HODScaled(), prob, 150)
    off, never = _trace(HODScaled(restart=False), prob, 150)
    first = restarts.index(1)  # the generation whose tell restarted
    assert 0 < first < 149 and max(never) == 0
    assert all(np.array_equal(a, b) for a, b in zip(on[: first + 1], off[: first + 1], strict=True))
    assert not np.array_equal(on[first + 1], off[first + 1])
    fresh = on[first + 1]  # the new society's first generation: random opinions over the whole box
    assert np.all(fresh.std(axis=0) > 0.1 * (prob.upper - prob.lower))


def test_restarts_reach_better_basins_on_weierstrass() -> None:
    prob = get_problem("bbob", function=16, instance=1, dim=10)
    with_restarts = minimize(prob, "hod_scaled", budget=10_000, seed=0).f - prob.f_opt
    without = minimize(prob, HODScaled(restart=False), budget=10_000, seed=0).f - prob.f_opt
    assert with_restarts < 0.5 * without
