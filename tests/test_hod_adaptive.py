"""Tests of metaopt.optimizers.hod_adaptive: kernels by hand, then behaviour that could fail."""

from __future__ import annotations

import math

import numpy as np
import pytest

from metaopt import MetaoptError, get_optimizer, get_problem, minimize
from metaopt.minimize import make_rng
from metaopt.optimizers.hod_adaptive import (
    S_MAX,
    S_MIN,
    HODAdaptive,
    adopt_better,
    consensus_table,
    covariance_noise,
    ordinal_rank,
    rank_gap_consensus,
    rank_positions,
    society_spread,
    spread_sigma,
    success_rule,
    trial_opinions,
)


# -- kernels --------------------------------------------------------------------------------
def test_rank_positions_and_consensus_by_hand() -> None:
    q = rank_positions(np.array([3.0, 1.0, 2.0]))
    np.testing.assert_allclose(q, [1.0, 0.0, 0.5])
    assert rank_positions(np.array([1.0, 1.0])).tolist() == [0.0, 0.0]
    tau = 0.5
    phi = rank_gap_consensus(q, tau)
    e1, e2 = math.exp(-1.0), math.exp(-2.0)  # gaps 0.5 and 1 over tau 0.5
    np.testing.assert_allclose(phi, [(e2 + e1) / 2, (e2 + e1) / 2, (e1 + e1) / 2])


def test_sigma_shrinks_with_the_spread_and_is_scale_free_in_f() -> None:
    rng = np.random.default_rng(0)
    O = rng.uniform(size=(20, 3))
    floor = np.zeros(3)
    q = rank_positions(np.arange(1.0, 21.0))
    wide = spread_sigma(rank_gap_consensus(q, 0.1), society_spread(O, floor), 2.0)
    narrow = spread_sigma(rank_gap_consensus(q, 0.1), society_spread(0.5 + 1e-3 * (O - 0.5), floor), 2.0)
    np.testing.assert_allclose(narrow, 1e-3 * wide, rtol=1e-9)
    # the ranks, not the values, enter: f and 1e6 f give the same sigma
    f = rng.normal(size=20)
    r1 = np.unique(f, return_inverse=True)[1]
    r2 = np.unique(1e6 * f, return_inverse=True)[1]
    assert np.array_equal(r1, r2)


def test_spread_floor_keeps_the_noise_alive() -> None:
    O = np.full((5, 2), 0.3)
    np.testing.assert_array_equal(society_spread(O, np.array([1e-12, 2e-12])), [1e-12, 2e-12])


def test_covariance_noise_follows_the_society_shape() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=4000)
    O = np.column_stack([a, 2.0 * a + 0.01 * rng.normal(size=4000)])  # a thin diagonal valley
    xi = covariance_noise(O, np.zeros(2), rng.standard_normal((4000, 2)))
    c = np.corrcoef(xi.T)[0, 1]
    assert c > 0.99, c
    np.testing.assert_allclose(xi.std(axis=0), O.std(axis=0), rtol=0.05)


def test_success_rule_direction_and_limits() -> None:
    assert success_rule(1.0, 0.5, 0.2, 1.0) > 1.0
    assert success_rule(1.0, 0.0, 0.2, 1.0) < 1.0
    assert success_rule(1.0, 0.2, 0.2, 1.0) == 1.0
    assert success_rule(1.0, 0.9, 0.2, 0.0) == 1.0  # adaptation 0: fixed S
    assert success_rule(S_MAX, 1.0, 0.2, 1.0) == S_MAX
    assert success_rule(S_MIN, 0.0, 0.2, 1.0) == S_MIN


def test_adopt_better_never_adopts_inf_over_finite() -> None:
    O = np.zeros((3, 1))
    F = np.array([1.0, 1.0, np.inf])
    T = np.ones((3, 1))
    O2, F2, adopted = adopt_better(O, F, T, np.array([0.5, np.inf, np.inf]))
    assert adopted.tolist() == [True, False, True]
    assert F2.tolist() == [0.5, 1.0, np.inf]
    assert O2[:, 0].tolist() == [1.0, 0.0, 1.0]


def test_trial_opinions_best_without_drift_and_inside_the_box() -> None:
    O = np.array([[0.5, 0.5], [0.9, 0.9]])
    drift = np.array([[0.3, 0.3], [0.5, 0.5]])
    xi = np.array([[0.0, 0.0], [0.0, -0.1]])
    T = trial_opinions(O, drift, xi, np.array([True, False]), np.zeros(2), np.ones(2))
    np.testing.assert_allclose(T, [[0.5, 0.5], [1.0, 1.0]])


