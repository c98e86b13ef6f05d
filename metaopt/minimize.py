"""The run loop: :func:`minimize` owns the budget, the best-so-far and the stop rules.

Pattern of pycma and pymoo: ``while not stop: X = opt.ask(); opt.tell(X, f(X))``,
with the books kept here rather than trusted to the optimiser. The budget is exact:
when a population would overshoot it, only the first rows are evaluated and the run
ends there (that last partial population is not told).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer
from metaopt.problem import Problem
from metaopt.registry import get_optimizer, get_problem
from metaopt.result import Result
from metaopt.space import FloatArray, UnitCubeMap


@dataclass
class RunState:
    """What a callback sees after each completed iteration (read-only by convention)."""

    iteration: int
    n_evals: int
    budget: int
    best_f: float
    best_x: FloatArray | None
    elapsed: float


Callback = Callable[[RunState], bool | None]
"""Called after each iteration; returning ``True`` stops the run (reason ``callback``)."""


def make_rng(seed: int | np.random.SeedSequence) -> np.random.Generator:
    """The project's one seed rule: a PCG64 generator from ``SeedSequence(seed)``."""
    if isinstance(seed, np.random.SeedSequence):
        return np.random.Generator(np.random.PCG64(seed))
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise MetaoptError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed))))


def minimize(
    problem: Problem | str,
    optimizer: Optimizer | str,
    *,
    budget: int,
    seed: int,
    space: Literal["unit", "native"] = "unit",
    target: float | None = None,
    max_iterations: int | None = None,
    stagnation: int | None = None,
    stagnation_tol: float = 0.0,
    time_limit: float | None = None,
    callbacks: Iterable[Callback] = (),
    x0: ArrayLike | None = None,
) -> Result:
    """Minimise ``problem`` with ``optimizer`` for exactly at most ``budget`` evaluations.

    Parameters
    ----------
    problem, optimizer
        Instances, or registry names (created with default parameters).
    budget
        Maximum number of objective evaluations (exact: the last batch is trimmed).
    seed
        Non-negative integer; the optimiser's only source of randomness.
    space
        ``"unit"`` (default): the optimiser searches ``[0, 1]^d``, mapped affinely onto the
        problem's box. ``"native"``: it searches the box itself.
    target
        Stop once a value ``<= target`` is seen.
    max_iterations
        Stop after this many ask/tell rounds.
    stagnation
        Stop after this many rounds without an improvement larger than ``stagnation_tol``.
    time_limit
        Stop once this many seconds have passed (checked between rounds).
    callbacks
        Functions of a :class:`RunState`, called after every round.
    x0
        Optional start point in the problem's coordinates (local solvers start there).
    """
    prob = get_problem(problem) if isinstance(problem, str) else problem
    opt = (get_optimizer(optimizer) if isinstance(optimizer, str) else optimizer).clone()
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 1:
        raise MetaoptError(f"budget must be a positive integer number of evaluations, got {budget!r}")
    budget = int(budget)
    if space not in ("unit", "native"):
        raise MetaoptError(f"space must be 'unit' or 'native', got {space!r}")
    rng = make_rng(seed)
    cube = UnitCubeMap(prob.lower, prob.upper)
    if opt.wants_residuals and not prob.has_residuals:
        raise MetaoptError(
            f"optimizer {opt.name!r} needs a least-squares problem, but {prob.name!r} has no residual form; "
            "choose a problem option with a squared cost or another optimizer"
        )
    if x0 is not None and np.shape(x0) != (prob.dim,):
        raise MetaoptError(f"x0 must have {prob.dim} entries, got shape {np.shape(x0)}")
    if space == "unit":
        x0_opt = None if x0 is None else cube.to_unit(np.asarray(x0, dtype=float))
        opt.setup(np.zeros(prob.dim), np.ones(prob.dim), rng, budget, x0=x0_opt)
        to_native: Callable[[FloatArray], FloatArray] = cube.to_native
    else:
        opt.setup(prob.lower, prob.upper, rng, budget, x0=x0)
        to_native = _identity
    try:
        return _run(
            prob,
            opt,
            to_native,
            budget,
            seed,
            target,
            max_iterations,
            stagnation,
            stagnation_tol,
            time_limit,
            list(callbacks),
        )
    finally:
        opt.close()


def _run(
    prob: Problem,
    opt: Optimizer,
    to_native: Callable[[FloatArray], FloatArray],
    budget: int,
    seed: int | np.random.SeedSequence,
    target: float | None,
    max_iterations: int | None,
    stagnation: int | None,
    stagnation_tol: float,
    time_limit: float | None,
    callbacks: list[Callback],
) -> Result:
    R = None
    history = np.empty(budget)
    n_evals = iteration = since_improvement = 0
    best_f, best_x = np.inf, None
    eval_time = 0.0
    t0 = time.perf_counter()
    reason = "budget"
    while True:
        if n_evals >= budget:
            reason = "budget"
            break
        U = opt.ask()
        k = min(U.shape[0], budget - n_evals)
        X = to_native(U[:k])
        te = time.perf_counter()
        if opt.wants_residuals:
            f, R = prob.evaluate_residuals(X)
        else:
            f = prob.evaluate(X)
        eval_time += time.perf_counter() - te
        finite = np.where(np.isfinite(f), f, np.inf)
        i_min = int(finite.argmin())
        f_min = float(finite[i_min])
        improved = f_min < best_f - stagnation_tol
        # best-so-far per evaluation: the running minimum of this batch, floored by the old best
        h = history[n_evals : n_evals + k]
        np.minimum.accumulate(finite, out=h)
        np.minimum(h, best_f, out=h)
        if f_min < best_f:
            best_f, best_x = f_min, X[i_min].copy()
        n_evals += k
        if k < U.shape[0]:
            reason = "budget"
            break
        opt.tell(U, f, R)
        iteration += 1
        since_improvement = 0 if improved else since_improvement + 1
        elapsed = time.perf_counter() - t0
        stop_by_callback = False
        if callbacks:
            state = RunState(iteration, n_evals, budget, best_f, best_x, elapsed)
            stop_by_callback = any([bool(cb(state)) for cb in callbacks])
        if target is not None and best_f <= target:
            reason = "target"
        elif max_iterations is not None and iteration >= max_iterations:
            reason = "max_iterations"
        elif stagnation is not None and since_improvement >= stagnation:
            reason = "stagnation"
        elif time_limit is not None and elapsed >= time_limit:
            reason = "time_limit"
        elif stop_by_callback:
            reason = "callback"
        elif opt.stop() is not None:
            reason = "optimizer"
        else:
            continue
        break
    wall = time.perf_counter() - t0
    if best_x is None:  # every value was NaN/inf: report the first point asked
        best_x = to_native(U[:1])[0].copy()
    return Result(
        x=best_x,
        f=best_f,
        params=named_params(prob, best_x),
        n_evals=n_evals,
        n_iterations=iteration,
        wall_time=wall,
        eval_time=eval_time,
        stop_reason=reason,
        history=history[:n_evals].copy(),
        problem=prob.name or type(prob).__name__,
        optimizer=opt.name or type(opt).__name__,
        seed=int(seed) if not isinstance(seed, np.random.SeedSequence) else None,
        budget=budget,
        f_opt=prob.f_opt,
    )


def named_params(problem: Problem, x: FloatArray) -> dict[str, float]:
    names = problem.param_names or tuple(f"x{i}" for i in range(problem.dim))
    return {n: float(v) for n, v in zip(names, x, strict=True)}


def _identity(X: FloatArray) -> FloatArray:
    return X


__all__ = ["Callback", "RunState", "make_rng", "minimize", "named_params"]
