"""Global-best particle swarm optimisation, as in the seed paper.

Sinha and Maurya, "Calibration of inertial sensor by using Particle Swarm Optimization
and Human Opinion Dynamics algorithm", Eq. 16-20; after Kennedy and Eberhart (1995),
with the linearly decreasing inertia weight of Shi and Eberhart (1998)::

    v_i(t+1) = w v_i(t) + c1 r1 (lbest_i - x_i) + c2 r2 (gbest - x_i)    (Eq. 16-17)
    x_i(t+1) = x_i(t) + v_i(t+1) dt,   dt = 1                             (Eq. 18)
    w        = w_max - (w_max - w_min) iteration / max_iterations        (Eq. 19)
    lbest_i  <- x_i  when f(x_i) <= f(lbest_i);  gbest = argmin lbest    (Eq. 20)

``r1, r2 ~ U[0, 1)`` are drawn per particle and per dimension. The paper's values are
the defaults: ``w_max = 0.9``, ``w_min = 0.4``, ``c1 = c2 = 2``.

Choices the paper does not make (each a hyperparameter or stated here):

* **Velocity clamp** ``vmax`` (fraction of the box width per dimension; default 0.2).
  The paper gives none (``vmax=None`` reproduces it). Shi and Eberhart (1998) defined
  the inertia-weight PSO with a Vmax; without one, ``w = 0.9`` with ``c1 + c2 = 4`` lies
  outside the second-order stable region ``c1 + c2 < 24 (1 - w^2) / (7 - 5 w)`` (Poli
  2009, IEEE TEC 13(4)), so the early swarm spreads out instead of searching. Measured
  on 100 randomly shifted 10-D Rastrigin instances (optimum uniform in the central 80 %
  of the box), 6000 evaluations, median best: this class 11.4 with ``vmax=0.2`` and
  clip, 10.7 with reflect, 14.6 with ``vmax=0.1``, 18.5 with ``vmax=None`` and clip,
  24.3 with ``vmax=None`` and reflect; pyswarms' own ``GlobalBestPSO`` with the paper's
  settings 57.1 without a clamp, 11.7 with a 0.2-width clamp. Reproduce with
  ``python benchmarks/bench_pso_hod_settings.py`` (about 2 minutes; table 2 of
  ``benchmarks/results/pso_hod_settings.md``). The clamp is
  applied componentwise after Eq. 17, before Eq. 18.
* **Bound rule** ``bound`` (the paper gives none; default ``"clip"``, within the
  spread of ``"reflect"`` with the clamp in the measurements above). ``"clip"``: a coordinate
  that leaves the box is set to the bound and that velocity component to zero, the
  "absorbing wall" of Robinson and Rahmat-Samii (2004, IEEE Trans. Antennas Propag.
  52(2)). ``"reflect"``: the coordinate is mirrored back into the box (folded as
  often as needed) and that velocity component changes sign once per reflection, the
  "reflecting wall" of the same paper. Helwig, Branke and Mostaghim (2013, IEEE TEC
  17(2)) compare such rules.
* **Initial state**: positions uniform in the box (particle 0 at ``x0`` when a start
  point is given); velocities zero, as recommended by
  Engelbrecht (2012, "Particle swarm optimization: velocity initialization", CEC) so
  that the first move is driven by the attractors and does not throw particles out.
* **Inertia schedule**: ``max_iterations`` is the number of generations the budget
  allows (:func:`metaopt.optimizer.iterations_for_budget`, 1000 without a budget);
  ``w`` equals ``w_max`` at the first velocity update and reaches ``w_min`` at the last
  one the budget allows, and stays at ``w_min`` afterwards.
* A non-finite value (told as ``+inf``) never replaces a personal best. Until a particle
  has seen a finite value its personal best is its starting point, valued ``+inf``.

The same account, beside HOD's and the baselines', is docs/ALGORITHMS.md section 2; the
settings study is its section 4.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.optimizer import Optimizer, check_popsize, iterations_for_budget
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

BoundRule = Literal["clip", "reflect"]


# -- pure kernels -------------------------------------------------------------------------
def inertia_weight(iteration: int, max_iterations: int, w_max: float, w_min: float) -> float:
    """Eq. 19: ``w_max - (w_max - w_min) * iteration / max_iterations``, held at ``w_min`` after the end.

    ``iteration`` counts from 0; ``max_iterations >= 1``.
    """
    frac = min(max(iteration, 0), max_iterations) / max_iterations
    return w_max - (w_max - w_min) * frac


def velocity_update(
    v: FloatArray,
    x: FloatArray,
    lbest: FloatArray,
    gbest: FloatArray,
    w: float,
    c1: float,
    c2: float,
    r1: FloatArray,
    r2: FloatArray,
) -> FloatArray:
    """Eq. 16-17 for the whole swarm.

    ``v, x, lbest, r1, r2`` are ``(n, d)``; ``gbest`` is ``(d,)``; returns the new ``(n, d)``
    velocity (coordinates per unit step, ``dt = 1``).
    """
    return swarm_velocity(v, x, lbest, gbest, w, c1, c2, np.stack((r1, r2)))


def swarm_velocity(
    v: FloatArray, x: FloatArray, lbest: FloatArray, gbest: FloatArray, w: float, c1: float, c2: float, r: FloatArray
) -> FloatArray:
    """:func:`velocity_update` with ``r1, r2`` stacked as ``r`` ``(2, n, d)`` (one draw of the generator).

    The values of ``w v + c1 r1 (lbest - x) + c2 r2 (gbest - x)``, operation by operation in that
    order, with the two attraction terms computed as one array: fewer numpy calls per generation.
    """
    pull = r * c1 if c1 == c2 else r * np.array([c1, c2])[:, None, None]  # c1 r1 and c2 r2
    pull[0] *= lbest - x
    pull[1] *= gbest - x
    out = w * v
    out += pull[0]
    out += pull[1]
    return out


def clamp_velocity(v: FloatArray, vmax: FloatArray | None) -> FloatArray:
    """Limit each component to ``[-vmax_d, vmax_d]`` (``vmax`` ``(d,)`` absolute); ``None`` leaves ``v``."""
    if vmax is None:
        return v
    out = np.maximum(v, -vmax)  # np.clip's result by two ufuncs, without its Python wrapper's cost
    return np.minimum(out, vmax, out=out)


def apply_bounds(
    x: FloatArray, v: FloatArray, lower: FloatArray, upper: FloatArray, rule: BoundRule
) -> tuple[FloatArray, FloatArray]:
    """Bring positions ``x`` ``(n, d)`` back into ``[lower, upper]`` and adjust ``v`` to match.

    ``"clip"``: outside coordinates go to the nearest bound, their velocity to 0.
    ``"reflect"``: outside coordinates are mirrored at the bounds (repeatedly, so any
    overshoot lands inside); their velocity changes sign once per reflection.
    Coordinates already inside are untouched. Returns new arrays ``(x, v)``.
    """
    if rule == "clip":  # np.clip's values by two ufuncs; a coordinate it moved was outside
        clipped = np.maximum(x, lower)
        np.minimum(clipped, upper, out=clipped)
        outside = clipped != x
        return clipped, np.where(outside, 0.0, v)
    outside = (x < lower) | (x > upper)
    if not outside.any():
        return x, v
    width = upper - lower
    rel = x - lower
    k = np.floor(rel / width)  # number of box widths crossed (signed)
    y = np.mod(rel, 2.0 * width)
    y = np.where(y > width, 2.0 * width - y, y)
    # x < lower gives k = -1 (one reflection), x > upper gives k = 1, x beyond a further width |k| = 2, ...
    flip = outside & (np.mod(np.abs(k), 2.0) == 1.0)
    x_new = np.where(outside, np.clip(lower + y, lower, upper), x)
    return x_new, np.where(flip, -v, v)


def update_personal_best(
    lbest: FloatArray, lbest_f: FloatArray, x: FloatArray, f: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Eq. 20: replace ``lbest_i`` by ``x_i`` where ``f_i <= f(lbest_i)`` and ``f_i`` is finite.

    ``lbest, x`` ``(n, d)``; ``lbest_f, f`` ``(n,)``. Returns new arrays.
    """
    better = (f <= lbest_f) & np.isfinite(f)
    return np.where(better[:, None], x, lbest), np.where(better, f, lbest_f)


