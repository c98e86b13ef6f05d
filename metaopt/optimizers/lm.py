"""Levenberg-Marquardt least squares on a problem's residuals, with restarts.

Levenberg (1944), Marquardt (1963, SIAM J. Appl. Math. 11(2)); through
``scipy.optimize.least_squares``. The problem must expose residuals ``r(x)`` (its
objective is ``sum r^2``); the run loop then tells residual rows and this optimiser,
a :class:`~metaopt.library_loop.LibraryLoopOptimizer`, hands them to scipy.

Choices made here (each a hyperparameter):

* ``method="trf"`` (default): scipy's trust-region reflective solver, a bounded
  Levenberg-Marquardt-type method (Branch, Coleman, Li 1999), with the search box as
  its bounds, so every asked point is feasible. ``method="lm"``: MINPACK's unbounded
  Levenberg-Marquardt (More 1978); it cannot take bounds, so its points are clipped to
  the box before evaluation (the residual is then flat outside the box).
* The Jacobian is a forward-difference stencil asked as **one batch** of ``d`` points
  (vectorised evaluation): with the residual of the current point already known, one
  iteration costs two asks (the trial point, then its stencil). The step for
  coordinate ``j`` is ``diff_step * max(1, |x_j|)``, taken backwards where the forward
  point would leave the box.
* Start: ``x0`` when the run gives one, else the centre of the box. After a start
  converges, a new start is drawn uniformly in the box (from the run's generator) until
  the budget ends (``restarts=True``); the run loop keeps the best-so-far, so the books
  count every evaluation of every start. With ``restarts=False`` the optimiser stops
  after the first convergence (``stop() == "library finished"``), as a polish does. The
  default ``restarts=None`` restarts only where a restart can change the answer: not on a
  problem that declares a single basin (``Problem.single_basin``, the IMU calibrations,
  where the whole budget went to restarts that found the first start's answer again).
* Non-finite residuals are replaced by ``1e100`` so the solver backs off instead of failing.
* Fewer residuals than parameters (the 10 moment residuals of the 12-parameter IMU model)
  are padded with zeros: MINPACK refuses ``m < d`` and scipy's ``trf`` converges far
  slower there (synthetic data, from the box centre: not converged after 1200 residual
  evaluations; padded, converged after 22 and 6 Jacobians;
  ``python benchmarks/bench_micro_claims.py``, section 6).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.library_loop import LibraryLoopOptimizer
from metaopt.optimizer import forward_difference_stencil
from metaopt.registry import register_optimizer
from metaopt.space import FloatArray

_HUGE = 1e100


@register_optimizer("lm")
class LevenbergMarquardt(LibraryLoopOptimizer):
    """Levenberg-Marquardt (scipy ``least_squares``) on residuals, batched Jacobian, random restarts.

    Parameters
    ----------
    method : str
        ``"trf"`` (default, bounded) or ``"lm"`` (MINPACK, points clipped to the box).
    ftol, xtol, gtol : float
        scipy's stopping tolerances for one start (default 1e-10 each).
    max_nfev : int or None
        Residual evaluations (not counting Jacobians) allowed per start; None: scipy's default.
    diff_step : float
        Relative forward-difference step (default 1e-7, in the optimiser's coordinates,
        which are the unit cube under the default run loop).
    restarts : bool or None
        Restart from uniform random points after convergence until the budget ends; None
        (default): restart unless the problem has a single basin.
    """

    wants_residuals = True
    local_solver = True

    def __init__(
        self,
        method: str = "trf",
        ftol: float = 1e-10,
        xtol: float = 1e-10,
        gtol: float = 1e-10,
        max_nfev: int | None = None,
        diff_step: float = 1e-7,
        restarts: bool | None = None,
    ) -> None:
        self.method = method
        self.ftol = ftol
        self.xtol = xtol
        self.gtol = gtol
        self.max_nfev = max_nfev
        self.diff_step = diff_step
        self.restarts = restarts

    def _setup(self) -> None:
        if self.method not in ("trf", "lm"):
            raise MetaoptError(f"lm: method={self.method!r} is not valid; choose 'trf' (bounded) or 'lm' (clipped)")
        if not (self.diff_step > 0):
            raise MetaoptError(f"lm: diff_step must be positive, got {self.diff_step!r}")
        if self.max_nfev is not None and self.max_nfev < 1:
            raise MetaoptError(f"lm: max_nfev must be a positive integer or null, got {self.max_nfev!r}")
        self.n_starts = 0
        super()._setup()

    def _run_library(self, evaluate: Callable[[FloatArray], FloatArray]) -> None:
        import scipy.optimize as so  # imported on use: scipy.optimize costs 0.3 s at start-up

        lo, hi = self.lower, self.upper
        cache: dict[str, Any] = {"x": None, "r": None}

        def residuals_of(X: FloatArray) -> FloatArray:
            R = np.asarray(evaluate(np.clip(X, lo, hi)), dtype=float).reshape(X.shape[0], -1)
            R = np.where(np.isfinite(R), R, _HUGE)
            if R.shape[1] < X.shape[1]:  # fewer residuals than parameters: pad with zeros (same sum of squares)
                R = np.concatenate([R, np.zeros((X.shape[0], X.shape[1] - R.shape[1]))], axis=1)
            return R

        def fun(x: FloatArray) -> FloatArray:
            r = residuals_of(x[None, :])[0]
            cache["x"], cache["r"] = x.copy(), r
            return r

        def jac(x: FloatArray, *_: Any) -> FloatArray:
            X, h = forward_difference_stencil(np.clip(x, lo, hi), lo, hi, self.diff_step)
            if cache["x"] is not None and np.array_equal(cache["x"], x):
                r0, Rs = cache["r"], residuals_of(X[1:])
            else:  # the current point was not just evaluated: ask it with the stencil
                R = residuals_of(X)
                r0, Rs = R[0], R[1:]
            return np.asarray((Rs - r0[None, :]).T / h[None, :])

        x = self.x0.copy() if self.x0 is not None else 0.5 * (lo + hi)
        while True:
            self.n_starts += 1
            kwargs: dict[str, Any] = {
                "jac": jac,
                "method": self.method,
                "ftol": self.ftol,
                "xtol": self.xtol,
                "gtol": self.gtol,
                "max_nfev": self.max_nfev,
            }
            if self.method == "trf":
                kwargs["bounds"] = (lo, hi)
                x = np.clip(x, lo, hi)
            try:
                so.least_squares(fun, x, **kwargs)
            except ValueError:  # e.g. residuals that are all non-finite at this start
                pass
            restarts = not self.single_basin if self.restarts is None else self.restarts
            if not restarts or self.budget is None:
                return
            x = self.rng.uniform(lo, hi)


__all__ = ["LevenbergMarquardt"]
