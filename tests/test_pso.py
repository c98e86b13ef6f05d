"""Tests of metaopt.optimizers.pso: kernels against hand-computed Eq. 16-20, then the optimiser."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from metaopt import FunctionProblem, MetaoptError, minimize
from metaopt.minimize import make_rng
from metaopt.optimizers.pso import (
    PSO,
    apply_bounds,
    clamp_velocity,
    inertia_weight,
    update_personal_best,
    velocity_update,
)

ROOT = Path(__file__).resolve().parents[1]


# -- kernels --------------------------------------------------------------------------------
def test_velocity_update_matches_hand_computation() -> None:
    x = np.array([[0.2, 0.5], [0.6, 0.1]])
    v = np.array([[0.1, -0.1], [0.0, 0.2]])
    lbest = np.array([[0.3, 0.4], [0.6, 0.1]])
    gbest = np.array([0.3, 0.4])
    r1 = np.array([[0.5, 0.25], [1.0, 0.0]])
    r2 = np.array([[0.1, 0.2], [0.3, 0.4]])
    new = velocity_update(v, x, lbest, gbest, 0.7, 2.0, 2.0, r1, r2)
    # v = w v + c1 r1 (lbest - x) + c2 r2 (gbest - x), component by component
    expected = np.array(
        [
            [0.7 * 0.1 + 2 * 0.5 * 0.1 + 2 * 0.1 * 0.1, 0.7 * -0.1 + 2 * 0.25 * -0.1 + 2 * 0.2 * -0.1],
            [0.0 + 2 * 1.0 * 0.0 + 2 * 0.3 * -0.3, 0.7 * 0.2 + 2 * 0.0 * 0.0 + 2 * 0.4 * 0.3],
        ]
    )
    np.testing.assert_allclose(new, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(new, [[0.19, -0.16], [-0.18, 0.38]], atol=1e-15)
    # clamp at 0.25 affects only the 0.38 component
    np.testing.assert_allclose(clamp_velocity(new, np.array([0.25, 0.25])), [[0.19, -0.16], [-0.18, 0.25]])
    assert clamp_velocity(new, None) is new


def test_inertia_weight_schedule_is_linear() -> None:
    assert inertia_weight(0, 10, 0.9, 0.4) == pytest.approx(0.9)
    assert inertia_weight(5, 10, 0.9, 0.4) == pytest.approx(0.65)
    assert inertia_weight(10, 10, 0.9, 0.4) == pytest.approx(0.4)
    assert inertia_weight(25, 10, 0.9, 0.4) == pytest.approx(0.4)  # held after the end


def test_inertia_runs_from_w_max_to_w_min_over_the_budget() -> None:
    opt = PSO(popsize=5).setup(np.zeros(2), np.ones(2), make_rng(0), budget=50)  # 10 generations, 9 updates
    assert opt.max_iterations == 10
    ws = []
    for _ in range(9):
        X = opt.ask()
        opt.tell(X, np.sum(X**2, axis=1))
        ws.append(opt.w)
    np.testing.assert_allclose(ws, np.linspace(0.9, 0.4, 9), atol=1e-12)


def test_clip_rule_sets_bound_and_stops_velocity() -> None:
    lo, hi = np.zeros(3), np.ones(3)
    x = np.array([[1.3, 0.5, -0.2]])
    v = np.array([[0.5, 0.1, -0.4]])
    xn, vn = apply_bounds(x, v, lo, hi, "clip")
    np.testing.assert_array_equal(xn, [[1.0, 0.5, 0.0]])
    np.testing.assert_array_equal(vn, [[0.0, 0.1, 0.0]])


def test_reflect_rule_mirrors_and_flips_velocity_per_reflection() -> None:
    lo, hi = np.zeros(5), np.ones(5)
    x = np.array([[1.3, -0.2, 2.3, -1.2, 0.4]])
    v = np.array([[0.5, -0.3, 1.5, -1.4, 0.2]])
    xn, vn = apply_bounds(x, v, lo, hi, "reflect")
    # 1.3 -> 0.7 (one reflection), -0.2 -> 0.2 (one), 2.3 -> -0.3 -> 0.3 (two), -1.2 -> 1.2 -> 0.8 (two)
    np.testing.assert_allclose(xn, [[0.7, 0.2, 0.3, 0.8, 0.4]], atol=1e-12)
    np.testing.assert_array_equal(vn, [[-0.5, 0.3, 1.5, -1.4, 0.2]])


def test_bound_rules_leave_inside_points_alone() -> None:
    rng = np.random.default_rng(3)
    x, v = rng.random((4, 3)), rng.normal(size=(4, 3))
    for rule in ("clip", "reflect"):
        xn, vn = apply_bounds(x, v, np.zeros(3), np.ones(3), rule)
        np.testing.assert_array_equal(xn, x)
        np.testing.assert_array_equal(vn, v)


def test_personal_best_accepts_ties_and_never_non_finite() -> None:
    lbest = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    lbest_f = np.array([1.0, 2.0, np.inf])
    x = np.array([[5.0, 5.0], [6.0, 6.0], [7.0, 7.0]])
    f = np.array([1.0, 3.0, np.inf])  # tie -> replaced (f <= f(lbest)); worse -> kept; inf -> kept
    nb, nf = update_personal_best(lbest, lbest_f, x, f)
    np.testing.assert_array_equal(nb, [[5.0, 5.0], [1.0, 1.0], [2.0, 2.0]])
    np.testing.assert_array_equal(nf, [1.0, 2.0, np.inf])


# -- the optimiser ----------------------------------------------------------------------------
def test_one_step_of_the_class_is_eq_16_to_20() -> None:
    """Replay the generator: the class must compose exactly the kernels of the paper's equations."""
    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 4.0, 3.0])
    opt = PSO(popsize=4, vmax=None, bound="clip").setup(lo, hi, make_rng(11), budget=400)
    replay = make_rng(11)
    x0 = replay.uniform(lo, hi, size=(4, 3))
    X = opt.ask()
    np.testing.assert_array_equal(X, x0)
    f = np.array([3.0, 1.0, np.inf, 2.0])
    opt.tell(X, f)
    r1, r2 = replay.random((4, 3)), replay.random((4, 3))
    # v(0) = 0 and lbest = x0 (particle 2's inf does not replace it); gbest = particle 1 (f = 1)
    v = 0.9 * 0.0 + 2.0 * r1 * (x0 - x0) + 2.0 * r2 * (x0[1] - x0)
    outside = (x0 + v < lo) | (x0 + v > hi)
    np.testing.assert_allclose(opt.ask(), np.clip(x0 + v, lo, hi), rtol=0, atol=1e-15)
    np.testing.assert_allclose(opt.v, np.where(outside, 0.0, v), rtol=0, atol=1e-15)
    assert opt.w == 0.9
    np.testing.assert_array_equal(opt.gbest, x0[1])
    assert opt.gbest_f == 1.0


