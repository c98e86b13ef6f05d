"""The run loop: :func:`minimize` owns the budget, the best-so-far and the stop rules.

Pattern of pycma and pymoo: ``while not stop: X = opt.ask(); opt.tell(X, f(X))``,
with the books kept here rather than trusted to the optimiser. The budget is exact:
when a population would overshoot it, only the first rows are evaluated and the run
ends there (that last partial population is not told).

Every setting is validated before anything runs (:class:`RunSettings`); during the run
each asked batch is checked to lie in the optimiser's box (one vectorised test per ask)
and the best-so-far history grows geometrically, so memory follows the evaluations made,
not the budget.
"""

from __future__ import annotations

import numbers
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from threadpoolctl import threadpool_limits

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


@dataclass(frozen=True)
class RunSettings:
    """The budget and stop rules of one run, validated when built (a :class:`MetaoptError` says what is wrong).

    ``seed`` is what the :class:`Result` reports (None when the run was seeded with a
    ``SeedSequence``). Integers are stored as ``int``, numbers as ``float``.
    """

    budget: int
    seed: int | None
    target: float | None = None
    max_iterations: int | None = None
    stagnation: int | None = None
    stagnation_tol: float = 0.0
    time_limit: float | None = None
    callbacks: tuple[Callback, ...] = ()

    def __post_init__(self) -> None:
        if not _is_int(self.budget) or self.budget < 1:
            raise MetaoptError(f"budget must be a positive integer number of evaluations, got {self.budget!r}")
        set_ = object.__setattr__
        set_(self, "budget", int(self.budget))
        for name, what in (("max_iterations", "ask/tell rounds"), ("stagnation", "rounds without improvement")):
            value = getattr(self, name)
            if value is not None:
                if not _is_int(value) or value < 1:
                    raise MetaoptError(
                        f"{name} must be a positive integer number of {what}, or None for no limit; got {value!r}"
                    )
                set_(self, name, int(value))
        if self.target is not None:
            if not _is_number(self.target) or np.isnan(self.target):
                raise MetaoptError(
                    "target must be a number other than NaN (the run stops once a value <= target is seen), "
                    f"or None; got {self.target!r}"
                )
            set_(self, "target", float(self.target))
        if self.time_limit is not None:
            if not _is_number(self.time_limit) or not 0 < self.time_limit < np.inf:
                raise MetaoptError(
                    f"time_limit must be a positive, finite number of seconds, or None for no limit; "
                    f"got {self.time_limit!r}"
                )
            set_(self, "time_limit", float(self.time_limit))
        if not _is_number(self.stagnation_tol) or not 0 <= self.stagnation_tol < np.inf:
            raise MetaoptError(
                f"stagnation_tol must be a finite number >= 0 (the improvement that resets the stagnation count); "
                f"got {self.stagnation_tol!r}"
            )
        set_(self, "stagnation_tol", float(self.stagnation_tol))
        set_(self, "callbacks", tuple(self.callbacks))
        for cb in self.callbacks:
            if not callable(cb):
                raise MetaoptError(f"callbacks must be functions of a RunState, got {cb!r}")


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def minimize(
    problem: Problem | str,
    optimizer: Optimizer | str,
    *,
    budget: int,
    seed: int | np.random.SeedSequence,
    space: Literal["unit", "native"] = "unit",
    target: float | None = None,
    max_iterations: int | None = None,
    stagnation: int | None = None,
    stagnation_tol: float = 0.0,
    time_limit: float | None = None,
    callbacks: Iterable[Callback] = (),
    x0: ArrayLike | None = None,
    blas_threads: int | None = 1,
) -> Result:
    """Minimise ``problem`` with ``optimizer`` for exactly at most ``budget`` evaluations.

    Every argument is checked before anything runs; a bad one raises
    :class:`~metaopt.errors.MetaoptError` saying what was wrong.

    Parameters
    ----------
    problem, optimizer
        Instances, or registry names (created with default parameters).
    budget
        Maximum number of objective evaluations (exact: the last batch is trimmed). Memory
        grows with the evaluations actually made, not with the budget.
    seed
        Non-negative integer; the optimiser's only source of randomness.
    space
        ``"unit"`` (default): the optimiser searches ``[0, 1]^d``, mapped affinely onto the
        problem's box. ``"native"``: it searches the box itself. Either way an optimiser
        that asks a point outside its box is refused (a bug in that optimiser).
    target
        Stop once a value ``<= target`` is seen (not NaN).
    max_iterations
        Stop after this many ask/tell rounds (a positive integer).
    stagnation
        Stop after this many rounds without an improvement larger than ``stagnation_tol`` (>= 0).
    time_limit
        Stop once this many seconds have passed (positive and finite; checked between rounds).
    callbacks
        Functions of a :class:`RunState`, called after every round.
    x0
        Optional start point in the problem's coordinates (local solvers start there):
        ``d`` finite numbers.
    blas_threads
        BLAS threads during the run (default 1: the small products of a population step are
        several times slower on many threads, and a run gives the same bits in Python as on
        the command line); None leaves the libraries' own setting.
    """
    rng = make_rng(seed)
    settings = RunSettings(
        budget=budget,
        seed=None if isinstance(seed, np.random.SeedSequence) else int(seed),
        target=target,
        max_iterations=max_iterations,
        stagnation=stagnation,
        stagnation_tol=stagnation_tol,
        time_limit=time_limit,
        callbacks=tuple(callbacks),
    )
    if space not in ("unit", "native"):
        raise MetaoptError(f"space must be 'unit' or 'native', got {space!r}")
    if blas_threads is not None and (
        isinstance(blas_threads, bool) or not isinstance(blas_threads, int) or blas_threads < 1
    ):
        raise MetaoptError(f"blas_threads must be a positive integer or None, got {blas_threads!r}")
    with threadpool_limits(limits=blas_threads):
        return _minimize(problem, optimizer, rng, settings, space, x0)


