"""nevergrad optimisers (Rapin and Teytaud 2018, "Nevergrad - A gradient-free optimization
platform", https://github.com/facebookresearch/nevergrad), one population per ask/tell.

``ng`` takes any name of ``nevergrad.optimizers.registry`` as ``method``; ``ng_cma``,
``ng_de`` (TwoPointsDE), ``ng_pso``, ``ng_oneplusone`` and ``ng_ngopt`` are the same
adapter with another default. The optimiser is built as nevergrad recommends::

    param = ng.p.Array(shape=(d,), lower=lower, upper=upper)   # init = box centre, sigma = width / 6
    param.random_state = np.random.RandomState(seed from the run's generator)
    opt = ng.optimizers.registry[method](param, budget=budget, num_workers=popsize)

and each ``ask`` returns ``popsize`` candidates asked one by one (nevergrad has no batch
ask: that per-candidate Python work is nevergrad's own cost, most of the overhead).
With a start point ``x0`` the Array is built with ``init=x0`` instead (nevergrad's own
notion of a start point: CMA's mean, OnePlusOne's parent).

Rules enforced here rather than trusted to nevergrad: values are clipped into the box
(the bound layer can land a few ulps outside) and the clipped point is what the run
evaluates, told to the candidate it came from; ``+inf`` (non-finite values) is told as
(just below) 5e20, which is what nevergrad itself substitutes, without its LossTooLargeWarning;
importing nevergrad and every ask/tell run inside
:class:`~metaopt.baselines._common.GlobalRandomSandbox`, because nevergrad's import and
several of its optimisers draw from the global ``np.random``.

To keep one sandbox entry per generation, ``tell`` also asks the next population (unless
the budget is spent, so nevergrad is not asked for a population nobody will evaluate).
"""

from __future__ import annotations

import difflib
import warnings
from typing import Any

import numpy as np

from metaopt.baselines._common import GlobalRandomSandbox, clip_to_box, legacy_random_state
from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer, check_popsize
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

# nevergrad replaces a loss >= 5e20 by 5e20 and warns (base.Optimizer.tell); just below it, it does not warn
_NG_MAX_LOSS = float(np.nextafter(5.0e20, 0.0))


def import_nevergrad() -> Any:
    """``import nevergrad`` without letting its import-time draws touch the global ``np.random``.

    Those draws (random scales of some registered variants) get a fixed private stream,
    not the run's generator, so a run does not depend on whether it imported nevergrad.
    """
    import sys

    if "nevergrad" not in sys.modules:
        with GlobalRandomSandbox(np.random.default_rng(0)), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import nevergrad  # noqa: F401
    import nevergrad as ng

    return ng


def unknown_method_message(method: str, names: list[str]) -> str:
    close = difflib.get_close_matches(method, names, n=5, cutoff=0.6)
    hint = f" Close matches: {', '.join(close)}." if close else ""
    return (
        f"nevergrad has no optimizer {method!r}.{hint} Set the 'method' parameter of optimizer 'ng' "
        f"to a name of nevergrad.optimizers.registry ({len(names)} names, e.g. CMA, TwoPointsDE, PSO, "
        "OnePlusOne, NGOpt)."
    )


@register_optimizer("ng")
class Nevergrad(Optimizer):
    """Any nevergrad optimiser, ``popsize`` candidates per ask (``num_workers = popsize``).

    ``method``: a nevergrad registry name. ``popsize``: candidates per generation, also
    nevergrad's ``num_workers``; population methods use ``max(own size, num_workers)``.
    """

    def __init__(self, method: str = "NGOpt", popsize: int = 10) -> None:
        self.method = method
        self.popsize = popsize

    def _setup(self) -> None:
        check_popsize(self)
        self._sandbox = GlobalRandomSandbox(self.rng)
        ng = import_nevergrad()
        registry = ng.optimizers.registry
        if self.method not in registry:
            raise MetaoptError(unknown_method_message(str(self.method), sorted(registry)))
        with self._sandbox:  # building the bound layer reads param.random_state, seeding it globally
            if self.x0 is None:
                param = ng.p.Array(shape=(self.dim,), lower=self.lower, upper=self.upper)
            else:
                param = ng.p.Array(init=self.x0, lower=self.lower, upper=self.upper)
            param.random_state = legacy_random_state(self.rng)
            self._opt = registry[self.method](parametrization=param, budget=self.budget, num_workers=self.popsize)
            self._n_told = 0
            self._ask_population()

    def _ask_population(self) -> None:
        """Ask ``popsize`` candidates (inside the sandbox) and keep their clipped values."""
        ask = self._opt.ask
        self._candidates = [ask() for _ in range(self.popsize)]
        X = np.array([c.value for c in self._candidates], dtype=float).reshape(self.popsize, self.dim)
        self._X: FloatArray | None = clip_to_box(X, self.lower, self.upper)

    def _ask(self) -> FloatArray:
        if self._X is None:  # not asked ahead by the last tell
            with self._sandbox:
                self._ask_population()
        assert self._X is not None
        return self._X.copy()

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        losses = np.minimum(f, _NG_MAX_LOSS).tolist()
        tell = self._opt.tell
        self._n_told += len(losses)
        with self._sandbox:
            for cand, loss in zip(self._candidates, losses, strict=True):
                tell(cand, loss)
            self._X = None
            if self.budget is None or self._n_told < self.budget:  # never ask nevergrad past the budget
                self._ask_population()


@register_optimizer("ng_cma")
class NevergradCMA(Nevergrad):
    """nevergrad ``CMA`` (pycma inside; popsize ``max(4 + 3 ln d, num_workers)``)."""

    def __init__(self, method: str = "CMA", popsize: int = 10) -> None:
        super().__init__(method=method, popsize=popsize)


@register_optimizer("ng_de")
class NevergradDE(Nevergrad):
    """nevergrad ``TwoPointsDE`` (differential evolution with two-points crossover)."""

    def __init__(self, method: str = "TwoPointsDE", popsize: int = 30) -> None:
        super().__init__(method=method, popsize=popsize)


@register_optimizer("ng_pso")
class NevergradPSO(Nevergrad):
    """nevergrad ``PSO`` (its default swarm of 40)."""

    def __init__(self, method: str = "PSO", popsize: int = 40) -> None:
        super().__init__(method=method, popsize=popsize)


@register_optimizer("ng_oneplusone")
class NevergradOnePlusOne(Nevergrad):
    """nevergrad ``OnePlusOne`` (1+1 evolution strategy with the one-fifth rule); sequential by default."""

    def __init__(self, method: str = "OnePlusOne", popsize: int = 1) -> None:
        super().__init__(method=method, popsize=popsize)


@register_optimizer("ng_ngopt")
class NevergradNGOpt(Nevergrad):
    """nevergrad ``NGOpt`` (its algorithm selector; the choice depends on budget, dimension, num_workers)."""

    def __init__(self, method: str = "NGOpt", popsize: int = 10) -> None:
        super().__init__(method=method, popsize=popsize)
