"""Tests of metaopt.optimizers.hod: kernels against hand-computed Eq. 21-23, then the optimiser."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from metaopt import FunctionProblem, MetaoptError, minimize
from metaopt.minimize import make_rng
from metaopt.optimizers.hod import (
    HOD,
    influence_weights,
    lattice_neighbourhood,
    moving_mask,
    noise_sigma,
    normalize_fitness,
    opinion_distances,
    opinion_drift,
    opinion_drift_fixed_order,
    opinion_update,
    social_rank,
)

ROOT = Path(__file__).resolve().parents[1]
FULL3 = ~np.eye(3, dtype=bool)


# -- kernels --------------------------------------------------------------------------------
def test_social_rank_best_gets_the_highest_number() -> None:
    f = np.array([5.0, 1.0, 3.0, 1.0, np.inf])
    # dense rank: distinct values 1 < 3 < 5 < inf get 4, 3, 2, 1
    np.testing.assert_array_equal(social_rank(f), [2.0, 4.0, 3.0, 4.0, 1.0])
    assert social_rank(np.array([7.0, 7.0])).tolist() == [1.0, 1.0]


def test_one_step_matches_hand_computation() -> None:
    O = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 1.0]])
    f = np.array([1.0, 3.0, 2.0])  # SR = 3, 1, 2
    S = 0.5
    z = np.array([[0.1, -0.2], [0.3, 0.4], [-0.5, 0.6]])
    lo, hi = np.full(2, -1.0), np.full(2, 5.0)

    d = opinion_distances(O)
    r18 = math.sqrt(18.0)
    np.testing.assert_allclose(d, np.array([[0.0, 5.0, 1.0], [5.0, 0.0, r18], [1.0, r18, 0.0]]), atol=1e-15)
    W = influence_weights(social_rank(f), d, FULL3)
    # w_ij = SR_j / d_ij, zero on the diagonal
    np.testing.assert_allclose(
        W, [[0, 1 / 5, 2 / 1], [3 / 5, 0, 2 / math.sqrt(18)], [3 / 1, 1 / math.sqrt(18), 0]], atol=1e-15
    )
    drift = opinion_drift(O, W)
    a, b = 3 / 5, 2 / math.sqrt(18)
    c, e = 3.0, 1 / math.sqrt(18)
    expected_drift = np.array(
        [
            [(0.2 * 3 + 2 * 0) / 2.2, (0.2 * 4 + 2 * 1) / 2.2],
            [(a * -3 + b * -3) / (a + b), (a * -4 + b * -3) / (a + b)],
            [(c * 0 + e * 3) / (c + e), (c * -1 + e * 3) / (c + e)],
        ]
    )
    np.testing.assert_allclose(drift, expected_drift, atol=1e-14)

    sigma = noise_sigma(f, S, FULL3)  # S * sum_{j != i} exp(-|f_i - f_j|)
    e1, e2 = math.exp(-1), math.exp(-2)
    np.testing.assert_allclose(sigma, [S * (e2 + e1), S * (e2 + e1), S * (e1 + e1)], atol=1e-15)

    new = opinion_update(O, drift, sigma, z, moving_mask(f), lo, hi)
    np.testing.assert_array_equal(new[0], O[0])  # the best does not move
    np.testing.assert_allclose(new[1:], O[1:] + expected_drift[1:] + sigma[1:, None] * z[1:], atol=1e-14)
    np.testing.assert_allclose(new[1], [0.0754822087, 0.5406303741], atol=1e-9)  # by hand, 10 digits


def test_drift_points_toward_the_better_of_two_equidistant_opinions() -> None:
    O = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])
    f = np.array([5.0, 1.0, 2.0])  # individual 1 (at +1) is better than 2 (at -1)
    drift = opinion_drift(O, influence_weights(social_rank(f), opinion_distances(O), FULL3))
    assert drift[0, 0] > 0.0  # SR_1 = 3 > SR_2 = 2 -> pulled toward +1
    assert drift[0, 0] == pytest.approx((3 * 1 + 2 * -1) / 5)


def test_coincident_opinions_are_skipped() -> None:
    O = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    f = np.array([3.0, 2.0, 1.0])  # SR = 1, 2, 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = opinion_distances(O)
        assert d[0, 1] == 0.0
        W = influence_weights(social_rank(f), d, FULL3)
        drift = opinion_drift(O, W)
    assert W[0, 1] == 0.0 and W[1, 0] == 0.0
    # 0 and 1 see only individual 2; 2 sees both at distance 1: (1 * -1 + 2 * -1) / 3
    np.testing.assert_allclose(drift, [[1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]], atol=1e-15)
    # sigma still counts the coincident neighbour
    np.testing.assert_allclose(noise_sigma(f, 1.0, FULL3)[0], math.exp(-1) + math.exp(-2))


def test_all_coincident_gives_zero_drift_not_nan() -> None:
    O = np.full((4, 3), 0.5)
    f = np.array([1.0, 2.0, 3.0, 4.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        drift = opinion_drift(O, influence_weights(social_rank(f), opinion_distances(O), ~np.eye(4, dtype=bool)))
    np.testing.assert_array_equal(drift, np.zeros((4, 3)))
    tiny = O.copy()
    tiny[1, 0] += 1e-310  # below the floor where SR / d would overflow: also skipped
    W = influence_weights(social_rank(f), opinion_distances(tiny), ~np.eye(4, dtype=bool))
    assert np.all(np.isfinite(W)) and W[0, 1] == 0.0


def test_sigma_with_infinite_values() -> None:
    f = np.array([np.inf, np.inf, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sigma = noise_sigma(f, 2.0, FULL3)
    # inf vs inf counts as equal (exp(0) = 1), inf vs finite as infinitely far (0)
    np.testing.assert_array_equal(sigma, [2.0, 2.0, 0.0])


def test_normalized_fitness_variant() -> None:
    np.testing.assert_allclose(normalize_fitness(np.array([1.0, 3.0, np.inf, 2.0])), [0.0, 1.0, np.inf, 0.5])
    np.testing.assert_array_equal(normalize_fitness(np.array([4.0, 4.0])), [0.0, 0.0])
    # raw sigma depends on the scale of f, the normalised one does not
    f = np.array([0.0, 10.0, 30.0])
    assert not np.allclose(noise_sigma(f, 1.0, FULL3), noise_sigma(f * 100, 1.0, FULL3))
    np.testing.assert_allclose(
        noise_sigma(normalize_fitness(f), 1.0, FULL3), noise_sigma(normalize_fitness(f * 100), 1.0, FULL3)
    )


def test_elitism_keeps_all_tied_bests_unless_all_equal() -> None:
    np.testing.assert_array_equal(moving_mask(np.array([2.0, 1.0, 1.0, 3.0])), [True, False, False, True])
    assert moving_mask(np.array([4.0, 4.0, 4.0])).all()
    assert moving_mask(np.array([np.inf, np.inf])).all()
    assert moving_mask(np.array([np.inf, 7.0])).tolist() == [True, False]


def test_lattice_neighbourhood_is_moore_radius_2_clipped() -> None:
    nb, d = lattice_neighbourhood(7, 2)
    assert nb.shape == (49, 49) and not nb.diagonal().any()
    np.testing.assert_array_equal(nb, nb.T)
    assert sorted(np.flatnonzero(nb[0]).tolist()) == [1, 2, 7, 8, 9, 14, 15, 16]  # corner: 3 x 3 - 1
    assert nb[3].sum() == 3 * 5 - 1  # middle of the top edge
    assert nb[24].sum() == 5 * 5 - 1  # centre
    assert d[0, 8] == pytest.approx(math.sqrt(2)) and d[0, 16] == pytest.approx(math.sqrt(8)) and d[24, 26] == 2.0
    # sigma sums over the neighbourhood only: all equal values -> S * neighbourhood size
    np.testing.assert_allclose(noise_sigma(np.zeros(49), 0.1, nb), 0.1 * nb.sum(axis=1))


# -- the optimiser ----------------------------------------------------------------------------
@pytest.mark.parametrize("topology", ["full", "lattice"])
def test_one_step_of_the_class_composes_the_kernels(topology: str) -> None:
    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 4.0, 3.0])
    n = 9
    opt = HOD(popsize=n, strength=0.3, topology=topology, radius=1)  # type: ignore[arg-type]
    opt.setup(lo, hi, make_rng(4), budget=90)
    replay = make_rng(4)
    O = replay.uniform(lo, hi, size=(n, 3))
    X = opt.ask()
    np.testing.assert_array_equal(X, O)
    f = np.array([4.0, 2.0, 9.0, 2.0, 0.5, 7.0, np.inf, 3.0, 1.0])
    opt.tell(X, f)
    if topology == "full":
        nb, d = ~np.eye(n, dtype=bool), opinion_distances(O)
    else:
        nb, d = lattice_neighbourhood(3, 1)
    W = influence_weights(social_rank(f), d, nb)
    expected = opinion_update(
        O,
        opinion_drift_fixed_order(O, W),
        noise_sigma(f, 0.3, nb),
        replay.standard_normal((n, 3)),
        moving_mask(f),
        lo,
        hi,
    )
    new = opt.ask()
    np.testing.assert_array_equal(new, expected)
    np.testing.assert_array_equal(new[4], O[4])  # the elite (f = 0.5) stays
    assert not np.array_equal(new[0], O[0])


def test_lattice_needs_a_square_population() -> None:
    with pytest.raises(MetaoptError, match="perfect square"):
        HOD(topology="lattice").setup(np.zeros(2), np.ones(2), make_rng(0))
    HOD(popsize=49, topology="lattice").setup(np.zeros(2), np.ones(2), make_rng(0))


def test_bad_hyperparameters_are_named() -> None:
    bad: list[tuple[dict[str, object], str]] = [
        ({"topology": "ring"}, "topology"),
        ({"fitness_scale": "log"}, "fitness_scale"),
        ({"strength": -1.0}, "strength"),
        ({"popsize": 1}, "popsize"),
        ({"popsize": 49, "topology": "lattice", "radius": 0}, "radius"),
    ]
    for kwargs, word in bad:
        with pytest.raises(MetaoptError, match=word):
            HOD(**kwargs).setup(np.zeros(2), np.ones(2), make_rng(0))  # type: ignore[arg-type]


def test_stays_in_the_box_with_nan_values() -> None:
    lo, hi = np.array([-2.0, 10.0]), np.array([-1.0, 30.0])
    opt = HOD(popsize=8, strength=10.0).setup(lo, hi, make_rng(2), budget=400)
    for k in range(30):
        X = opt.ask()
        assert np.all((X >= lo) & (X <= hi))
        f = X[:, 0] + X[:, 1]
        f[k % 8] = np.nan
        opt.tell(X, f)


def test_optimises_a_shifted_sphere() -> None:
    shift = np.array([2.7, -3.1, 1.9, -0.6, 3.3])

    def sphere(X: np.ndarray) -> np.ndarray:
        return np.sum((X - shift) ** 2, axis=1)

    problem = FunctionProblem(sphere, np.full(5, -5.0), np.full(5, 5.0), x_opt=shift, f_opt=0.0)
    errs = [minimize(problem, HOD(strength=1e-3), budget=6000, seed=s).f for s in range(3)]
    lattice = minimize(problem, HOD(popsize=49, strength=1e-3, topology="lattice"), budget=6000, seed=0).f
    rand = minimize(problem, "random_search", budget=6000, seed=0).f
    assert max(errs) < 0.03, errs
    assert lattice < 0.02, lattice
    assert rand > 30 * max(*errs, lattice), (rand, errs, lattice)


def test_default_beats_random_search_on_shifted_rastrigin() -> None:
    shift = np.array([2.7, -3.1, 1.9, -0.6, 3.3, 1.1, -2.2, 0.4, -4.0, 2.5])

    def rastrigin(X: np.ndarray) -> np.ndarray:
        Z = X - shift
        return 10.0 * Z.shape[1] + np.sum(Z * Z - 10.0 * np.cos(2 * np.pi * Z), axis=1)

    problem = FunctionProblem(rastrigin, np.full(10, -5.12), np.full(10, 5.12))
    hod = np.median([minimize(problem, "hod", budget=6000, seed=s).f for s in range(3)])
    rand = np.median([minimize(problem, "random_search", budget=6000, seed=s).f for s in range(3)])
    assert hod < 0.7 * rand, (hod, rand)  # measured: about 36 against 80
