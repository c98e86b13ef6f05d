"""CMA-ES by pycma (``cma`` on the package index; Hansen, Akimoto and Baudis, "CMA-ES/pycma",
https://github.com/CMA-ES/pycma), Hansen's reference implementation, one population per ask/tell.

The strategy is built as pycma's own documentation builds it::

    es = cma.CMAEvolutionStrategy(x0, sigma0, {"bounds": [lower, upper], "CMA_stds": upper - lower,
                                                "seed": seed, "popsize": popsize, "verbose": -9})

with ``x0`` the box centre (or the run's start point) and ``sigma0`` a fraction of the box width
per coordinate (``CMA_stds``), so the same value means the same on any box. ``ask`` is
``es.ask()``, ``tell`` is ``es.tell(asked, f)``: whole populations, no per-candidate Python work.

Rules enforced here rather than trusted to pycma: pycma draws from the global ``np.random``
(reseeded from its ``seed`` option), so building the strategy and every ask/tell run inside
:class:`~metaopt.baselines._common.GlobalRandomSandbox` with a seed from the run's generator,
and the caller's global state is untouched; asked points are clipped into the box (pycma's
bound transformation keeps them inside up to round-off); ``+inf`` is told as pycma's own
stand-in for an infeasible value is not defined, so a large finite value (1e300) is told
instead; a last population the budget cut short is not told (pycma needs whole populations),
which ends nothing: the run is over.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from metaopt.baselines._common import GlobalRandomSandbox, clip_to_box, library_seed
from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

_WORST = 1e300  # what a non-finite value is told as


@register_optimizer("cma")
class PycmaCMA(Optimizer):
    """CMA-ES by pycma (Hansen's reference implementation), a whole population per ask/tell.

    ``sigma0``: the initial step size as a fraction of the box width per coordinate.
    ``popsize``: offspring per generation; None is pycma's default ``4 + floor(3 ln d)``.
    """

    def __init__(self, sigma0: float = 0.3, popsize: int | None = None) -> None:
        self.sigma0 = sigma0
        self.popsize = popsize

    def _setup(self) -> None:
        if not (isinstance(self.sigma0, int | float) and 0 < self.sigma0 < float("inf")):
            raise MetaoptError(f"optimizer 'cma' parameter sigma0 must be a positive number, got {self.sigma0!r}")
        if self.popsize is not None and (not isinstance(self.popsize, int) or self.popsize < 2):
            raise MetaoptError(
                f"optimizer 'cma' parameter popsize must be an integer >= 2 or null, got {self.popsize!r}"
            )
        import cma

        width = self.upper - self.lower
        x0 = (self.lower + self.upper) / 2 if self.x0 is None else np.asarray(self.x0, dtype=float)
        opts: dict[str, Any] = {
            "bounds": [self.lower.tolist(), self.upper.tolist()],
            "CMA_stds": width.tolist(),
            "seed": library_seed(self.rng),
            "verbose": -9,
        }
        if self.popsize is not None:
            opts["popsize"] = int(self.popsize)
        self._sandbox = GlobalRandomSandbox(self.rng)
        with self._sandbox:
            self._es = cma.CMAEvolutionStrategy(x0.tolist(), float(self.sigma0), opts)
        self._asked: list[Any] = []

    def _ask(self) -> FloatArray:
        with self._sandbox:
            self._asked = self._es.ask()
        return clip_to_box(np.asarray(self._asked, dtype=float), self.lower, self.upper)

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        if len(f) < len(self._asked):  # the budget's last, trimmed population: pycma takes whole ones only
            return
        values = np.where(np.isfinite(f), f, _WORST).tolist()
        with self._sandbox:
            self._es.tell(self._asked, values)
