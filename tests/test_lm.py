"""The ``lm`` optimiser (batched Jacobian, restarts, bounds) and :func:`metaopt.polish.polish`."""

import numpy as np
import pytest

from metaopt import minimize
from metaopt.errors import MetaoptError
from metaopt.optimizer import forward_difference_stencil
from metaopt.optimizers.lm import LevenbergMarquardt
from metaopt.polish import polish
from metaopt.problem import FunctionProblem, Problem
from metaopt.testing import OPTIMIZER_CHECKS, check_optimizer, check_other_seed_other_result


class Rosenbrock(Problem):
    """Residuals ``(10 (x1 - x0^2), 1 - x0)``; records the size of every batch it evaluates."""

    def __init__(self) -> None:
        super().__init__([-2.0, -1.0], [2.0, 3.0], x_opt=[1.0, 1.0], f_opt=0.0)
        self.batches: list[np.ndarray] = []

    def _residuals(self, X):  # the run loop asks a least-squares optimiser's points here only
        self.batches.append(X.copy())
        return np.column_stack([10 * (X[:, 1] - X[:, 0] ** 2), 1 - X[:, 0]])

    def _evaluate(self, X):
        return np.sum(self._residuals(X) ** 2, axis=1)


def test_conformance_default_and_minpack():
    check_optimizer(LevenbergMarquardt())
    # MINPACK solves the suite's linear least-squares check exactly (f = 0) from the box centre
    # before any restart, so its runs cannot differ by seed; every other rule holds.
    for check in OPTIMIZER_CHECKS:
        if check is not check_other_seed_other_result:
            check(LevenbergMarquardt(method="lm"))


@pytest.mark.parametrize("method", ["trf", "lm"])
def test_solves_rosenbrock_with_two_asks_per_iteration(method):
    p = Rosenbrock()
    res = minimize(p, LevenbergMarquardt(method=method, restarts=False), budget=2000, seed=0)
    assert res.f < 1e-20 and np.allclose(res.x, 1.0, atol=1e-10)
    assert res.stop_reason == "optimizer" and res.n_evals < 300
    sizes = [len(b) for b in p.batches]
    assert sizes[0] == 1 and set(sizes) <= {1, 2}  # trial points alone, stencils as one batch of d = 2
    np.testing.assert_allclose(p.batches[0][0], [0.0, 1.0])  # no x0: the centre of the box


def test_starts_at_x0_and_stays_in_the_box():
    p = Rosenbrock()
    minimize(p, LevenbergMarquardt(restarts=False), budget=200, seed=0, x0=[-1.5, 2.5])
    np.testing.assert_allclose(p.batches[0][0], [-1.5, 2.5])
    X = np.concatenate(p.batches)
    assert np.all(X >= p.lower) and np.all(X <= p.upper)


def test_restarts_spend_the_whole_budget_and_keep_the_best():
    p = Rosenbrock()
    opt = LevenbergMarquardt()
    res = minimize(p, opt, budget=700, seed=3)
    assert res.n_evals == 700 and res.stop_reason == "budget"
    assert res.f < 1e-20 and np.all(np.diff(res.history) <= 0)
    assert len(np.concatenate(p.batches)) == 700


def test_lm_stops_at_convergence_on_a_single_basin_problem():
    from problems.imu.fit.accel import ImuAccel

    p = ImuAccel(model="tri9", cost="moments")
    res = minimize(p, LevenbergMarquardt(), budget=10_000, seed=0)
    assert res.stop_reason == "optimizer" and res.n_evals < 300  # no restarts spending the budget
    forced = minimize(p, LevenbergMarquardt(restarts=True), budget=2000, seed=0)
    assert forced.n_evals == 2000 and forced.f == pytest.approx(res.f, rel=1e-6)  # restarts found nothing better


def test_forward_stencil_steps_backwards_at_the_upper_bound():
    X, h = forward_difference_stencil(np.array([0.0, 1.0]), np.zeros(2), np.ones(2), 1e-7)
    assert h[0] > 0 and h[1] < 0
    np.testing.assert_array_equal(X, [[0.0, 1.0], [1e-7, 1.0], [0.0, 1.0 - 1e-7]])


def test_bad_hyperparameters_and_problems_without_residuals():
    with pytest.raises(MetaoptError, match="method"):
        minimize(Rosenbrock(), LevenbergMarquardt(method="dogbox"), budget=10, seed=0)
    with pytest.raises(MetaoptError, match="diff_step"):
        minimize(Rosenbrock(), LevenbergMarquardt(diff_step=0.0), budget=10, seed=0)
    plain = FunctionProblem(lambda X: np.sum(X**2, axis=1), [-1, -1], [1, 1])
    with pytest.raises(MetaoptError, match="residual"):
        minimize(plain, "lm", budget=10, seed=0)
    with pytest.raises(MetaoptError, match="residual"):
        polish(plain, minimize(plain, "random_search", budget=10, seed=0))


def test_polish_continues_the_books():
    p = Rosenbrock()
    first = minimize(p, "random_search", budget=100, seed=1)
    res = polish(p, first, budget=500, seed=0)
    assert res.f < 1e-20 < first.f
    assert 100 < res.n_evals < 600 and len(np.concatenate(p.batches)) == res.n_evals
    assert len(res.history) == res.n_evals
    np.testing.assert_array_equal(res.history[:100], first.history)
    assert np.all(np.diff(res.history) <= 0) and res.history[-1] == res.f
    assert res.stop_reason == "optimizer" and res.optimizer == "random_search+lm" and res.budget == 600
    assert res.wall_time >= first.wall_time and res.n_iterations > first.n_iterations
    # the polish starts from the metaheuristic's best point
    polished_first_point = np.concatenate(p.batches)[first.n_evals]
    np.testing.assert_allclose(polished_first_point, first.x, rtol=1e-12)


def test_polish_imu_accel_after_a_short_pso():
    from problems.imu.fit.accel import ImuAccel

    p = ImuAccel(model="tri9", cost="moments")
    first = minimize(p, "pso", budget=500, seed=0)
    res = polish(p, first, budget=500, seed=0)
    assert res.f < 0.1 * first.f and res.n_evals <= 1000
    assert p.solution_report(res.x).static_norm_rms_m_s2 < 0.012
