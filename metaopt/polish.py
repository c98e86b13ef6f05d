"""Local polish: continue a metaheuristic's result with a local solver from its best point.

A metaheuristic finds the basin; a local least-squares solver reaches the floor of it in
a few dozen evaluations (docs/IMU.md section 5). :func:`polish` runs the solver from
``result.x`` and joins the two runs into one :class:`~metaopt.result.Result` whose books
read as one run: the history is the metaheuristic's followed by the polish's (best-so-far
continued across the join), evaluations, iterations and times are summed.

The job's ``polish`` setting is resolved by :func:`resolve_polish`: ``auto`` (the default) is
``lm`` for a problem that wants a polish and has a least-squares form (the IMU calibrations,
:attr:`Problem.wants_polish <metaopt.problem.Problem.wants_polish>`) when the optimiser is not
itself a local solver (:attr:`Optimizer.local_solver <metaopt.optimizer.Optimizer.local_solver>`),
as scipy's ``differential_evolution`` polishes by default; ``null`` is no polish (an optimiser
alone: the paper's HOD, the experiments that compare optimisers); any other name is that polish.
"""

from __future__ import annotations

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.minimize import minimize, named_params
from metaopt.optimizer import Optimizer
from metaopt.problem import Problem
from metaopt.registry import get_optimizer
from metaopt.result import Result

AUTO = "auto"


def resolve_polish(setting: str | None, problem: Problem, optimizer: Optimizer) -> str | None:
    """The polish a job runs for its ``polish`` setting: ``None``, a method name, or for ``"auto"``
    ``"lm"`` when ``problem.wants_polish``, the problem has a least-squares form and the optimiser
    is not a local solver (else None)."""
    if setting is None or setting == "" or setting is False:
        return None
    if setting != AUTO:
        return str(setting)
    if not problem.wants_polish or optimizer.local_solver or problem.least_squares_form() is None:
        return None
    return "lm"


def polish(
    problem: Problem,
    result: Result,
    *,
    method: str = "lm",
    budget: int = 2000,
    seed: int = 0,
    blas_threads: int | None = 1,
) -> Result:
    """Run the local solver ``method`` from ``result.x`` for at most ``budget`` evaluations.

    ``method="lm"`` (default) is Levenberg-Marquardt without restarts (it stops when it
    converges) and needs a problem with residuals; any other registered optimiser name is
    run with its default hyperparameters from ``x0 = result.x``.

    Returns a Result with: ``x, f`` the better of the two runs; ``history`` both histories
    joined (best-so-far continued); ``n_evals``, ``n_iterations``, ``wall_time``,
    ``eval_time`` and ``budget`` summed; ``stop_reason`` the polish's; ``optimizer``
    ``"<metaheuristic>+<method>"``; ``notes`` what the polish minimised. ``blas_threads`` as for
    :func:`~metaopt.minimize.minimize`. ``method="lm"`` on a
    problem without residuals polishes its :meth:`~metaopt.problem.Problem.least_squares_form`
    (the IMU paper cost: its squared form) and re-evaluates the polished point on this cost
    (one evaluation more in the books).
    """
    target, what = problem, "the same cost"
    if method == "lm":
        form = problem.least_squares_form()
        if form is None:
            raise MetaoptError(
                f"polish=lm needs a least-squares problem, but {problem.name or type(problem).__name__!r} has no "
                "residual form; choose a squared or moments cost, or another polish method"
            )
        target, what = form
        opt: Optimizer = get_optimizer("lm", restarts=False)
    else:
        opt = get_optimizer(method)
    local = minimize(
        target, opt, budget=budget, seed=seed, x0=np.asarray(result.x, dtype=float), blas_threads=blas_threads
    )
    before = float(result.history[-1]) if result.history.size else np.inf
    if target is problem:
        local_f, local_history, extra = float(local.f), local.history, 0
    else:
        # the polish minimised another cost: its values are not this problem's, so the books
        # carry the best-so-far of this cost, known again once the polished point is evaluated
        local_f = float(problem.evaluate(local.x[None, :])[0])
        local_history = np.append(np.full(local.n_evals, before), min(before, local_f))
        extra = 1
    history = np.concatenate([result.history, np.minimum(local_history, before)])
    better = local_f < result.f
    x = local.x if better else np.asarray(result.x, dtype=float)
    note = f"polish={method} on {what}" + ("" if better else "; it did not improve this cost, the start was kept")
    return Result(
        x=x,
        f=float(local_f if better else result.f),
        params=named_params(problem, x),
        n_evals=result.n_evals + local.n_evals + extra,
        n_iterations=result.n_iterations + local.n_iterations,
        wall_time=result.wall_time + local.wall_time,
        eval_time=result.eval_time + local.eval_time,
        stop_reason=local.stop_reason,
        history=history,
        problem=result.problem,
        optimizer=f"{result.optimizer}+{method}",
        seed=result.seed,
        budget=(result.budget or result.n_evals) + budget,
        f_opt=result.f_opt,
        notes=(*result.notes, note),
    )


__all__ = ["AUTO", "polish", "resolve_polish"]