# -- the optimiser ------------------------------------------------------------------------
@register_optimizer("pso")
class PSO(Optimizer):
    """Global-best PSO with linearly decreasing inertia (seed paper Eq. 16-20).

    Parameters
    ----------
    popsize
        Number of particles ``n``.
    w_max, w_min
        Inertia weight at the first and at the last velocity update (Eq. 19).
    c1, c2
        Cognitive and social acceleration coefficients (Eq. 17).
    vmax
        Velocity clamp as a fraction of the box width per dimension; ``None`` means no
        clamp (the paper's setting).
    bound
        ``"clip"`` (absorbing wall) or ``"reflect"`` (reflecting wall); see the module notes.

    Run state after :meth:`setup`: ``x, v`` ``(n, d)`` positions and velocities, ``lbest``
    ``(n, d)`` and ``lbest_f`` ``(n,)`` personal bests, ``gbest`` ``(d,)`` and ``gbest_f``,
    ``max_iterations`` (generations the budget allows), ``n_updates`` and ``w`` (the
    inertia weight of the last update).
    """

    def __init__(
        self,
        popsize: int = 50,
        w_max: float = 0.9,
        w_min: float = 0.4,
        c1: float = 2.0,
        c2: float = 2.0,
        vmax: float | None = 0.2,
        bound: BoundRule = "clip",
    ) -> None:
        self.popsize = popsize
        self.w_max = w_max
        self.w_min = w_min
        self.c1 = c1
        self.c2 = c2
        self.vmax = vmax
        self.bound = bound

    def _setup(self) -> None:
        check_popsize(self)
        if self.bound not in ("clip", "reflect"):
            raise MetaoptError(f"pso: bound must be 'clip' or 'reflect', got {self.bound!r}")
        if self.vmax is not None and not self.vmax > 0:
            raise MetaoptError(f"pso: vmax must be a positive fraction of the box width or null, got {self.vmax!r}")
        n = int(self.popsize)
        self.max_iterations = iterations_for_budget(self.budget, n)
        self._vmax_abs = None if self.vmax is None else float(self.vmax) * (self.upper - self.lower)
        self._vclamp = None if self._vmax_abs is None else (-self._vmax_abs, self._vmax_abs)
        self.x = self.rng.uniform(self.lower, self.upper, size=(n, self.dim))  # x_i(0)
        if self.x0 is not None:
            self.x[0] = self.x0
        self.v = np.zeros((n, self.dim))  # v_i(0) = 0
        self.lbest = self.x.copy()  # lbest_i, valued +inf until a finite value is seen
        self.lbest_f = np.full(n, np.inf)
        self.gbest = self.x[0].copy()
        self.gbest_f = np.inf
        self.n_updates = 0  # velocity updates done so far; the "iteration" of Eq. 19
        # work arrays reused every generation (the kernels' values, computed in place: no allocations)
        self._r = np.empty((2, n, self.dim))
        self._diff = np.empty((n, self.dim))
        self._better = np.empty(n, dtype=bool)
        self._finite = np.empty(n, dtype=bool)
        self._moved = np.empty((n, self.dim))
        self._outside = np.empty((n, self.dim), dtype=bool)

    def _ask(self) -> FloatArray:
        return self.x.copy()  # a caller that edits the array cannot corrupt the swarm

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        # The values of update_personal_best, swarm_velocity, clamp_velocity and apply_bounds, operation by
        # operation in their order, written into the run's own arrays (tests/test_loop_inplace.py checks the bits).
        better = np.less_equal(f, self.lbest_f, out=self._better)  # Eq. 20
        better &= np.isfinite(f, out=self._finite)
        np.copyto(self.lbest, X, where=better[:, None])
        np.copyto(self.lbest_f, f, where=better)
        g = int(self.lbest_f.argmin())
        self.gbest, self.gbest_f = self.lbest[g].copy(), float(self.lbest_f[g])
        # max_iterations generations allow max_iterations - 1 updates: w_max at the first, w_min at the last
        w = self.w = inertia_weight(self.n_updates, max(self.max_iterations - 2, 1), self.w_max, self.w_min)
        pull = self.rng.random(out=self._r)  # r1 then r2: the numbers of two draws of X's shape, in one
        if self.c1 == self.c2:
            pull *= self.c1
        else:
            pull[0] *= self.c1
            pull[1] *= self.c2
        pull[0] *= np.subtract(self.lbest, X, out=self._diff)  # c1 r1 (lbest - x)
        pull[1] *= np.subtract(self.gbest, X, out=self._diff)  # c2 r2 (gbest - x)
        v = np.multiply(self.v, w, out=self.v)  # Eq. 17: w v + c1 r1 (...) + c2 r2 (...), in that order
        v += pull[0]
        v += pull[1]
        if self._vclamp is not None:  # clamp_velocity, in place
            np.maximum(v, self._vclamp[0], out=v)
            np.minimum(v, self._vclamp[1], out=v)
        x = np.add(X, v, out=self._moved)  # Eq. 18
        if self.bound == "clip":  # apply_bounds' "clip": a coordinate the clip moved was outside, its v goes to 0
            clipped = np.maximum(x, self.lower, out=self.x)  # self.x is free: ask() handed out a copy
            np.minimum(clipped, self.upper, out=clipped)
            np.copyto(v, 0.0, where=np.not_equal(clipped, x, out=self._outside))
        else:
            self.x, self.v = apply_bounds(x.copy(), v, self.lower, self.upper, self.bound)
        self.n_updates += 1