def _minimize(
    problem: Problem | str,
    optimizer: Optimizer | str,
    rng: np.random.Generator,
    settings: RunSettings,
    space: str,
    x0: ArrayLike | None,
) -> Result:
    prob = get_problem(problem) if isinstance(problem, str) else problem
    opt = (get_optimizer(optimizer) if isinstance(optimizer, str) else optimizer).clone()
    if opt.wants_residuals and not prob.has_residuals:
        raise MetaoptError(
            f"optimizer {opt.name!r} needs a least-squares problem, but {prob.name!r} has no residual form; "
            "choose a problem option with a squared cost or another optimizer"
        )
    x0_native = None if x0 is None else _check_x0(x0, prob)
    cube = UnitCubeMap(prob.lower, prob.upper)
    if space == "unit":
        x0_opt = None if x0_native is None else cube.to_unit(x0_native)
        opt.setup(
            np.zeros(prob.dim), np.ones(prob.dim), rng, settings.budget, x0=x0_opt, single_basin=prob.single_basin
        )
        to_native: Callable[[FloatArray], FloatArray] = cube.to_native
    else:
        opt.setup(prob.lower, prob.upper, rng, settings.budget, x0=x0_native, single_basin=prob.single_basin)
        to_native = _identity
    try:
        return _run(prob, opt, to_native, settings)
    finally:
        opt.close()