def test_nan_and_inf_never_become_a_best() -> None:
    opt = PSO(popsize=3).setup(np.zeros(2), np.ones(2), make_rng(0), budget=30)
    X = opt.ask()
    opt.tell(X, np.array([np.nan, np.inf, -np.inf]))
    assert np.all(np.isinf(opt.lbest_f)) and opt.gbest_f == np.inf
    X = opt.ask()
    assert np.all((X >= 0) & (X <= 1))
    opt.tell(X, np.array([np.nan, 4.0, np.inf]))
    assert opt.gbest_f == 4.0
    np.testing.assert_array_equal(opt.gbest, X[1])


@pytest.mark.parametrize("bound", ["clip", "reflect"])
@pytest.mark.parametrize("vmax", [0.2, None])
def test_never_leaves_the_box(bound: str, vmax: float | None) -> None:
    lo, hi = np.array([-2.0, 10.0]), np.array([-1.0, 30.0])
    opt = PSO(popsize=10, vmax=vmax, bound=bound).setup(lo, hi, make_rng(1), budget=1000)  # type: ignore[arg-type]
    for _ in range(40):
        X = opt.ask()
        assert np.all((X >= lo) & (X <= hi))
        opt.tell(X, -np.sum(X, axis=1))  # optimum in a corner: pushes particles against the walls


def test_x0_seeds_particle_zero() -> None:
    opt = PSO(popsize=4).setup(np.zeros(2), np.ones(2), make_rng(0), budget=40, x0=np.array([0.25, 0.75]))
    np.testing.assert_array_equal(opt.ask()[0], [0.25, 0.75])


def test_bad_hyperparameters_are_named() -> None:
    for kwargs, word in [({"bound": "wrap"}, "bound"), ({"vmax": 0.0}, "vmax"), ({"popsize": 0}, "popsize")]:
        with pytest.raises(MetaoptError, match=word):
            PSO(**kwargs).setup(np.zeros(2), np.ones(2), make_rng(0))  # type: ignore[arg-type]


def test_optimises_a_shifted_sphere() -> None:
    shift = np.array([2.7, -3.1, 1.9, -0.6, 3.3])

    def sphere(X: np.ndarray) -> np.ndarray:
        return np.sum((X - shift) ** 2, axis=1)

    problem = FunctionProblem(sphere, np.full(5, -5.0), np.full(5, 5.0), x_opt=shift, f_opt=0.0)
    errs = [minimize(problem, "pso", budget=4000, seed=s).f for s in range(3)]
    rand = minimize(problem, "random_search", budget=4000, seed=0).f
    assert max(errs) < 1e-4, errs  # measured: 1e-6 ... 7e-6
    assert rand > 1000 * max(errs), (rand, errs)


def test_same_seed_same_result() -> None:
    def f(X: np.ndarray) -> np.ndarray:
        return np.sum(np.abs(X - 0.3), axis=1)

    problem = FunctionProblem(f, np.zeros(3), np.ones(3))
    a, b = (minimize(problem, PSO(popsize=7, bound="reflect"), budget=300, seed=5) for _ in range(2))
    np.testing.assert_array_equal(a.history, b.history)
