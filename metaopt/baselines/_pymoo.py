"""pymoo's single-objective algorithms (Blank and Deb 2020, "pymoo: Multi-Objective
Optimization in Python", IEEE Access 8) through pymoo's own ask/tell interface::

    algorithm.setup(problem, termination=NoTermination(), seed=seed, verbose=False)
    pop = algorithm.ask()                       # a pymoo Population, X (k, d)
    problem.told_F = f[:, None]                 # the run loop's values of those points
    algorithm.evaluator.eval(problem, pop)      # sets F, CV, feasibility flags as pymoo expects
    algorithm.tell(infills=pop)

``problem`` is a pymoo ``Problem`` with ``xl, xu`` = the box whose "objective" returns
the values just told (the run loop evaluates; it replaces pymoo's ``StaticProblem``,
which deep-copies the problem at every tell). pymoo's own termination is never used:
the budget is the run loop's; an algorithm that stops by itself (CMA-ES converged
without restarts) reports ``stop() == "library finished"``. pymoo's CMA-ES asks a first
batch of 20 random points to choose its start (with ``x0``, that one point).

pymoo 0.6.2 draws from a seeded ``np.random.Generator`` (the seed here comes from the
run's generator), but its CMA-ES runs pycma, which seeds and samples the global
``np.random``; every pymoo call therefore runs inside
:class:`~metaopt.baselines._common.GlobalRandomSandbox`. Points are clipped into the
box (pymoo's PSO does not repair) and the clipped point is stored in the individual
that is told its value.

Registered: ``pymoo_ga`` (GA: tournament selection, SBX, polynomial mutation),
``pymoo_de`` (DE, ``variant`` e.g. ``"DE/rand/1/bin"``), ``pymoo_pso`` (PSO with
fuzzy adaptation of ``w, c1, c2``), ``pymoo_cmaes`` (CMA-ES with optional IPOP/BIPOP
restarts). Defaults are pymoo's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from metaopt.baselines._common import GlobalRandomSandbox, clip_to_box, library_seed
from metaopt.optimizer import Optimizer, check_popsize
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray


def _told_values_problem(dim: int, lower: FloatArray, upper: FloatArray) -> Any:
    """A pymoo ``Problem`` on the box whose "evaluation" returns the values just told.

    pymoo's documented way is ``StaticProblem(problem, F=...)`` per tell, but that
    deep-copies the problem and builds a class each time: 441 against 327 us per tell of a
    GA population of 50 (``python benchmarks/bench_micro_claims.py``, section 5).
    """
    from pymoo.core.problem import Problem as PymooProblem

    class ToldValues(PymooProblem):
        told_F: FloatArray | None = None

        def _evaluate(self, x: FloatArray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            if self.told_F is None or len(self.told_F) != len(x):
                raise RuntimeError("pymoo evaluated points that were not asked; metaopt evaluates them itself")
            out["F"] = self.told_F

    return ToldValues(n_var=dim, n_obj=1, xl=lower, xu=upper)


class _PymooBase(Optimizer):
    """Shared ask/tell driver; subclasses build the pymoo algorithm in ``_algorithm()``."""

    def _algorithm(self) -> Any:
        raise NotImplementedError

    def _setup(self) -> None:
        from pymoo.core.termination import NoTermination

        self._sandbox = GlobalRandomSandbox(self.rng)
        self._problem = _told_values_problem(self.dim, self.lower.copy(), self.upper.copy())
        with self._sandbox:
            self._alg = self._algorithm()
            self._alg.setup(self._problem, termination=NoTermination(), seed=library_seed(self.rng), verbose=False)
        self._pop: Any = None

    def _ask(self) -> FloatArray:
        with self._sandbox:
            pop = self._alg.ask()
        X = np.array([ind.X for ind in pop], dtype=float)  # Population.get("X") costs 1.7x more (bench_micro_claims)
        Xc = clip_to_box(X, self.lower, self.upper)
        if not np.array_equal(X, Xc):
            pop.set("X", Xc)
        self._pop = pop
        return Xc

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        pop, self._pop = self._pop, None
        self._problem.told_F = f[:, None]
        with self._sandbox:
            self._alg.evaluator.eval(self._problem, pop)  # sets F, CV, feasibility as pymoo expects
            self._alg.tell(infills=pop)
        self._problem.told_F = None

    def stop(self) -> str | None:
        return None if self._alg.has_next() else "library finished"


@register_optimizer("pymoo_ga")
class PymooGA(_PymooBase):
    """pymoo ``GA``: ``popsize`` parents, ``n_offsprings`` children per generation (None: = popsize)."""

    def __init__(self, popsize: int = 100, n_offsprings: int | None = None, eliminate_duplicates: bool = True) -> None:
        self.popsize = popsize
        self.n_offsprings = n_offsprings
        self.eliminate_duplicates = eliminate_duplicates

    def _algorithm(self) -> Any:
        from pymoo.algorithms.soo.nonconvex.ga import GA

        check_popsize(self, minimum=2)
        return GA(pop_size=self.popsize, n_offsprings=self.n_offsprings, eliminate_duplicates=self.eliminate_duplicates)


@register_optimizer("pymoo_de")
class PymooDE(_PymooBase):
    """pymoo ``DE``: ``variant`` ``"DE/<selection>/<n_diffs>/<crossover>"``, ``F`` weight, ``CR`` crossover rate."""

    def __init__(
        self,
        popsize: int = 100,
        variant: str = "DE/best/1/bin",
        F: float = 0.5,
        CR: float = 0.2,
        dither: str = "vector",
        jitter: bool = False,
    ) -> None:
        self.popsize = popsize
        self.variant = variant
        self.F = F
        self.CR = CR
        self.dither = dither
        self.jitter = jitter

    def _algorithm(self) -> Any:
        from pymoo.algorithms.soo.nonconvex.de import DE

        check_popsize(self, minimum=4)
        return DE(
            pop_size=self.popsize, variant=self.variant, F=self.F, CR=self.CR, dither=self.dither, jitter=self.jitter
        )


@register_optimizer("pymoo_pso")
class PymooPSO(_PymooBase):
    """pymoo ``PSO``: ``w, c1, c2`` (adapted over time when ``adaptive``), velocity cap a fraction of the box."""

    def __init__(
        self,
        popsize: int = 25,
        w: float = 0.9,
        c1: float = 2.0,
        c2: float = 2.0,
        adaptive: bool = True,
        max_velocity_rate: float = 0.2,
        pertube_best: bool = True,
    ) -> None:
        self.popsize = popsize
        self.w = w
        self.c1 = c1
        self.c2 = c2
        self.adaptive = adaptive
        self.max_velocity_rate = max_velocity_rate
        self.pertube_best = pertube_best

    def _algorithm(self) -> Any:
        from pymoo.algorithms.soo.nonconvex.pso import PSO

        check_popsize(self, minimum=2)
        return PSO(
            pop_size=self.popsize,
            w=self.w,
            c1=self.c1,
            c2=self.c2,
            adaptive=self.adaptive,
            max_velocity_rate=self.max_velocity_rate,
            pertube_best=self.pertube_best,
        )


@register_optimizer("pymoo_cmaes")
class PymooCMAES(_PymooBase):
    """pymoo ``CMAES`` (pycma): ``sigma`` in units of the box width (pymoo normalises to [0, 1]).

    ``popsize`` None: pycma's ``4 + 3 ln d``. ``restarts`` > 0 with increasing population
    (IPOP, ``incpopsize``), or BIPOP with ``bipop``. The mean starts at ``x0`` when the run
    has one, else at a uniform random point.
    """

    def __init__(
        self,
        popsize: int | None = None,
        sigma: float = 0.1,
        restarts: int = 0,
        incpopsize: int = 2,
        bipop: bool = False,
        tolfun: float = 1e-11,
        tolx: float = 1e-11,
    ) -> None:
        self.popsize = popsize
        self.sigma = sigma
        self.restarts = restarts
        self.incpopsize = incpopsize
        self.bipop = bipop
        self.tolfun = tolfun
        self.tolx = tolx

    def _algorithm(self) -> Any:
        from pymoo.algorithms.soo.nonconvex.cmaes import CMAES

        if self.popsize is not None:
            check_popsize(self, minimum=2)
        return CMAES(
            x0=None if self.x0 is None else self.x0.copy(),
            sigma=self.sigma,
            pop_size=self.popsize,
            restarts=self.restarts,
            incpopsize=self.incpopsize,
            bipop=self.bipop,
            tolfun=self.tolfun,
            tolx=self.tolx,
        )