def _check_x0(x0: ArrayLike, prob: Problem) -> FloatArray:
    """``x0`` as ``d`` finite floats, or a :class:`MetaoptError`."""
    name = prob.name or type(prob).__name__
    try:
        arr = None if np.iscomplexobj(x0) else np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None:
        raise MetaoptError(f"x0 must be {prob.dim} real numbers (a start point for {name!r}), got {x0!r}")
    if arr.shape != (prob.dim,):
        raise MetaoptError(f"x0 must have {prob.dim} entries (the dimension of {name!r}), got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise MetaoptError(f"x0 must be finite; entries {bad.tolist()} are {arr[bad].tolist()}")
    return arr


_INITIAL_HISTORY = 4096  # entries of the best-so-far history before it first grows (doubling, capped at the budget)


def _run(prob: Problem, opt: Optimizer, to_native: Callable[[FloatArray], FloatArray], s: RunSettings) -> Result:
    budget, target, stagnation_tol, callbacks = s.budget, s.target, s.stagnation_tol, s.callbacks
    inside = _box_test(opt.lower, opt.upper)
    # U and f are checked here already; an optimiser that overrides the public tell() still gets it
    tell = opt.tell if type(opt).tell is not Optimizer.tell else opt._tell_checked
    ask, perf_counter, residuals = opt.ask, time.perf_counter, opt.wants_residuals
    evaluate, evaluate_residuals = prob.evaluate, prob.evaluate_residuals
    # the optimiser's own stop rule, unless it keeps the base class's (never stops)
    optimizer_stop = opt.stop if type(opt).stop is not Optimizer.stop else None
    max_iterations, stagnation, time_limit = s.max_iterations, s.stagnation, s.time_limit
    rules = callbacks or target is not None or max_iterations is not None or stagnation is not None
    rules = rules or time_limit is not None
    R = None
    history = np.empty(min(budget, _INITIAL_HISTORY))
    n_evals = iteration = since_improvement = 0
    best_f, best_x = np.inf, None
    eval_time = 0.0
    t0 = perf_counter()
    reason = "budget"
    while True:
        if n_evals >= budget:
            reason = "budget"
            break
        U = ask()
        if not inside(U):
            raise _outside_box(opt, U)
        k = min(U.shape[0], budget - n_evals)
        X = to_native(U if k == U.shape[0] else U[:k])
        te = perf_counter()
        if residuals:
            f, R = evaluate_residuals(X)
        else:
            f = evaluate(X)
        eval_time += perf_counter() - te
        # argmin stops at the first NaN and finds -inf: when its pick is finite or +inf, no value is
        # NaN or -inf and f already reads as told (non-finite as +inf); else the values are mapped
        i_min = int(f.argmin())
        f_min = float(f[i_min])
        if f_min != f_min or f_min == -np.inf:
            f = np.where(np.isfinite(f), f, np.inf)
            i_min = int(f.argmin())
            f_min = float(f[i_min])
        improved = f_min < best_f - stagnation_tol
        if n_evals + k > history.size:  # grow geometrically: amortised O(1) per evaluation
            grown = np.empty(min(budget, max(2 * history.size, n_evals + k)))
            grown[:n_evals] = history[:n_evals]
            history = grown
        # best-so-far per evaluation: the running minimum of this batch, floored by the old best
        h = history[n_evals : n_evals + k]
        if f_min > best_f:  # no value reaches the old best: it is the floor throughout
            h.fill(best_f)
        else:
            np.minimum.accumulate(f, out=h)
            np.minimum(h, best_f, out=h)
        if f_min < best_f:
            best_f, best_x = f_min, X[i_min].copy()
        n_evals += k
        if k < U.shape[0]:
            reason = "budget"
            break
        tell(U, f, R)
        iteration += 1
        since_improvement = 0 if improved else since_improvement + 1
        if rules:  # the run's stop rules, in their order of precedence
            elapsed = perf_counter() - t0
            stop_by_callback = False
            if callbacks:
                state = RunState(iteration, n_evals, budget, best_f, best_x, elapsed)
                stop_by_callback = any([bool(cb(state)) for cb in callbacks])
            if target is not None and best_f <= target:
                reason = "target"
                break
            if max_iterations is not None and iteration >= max_iterations:
                reason = "max_iterations"
                break
            if stagnation is not None and since_improvement >= stagnation:
                reason = "stagnation"
                break
            if time_limit is not None and elapsed >= time_limit:
                reason = "time_limit"
                break
            if stop_by_callback:
                reason = "callback"
                break
        if optimizer_stop is not None and optimizer_stop() is not None:
            reason = "optimizer"
            break
    wall = perf_counter() - t0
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
        seed=s.seed,
        budget=budget,
        f_opt=prob.f_opt,
    )


def _box_test(lower: FloatArray, upper: FloatArray) -> Callable[[FloatArray], bool]:
    """A test of "every point of ``U`` ``(k, d)`` lies in the box (and none is NaN)", a few us per batch.

    Two whole-array reductions when the bounds are the same in every dimension (the unit cube),
    two comparisons otherwise; NaN fails either (it propagates through min/max and compares False).
    """
    if np.all(lower == lower[0]) and np.all(upper == upper[0]):
        lo, hi = float(lower[0]), float(upper[0])
        low, high = np.minimum.reduce, np.maximum.reduce

        def inside_cube(U: FloatArray) -> bool:
            return bool(low(U, axis=None) >= lo and high(U, axis=None) <= hi)

        return inside_cube
    all_ = np.logical_and.reduce

    def inside_box(U: FloatArray) -> bool:
        return bool(all_(U >= lower, axis=None) and all_(U <= upper, axis=None))

    return inside_box


def _outside_box(opt: Optimizer, U: FloatArray) -> MetaoptError:
    """The error for an ask outside the optimiser's box (a bug in that optimiser: refused, not clipped)."""
    bad = ~((U >= opt.lower) & (U <= opt.upper))
    i, j = (int(v[0]) for v in np.nonzero(bad))
    lo, hi = float(opt.lower[j]), float(opt.upper[j])
    return MetaoptError(
        f"optimizer {opt.name or type(opt).__name__!r} asked {int(bad.sum())} coordinate(s) outside its search box "
        f"or NaN (first: point {i}, coordinate {j} = {float(U[i, j])!r}, box [{lo!r}, {hi!r}]); "
        "ask() must return points inside the bounds given to setup(): this is a bug in that optimiser"
    )


def named_params(problem: Problem, x: FloatArray) -> dict[str, float]:
    names = problem.param_names or tuple(f"x{i}" for i in range(problem.dim))
    return {n: float(v) for n, v in zip(names, x, strict=True)}


def _identity(X: FloatArray) -> FloatArray:
    return X


__all__ = ["Callback", "RunSettings", "RunState", "make_rng", "minimize", "named_params"]