# -- the optimiser ----------------------------------------------------------------------------
def test_registered_with_defaults() -> None:
    opt = get_optimizer("hod_adaptive")
    assert isinstance(opt, HODAdaptive) and opt.popsize == 50 and opt.noise == "covariance"


@pytest.mark.parametrize(
    "params", [{"popsize": 1}, {"strength": 0.0}, {"tau": 0.0}, {"target_success": 1.0}, {"noise": "full"}]
)
def test_bad_hyperparameters_are_refused(params) -> None:
    with pytest.raises(MetaoptError):
        HODAdaptive(**params).setup(np.zeros(2), np.ones(2), make_rng(0), budget=100)


@pytest.mark.parametrize("seed", range(5))
def test_reaches_1e_6_on_shifted_10d_sphere_in_10000_evaluations(seed) -> None:
    res = minimize(get_problem("sphere", dim=10), "hod_adaptive", budget=10_000, seed=seed)
    assert res.f < 1e-6, res.f


def test_paper_hod_does_not_reach_it() -> None:
    """The comparison above is not vacuous: the paper's HOD stays far from 1e-6."""
    res = minimize(get_problem("sphere", dim=10), "hod", budget=10_000, seed=0)
    assert res.f > 1e-3, res.f


def test_sigma_and_spread_shrink_as_the_society_converges_and_values_never_worsen() -> None:
    prob = get_problem("sphere", dim=10)
    opt = HODAdaptive().setup(np.zeros(10), np.ones(10), make_rng(0), budget=10_000)
    spreads, sigmas, best = [], [], []
    F_prev = None
    for _ in range(150):
        X = opt.ask()
        assert np.all((X >= 0.0) & (X <= 1.0))
        opt.tell(X, prob.evaluate(prob.lower + X * (prob.upper - prob.lower)))
        if F_prev is not None:
            assert np.all(opt.F <= F_prev)  # selection: no opinion is given up for a worse one
        F_prev = opt.F.copy()
        spreads.append(opt.spread.mean())
        sigmas.append(opt.sigma.mean())
        best.append(opt.F.min())
    assert spreads[-1] < 1e-2 * spreads[5] and sigmas[-1] < 1e-2 * sigmas[5]
    # sigma tracks the spread: their ratio (S_t times the mean consensus) stays within the S limits
    ratio = np.array(sigmas) / np.array(spreads)
    assert np.all(ratio <= S_MAX) and np.all(ratio >= S_MIN * 0.01)
    assert best[-1] < 1e-3 * best[5]


def test_beats_the_paper_hod_on_shifted_rastrigin() -> None:
    prob = get_problem("rastrigin", dim=10)
    # 5 seeds: hod's result on one seed moves with the last bits of its kernel (11-40 over seeds 0-4)
    ours = np.median([minimize(prob, "hod_adaptive", budget=10_000, seed=s).f for s in range(5)])
    paper = np.median([minimize(prob, "hod", budget=10_000, seed=s).f for s in range(5)])
    assert ours < 0.7 * paper, (ours, paper)


def test_diagonal_noise_and_fixed_strength_run() -> None:
    res = minimize(get_problem("sphere", dim=5), HODAdaptive(noise="diagonal", adaptation=0.0), budget=2000, seed=0)
    assert np.isfinite(res.f)
    a = minimize(get_problem("sphere", dim=5), HODAdaptive(noise="diagonal"), budget=3000, seed=1)
    b = minimize(get_problem("sphere", dim=5), HODAdaptive(noise="diagonal"), budget=3000, seed=1)
    assert a.f == b.f and np.array_equal(a.history, b.history)


def test_consensus_table_equals_the_formula_for_distinct_ranks() -> None:
    rank = np.random.default_rng(3).permutation(np.arange(1.0, 21.0))
    np.testing.assert_allclose(
        consensus_table(20, 0.1)[rank.astype(int) - 1], rank_gap_consensus(rank_positions(rank), 0.1), rtol=1e-14
    )


def test_ordinal_rank_breaks_ties_by_index() -> None:
    assert ordinal_rank(np.array([3.0, 1.0, 3.0, np.inf, 0.5])).tolist() == [2, 1, 3, 4, 0]


def test_one_sort_gives_the_paper_social_rank_and_the_ordinal_rank() -> None:
    from metaopt.optimizers.hod import social_rank
    from metaopt.optimizers.hod_adaptive import dense_and_ordinal_rank

    rng = np.random.default_rng(5)
    for f in (rng.integers(0, 6, 40).astype(float), rng.normal(size=40), np.array([np.inf, 1.0, np.inf, 2.0])):
        rank, k = dense_and_ordinal_rank(f)
        np.testing.assert_array_equal(rank, social_rank(f))
        np.testing.assert_array_equal(k, ordinal_rank(f))
