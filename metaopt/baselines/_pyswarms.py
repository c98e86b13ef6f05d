"""pyswarms' global-best and local-best PSO, driven one generation per ask/tell.

Kennedy and Eberhart (1995), "Particle swarm optimization", ICNN; inertia weight of
Shi and Eberhart (1998). pyswarms (Miranda 2018, JOSS 3(21) 433) computes, per swarm::

    v <- w v + c1 r1 (pbest - x) + c2 r2 (nbest - x)     (compute_velocity, then clamp)
    x <- x + v                                          (compute_position, then bound handler)

with ``nbest`` the best personal best of the whole swarm (``Star``, GlobalBestPSO) or of
the ``k`` nearest particles in the ``p``-norm (``Ring(static=False)``, LocalBestPSO).
The adapter calls exactly those backend functions, in the order of
``GlobalBestPSO.optimize``: ``tell`` = ``compute_pbest``, ``compute_gbest``,
``compute_velocity``, ``compute_position``; ``ask`` returns the new positions.

Differences from ``GlobalBestPSO.optimize`` (all forced by the project's rules):

* pyswarms draws from the global ``np.random``; here it draws from a private stream
  seeded from the run's generator (:class:`~metaopt.baselines._common.GlobalRandomSandbox`),
  and the caller's global state is unchanged after every call;
* ``velocity_clamp`` is a fraction of the box width per dimension (pyswarms takes
  absolute ``(vmin, vmax)``), so the same value means the same on any box;
* until a particle sees a finite value its personal best stays its start, valued ``+inf``;
  if no particle has, the social attractor is particle 0's start (pyswarms would crash
  on its empty ``best_pos``);
* positions are clipped into the box after the bound handler (round-off of ``periodic``).

Not offered: the ``shrink`` bound handler and the Pyramid/Random topologies (broken in
pyswarms 1.3.0, see docs/BENCHMARKING.md section 5), options-handler schedules.
"""

from __future__ import annotations

import logging.config
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar, Literal

import numpy as np

from metaopt.baselines._common import GlobalRandomSandbox, clip_to_box
from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer, check_popsize
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

BoundHandler = Literal["periodic", "nearest", "reflective", "intermediate", "random"]
VelocityHandler = Literal["unmodified", "adjust", "invert", "zero"]
_BOUND_HANDLERS = ("periodic", "nearest", "reflective", "intermediate", "random")
_VELOCITY_HANDLERS = ("unmodified", "adjust", "invert", "zero")


@contextmanager
def pyswarms_logging_untouched() -> Iterator[None]:
    """Suspend ``logging.config.dictConfig`` while pyswarms is imported or its objects are built.

    Every pyswarms ``Reporter`` (created at import and by each topology and handler)
    calls ``dictConfig``, which closes all existing handlers, puts an INFO stream handler
    on the root logger and creates ``./report.log``. That would break the logging of the
    application around us (Hydra's job log). The reporters then log through the
    application's configuration instead.
    """
    original = logging.config.dictConfig
    logging.config.dictConfig = _no_dict_config
    try:
        yield
    finally:
        logging.config.dictConfig = original


def _no_dict_config(config: Any) -> None:
    return None


