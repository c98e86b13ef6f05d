"""scipy.optimize solvers (Virtanen et al. 2020, "SciPy 1.0", Nature Methods 17) as ask/tell.

scipy owns its loop, so these run in a greenlet (a coroutine, not a thread) through
:class:`~metaopt.library_loop.LibraryLoopOptimizer`: each objective call of scipy
suspends scipy and becomes one ``ask`` of the run loop. The run's generator is scipy's only randomness
(``rng=`` for the stochastic solvers, random restart points for the local ones), and the
first start of a local solver is the run's ``x0`` when given.

* ``nelder_mead``: ``minimize(method="Nelder-Mead", bounds=box)`` (Nelder and Mead 1965;
  ``adaptive``: Gao and Han 2012); one point per ask. When it converges it restarts from a
  uniform random point, until the run loop's budget ends it.
* ``lbfgsb``: ``minimize(method="L-BFGS-B", jac=True)`` (Byrd, Lu, Nocedal and Zhu 1995)
  with a forward-difference gradient computed here: the ``d + 1`` stencil points
  ``x, x + h_i e_i`` are asked as one batch (``h_i = fd_step * max(1, |x_i|)``, scipy's
  2-point rule, taken backwards where a forward step would leave the box). A stencil
  component that is non-finite contributes a zero gradient component (the value at ``x``
  itself stays what it is, ``+inf`` included). Random restarts as for Nelder-Mead.
* ``scipy_de``: ``differential_evolution(vectorized=True, updating="deferred")`` (Storn and
  Price 1997): one generation of ``popsize * d`` points per ask. ``popsize`` is scipy's
  multiplier, not a number of points. ``polish`` off by default (it would spend the budget
  on a sequential L-BFGS-B). Restarts with fresh draws when it converges.
* ``dual_annealing``: ``dual_annealing`` (Xiang et al. 1997; Tsallis and Stariolo 1996),
  its local search included; one point per ask; restarted when it returns.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.library_loop import LibraryLoopOptimizer
from metaopt.optimizer import check_popsize, forward_difference_stencil
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

if TYPE_CHECKING:
    import scipy.optimize as so

Evaluate = Callable[[FloatArray], FloatArray]


def forward_difference_gradient(F: FloatArray, h: FloatArray) -> FloatArray:
    """Gradient ``(d,)`` from the stencil values ``F`` ``(d + 1,)``; non-finite components are 0."""
    with np.errstate(invalid="ignore"):  # inf - inf
        g = (F[1:] - F[0]) / h
    return np.where(np.isfinite(g), g, 0.0)


class _ScipyBase(LibraryLoopOptimizer):
    """Random restarts: the first start is ``x0`` (if any), later ones uniform in the box."""

    restarts: bool

    def _start_points(self) -> Iterator[FloatArray]:
        yield self.rng.uniform(self.lower, self.upper) if self.x0 is None else self.x0
        while self.restarts:
            yield self.rng.uniform(self.lower, self.upper)

    def _bounds(self) -> so.Bounds:
        import scipy.optimize as so  # imported on use: scipy.optimize costs 0.3 s at start-up

        return so.Bounds(self.lower, self.upper)


def _scalar(evaluate: Evaluate) -> Callable[[FloatArray], float]:
    def fun(x: FloatArray) -> float:
        return float(evaluate(x[None, :])[0])

    return fun


@register_optimizer("nelder_mead")
class NelderMead(_ScipyBase):
    """scipy Nelder-Mead in the box; ``xatol``/``fatol`` its convergence tolerances (scipy's defaults)."""

    local_solver = True

    def __init__(self, xatol: float = 1e-4, fatol: float = 1e-4, adaptive: bool = False, restarts: bool = True) -> None:
        self.xatol = xatol
        self.fatol = fatol
        self.adaptive = adaptive
        self.restarts = restarts

    def _run_library(self, evaluate: Evaluate) -> None:
        import scipy.optimize as so  # imported on use: scipy.optimize costs 0.3 s at start-up

        fun = _scalar(evaluate)
        options = {"xatol": self.xatol, "fatol": self.fatol, "adaptive": self.adaptive, "maxiter": np.inf}
        options["maxfev"] = np.inf
        for x0 in self._start_points():
            so.minimize(fun, x0, method="Nelder-Mead", bounds=self._bounds(), options=options)


@register_optimizer("lbfgsb")
class LBFGSB(_ScipyBase):
    """scipy L-BFGS-B with a batched forward-difference gradient (``d + 1`` points per ask).

    ``maxcor``, ``ftol``, ``gtol``, ``maxls`` are scipy's options with scipy's defaults;
    ``fd_step`` the relative finite-difference step.
    """

    local_solver = True

    def __init__(
        self,
        maxcor: int = 10,
        ftol: float = 2.220446049250313e-09,
        gtol: float = 1e-05,
        maxls: int = 20,
        fd_step: float = 1.4901161193847656e-08,
        restarts: bool = True,
    ) -> None:
        self.maxcor = maxcor
        self.ftol = ftol
        self.gtol = gtol
        self.maxls = maxls
        self.fd_step = fd_step
        self.restarts = restarts

    def _run_library(self, evaluate: Evaluate) -> None:
        import scipy.optimize as so  # imported on use: scipy.optimize costs 0.3 s at start-up

        if not self.fd_step > 0:
            raise MetaoptError(f"optimizer {self.name!r}: fd_step must be > 0, got {self.fd_step}")
        lower, upper, step = self.lower, self.upper, self.fd_step

        def fun_and_grad(x: FloatArray) -> tuple[float, FloatArray]:
            X, h = forward_difference_stencil(np.clip(x, lower, upper), lower, upper, step)
            F = np.asarray(evaluate(X), dtype=float)
            return float(F[0]), forward_difference_gradient(F, h)

        options = {"maxcor": self.maxcor, "ftol": self.ftol, "gtol": self.gtol, "maxls": self.maxls}
        options.update(maxfun=np.iinfo(np.int32).max, maxiter=np.iinfo(np.int32).max)
        for x0 in self._start_points():
            so.minimize(fun_and_grad, x0, method="L-BFGS-B", jac=True, bounds=self._bounds(), options=options)


@register_optimizer("scipy_de")
class ScipyDE(_ScipyBase):
    """scipy ``differential_evolution``, one generation per ask; parameters are scipy's, same defaults.

    ``popsize`` is scipy's multiplier (``popsize * d`` points); ``mutation`` a float or a
    ``[min, max]`` dither range; ``maxiter`` generations per start; ``polish`` off by default.
    """

    def __init__(
        self,
        strategy: str = "best1bin",
        popsize: int = 15,
        mutation: float | tuple[float, float] = (0.5, 1.0),
        recombination: float = 0.7,
        tol: float = 0.01,
        atol: float = 0.0,
        maxiter: int = 1000,
        init: str = "latinhypercube",
        polish: bool = False,
        restarts: bool = True,
    ) -> None:
        self.strategy = strategy
        self.popsize = popsize
        self.mutation = mutation
        self.recombination = recombination
        self.tol = tol
        self.atol = atol
        self.maxiter = maxiter
        self.init = init
        self.polish = polish
        self.restarts = restarts

    def _setup(self) -> None:
        check_popsize(self)  # scipy's multiplier; scipy itself takes 0 or 2.5 without a word
        super()._setup()

    def _run_library(self, evaluate: Evaluate) -> None:
        import scipy.optimize as so  # imported on use: scipy.optimize costs 0.3 s at start-up

        def fun(xT: FloatArray) -> FloatArray:  # scipy passes (d, S); a single point as (d,)
            return np.asarray(evaluate(np.atleast_2d(xT.T)), dtype=float)

        mutation = float(self.mutation) if isinstance(self.mutation, int | float) else tuple(self.mutation)
        for x0 in self._de_starts():
            so.differential_evolution(
                fun,
                self._bounds(),
                strategy=self.strategy,
                maxiter=self.maxiter,
                popsize=self.popsize,
                tol=self.tol,
                atol=self.atol,
                mutation=mutation,
                recombination=self.recombination,
                rng=self.rng,
                polish=self.polish,
                init=self.init,
                updating="deferred",
                vectorized=True,
                x0=x0,
            )

    def _de_starts(self) -> Iterator[FloatArray | None]:  # DE draws its own population; x0 joins the first
        yield self.x0
        while self.restarts:
            yield None


@register_optimizer("dual_annealing")
class DualAnnealing(_ScipyBase):
    """scipy ``dual_annealing`` with its local search; parameters are scipy's, same defaults."""

    def __init__(
        self,
        maxiter: int = 1000,
        initial_temp: float = 5230.0,
        restart_temp_ratio: float = 2e-05,
        visit: float = 2.62,
        accept: float = -5.0,
        no_local_search: bool = False,
        restarts: bool = True,
    ) -> None:
        self.maxiter = maxiter
        self.initial_temp = initial_temp
        self.restart_temp_ratio = restart_temp_ratio
        self.visit = visit
        self.accept = accept
        self.no_local_search = no_local_search
        self.restarts = restarts

    def _run_library(self, evaluate: Evaluate) -> None:
        fun = _scalar(evaluate)
        first = True
        while first or self.restarts:
            with np.errstate(invalid="ignore", over="ignore"):  # +inf values in its local search's differences
                self._anneal(fun, first)
            first = False

    def _anneal(self, fun: Callable[[FloatArray], float], first: bool) -> None:
        import scipy.optimize as so  # imported on use: scipy.optimize costs 0.3 s at start-up

        so.dual_annealing(
            fun,
            self._bounds(),
            maxiter=self.maxiter,
            initial_temp=self.initial_temp,
            restart_temp_ratio=self.restart_temp_ratio,
            visit=self.visit,
            accept=self.accept,
            no_local_search=self.no_local_search,
            rng=self.rng,
            x0=self.x0 if first else None,
        )