class _PySwarmsBase(Optimizer):
    """Shared ask/tell driver; subclasses choose the topology."""

    _topology: ClassVar[str] = "star"

    popsize: int
    c1: float
    c2: float
    w: float
    velocity_clamp: float | None
    bound_handler: str
    velocity_handler: str

    def _topology_kwargs(self) -> dict[str, Any]:
        return {}

    def _setup(self) -> None:
        with pyswarms_logging_untouched():
            from pyswarms.backend.generators import create_swarm
            from pyswarms.backend.handlers import BoundaryHandler
            from pyswarms.backend.handlers import VelocityHandler as PsVelocityHandler
            from pyswarms.backend.operators import compute_pbest
            from pyswarms.backend.topology import Ring, Star

        check_popsize(self, minimum=2)
        if self.bound_handler not in _BOUND_HANDLERS:
            raise MetaoptError(
                f"optimizer {self.name!r}: bound_handler must be one of {', '.join(_BOUND_HANDLERS)} "
                f"(pyswarms' 'shrink' is broken), got {self.bound_handler!r}"
            )
        if self.velocity_handler not in _VELOCITY_HANDLERS:
            raise MetaoptError(
                f"optimizer {self.name!r}: velocity_handler must be one of {', '.join(_VELOCITY_HANDLERS)}, "
                f"got {self.velocity_handler!r}"
            )
        if self.velocity_clamp is not None and not self.velocity_clamp > 0:
            raise MetaoptError(
                f"optimizer {self.name!r}: velocity_clamp must be > 0 or null, got {self.velocity_clamp}"
            )
        self._bounds = (self.lower.copy(), self.upper.copy())
        width = self.upper - self.lower
        vmax = None if self.velocity_clamp is None else self.velocity_clamp * width
        self._clamp = None if vmax is None else (-vmax, vmax)
        self._sandbox = GlobalRandomSandbox(self.rng, gaussian=False)  # pyswarms draws uniforms only
        options: dict[str, Any] = {"c1": self.c1, "c2": self.c2, "w": self.w, **self._topology_kwargs()}
        with self._sandbox:
            swarm = create_swarm(self.popsize, self.dim, options=options, bounds=self._bounds, clamp=self._clamp)
        swarm.position = clip_to_box(swarm.position, self.lower, self.upper)
        swarm.pbest_pos = swarm.position.copy()
        swarm.pbest_cost = np.full(self.popsize, np.inf)
        swarm.best_pos = swarm.position[0].copy()
        swarm.best_cost = np.inf
        self._swarm = swarm
        with pyswarms_logging_untouched():  # each of these constructs a pyswarms Reporter
            self._top = Star() if self._topology == "star" else Ring(static=False)
            self._bh = BoundaryHandler(strategy=self.bound_handler)
            self._vh = PsVelocityHandler(strategy=self.velocity_handler)
        self._compute_pbest = compute_pbest  # looked up once, not on every tell
        self._bh.memory = swarm.position
        self._vh.memory = swarm.position

    def _ask(self) -> FloatArray:
        return self._swarm.position.copy()

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        s = self._swarm
        s.current_cost = f
        s.pbest_pos, s.pbest_cost = self._compute_pbest(s)
        with self._sandbox:
            best_pos, best_cost = self._top.compute_gbest(s, **self._topology_kwargs())
            if np.size(best_pos):  # Star keeps its old (possibly unset) best when nothing improved
                s.best_pos, s.best_cost = best_pos, best_cost
            s.velocity = self._top.compute_velocity(s, self._clamp, self._vh, self._bounds)
            s.position = self._top.compute_position(s, self._bounds, self._bh)
        s.position = clip_to_box(s.position, self.lower, self.upper)


@register_optimizer("pyswarms_gbest")
class PySwarmsGlobalBest(_PySwarmsBase):
    """pyswarms ``GlobalBestPSO`` (star topology).

    pyswarms has no defaults for ``c1, c2, w``; these are Clerc and Kennedy's (2002, IEEE
    TEC 6(1), constriction chi = 0.7298 with phi = 4.1, written as an inertia weight), the
    standard PSO values (pyswarms' README example, 0.5/0.3/0.9, barely beats random search
    on a shifted 4-D sphere in 1000 evaluations: median best 0.97 against 1.16, these
    values 0.20; ``python benchmarks/bench_micro_claims.py``, section 7).
    ``velocity_clamp`` a fraction of the box width (None: no clamp, pyswarms' default);
    ``bound_handler`` and ``velocity_handler`` are pyswarms' strategy names (defaults:
    pyswarms' own).
    """

    _topology = "star"

    def __init__(
        self,
        popsize: int = 50,
        c1: float = 1.49618,
        c2: float = 1.49618,
        w: float = 0.7298,
        velocity_clamp: float | None = None,
        bound_handler: BoundHandler = "periodic",
        velocity_handler: VelocityHandler = "unmodified",
    ) -> None:
        self.popsize = popsize
        self.c1 = c1
        self.c2 = c2
        self.w = w
        self.velocity_clamp = velocity_clamp
        self.bound_handler = bound_handler
        self.velocity_handler = velocity_handler


@register_optimizer("pyswarms_lbest")
class PySwarmsLocalBest(_PySwarmsBase):
    """pyswarms ``LocalBestPSO`` (dynamic ring: the ``k`` nearest particles in the ``p``-norm).

    ``k`` neighbours including the particle itself (``1 <= k <= popsize``); ``p`` 1 or 2.
    """

    _topology = "ring"

    def __init__(
        self,
        popsize: int = 50,
        c1: float = 1.49618,
        c2: float = 1.49618,
        w: float = 0.7298,
        k: int = 3,
        p: int = 2,
        velocity_clamp: float | None = None,
        bound_handler: BoundHandler = "periodic",
        velocity_handler: VelocityHandler = "unmodified",
    ) -> None:
        self.popsize = popsize
        self.c1 = c1
        self.c2 = c2
        self.w = w
        self.k = k
        self.p = p
        self.velocity_clamp = velocity_clamp
        self.bound_handler = bound_handler
        self.velocity_handler = velocity_handler

    def _topology_kwargs(self) -> dict[str, Any]:
        return {"k": self.k, "p": self.p}

    def _setup(self) -> None:
        check_popsize(self, minimum=2)
        if not 1 <= self.k <= self.popsize:
            raise MetaoptError(f"optimizer {self.name!r}: k must be between 1 and popsize={self.popsize}, got {self.k}")
        if self.p not in (1, 2):
            raise MetaoptError(f"optimizer {self.name!r}: p must be 1 (L1) or 2 (L2), got {self.p}")
        super()._setup()
