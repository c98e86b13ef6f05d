"""The :class:`Optimizer` contract: ask/tell on whole populations.

Rules every optimiser follows (checked by :mod:`metaopt.testing`):

* hyperparameters are typed keyword arguments of ``__init__``, stored unchanged under
  the same names, no work done there (scikit-learn's rule), so ``get_params`` and the
  Hydra configs mirror the signature one to one;
* all randomness comes from the ``numpy.random.Generator`` passed to :meth:`setup`;
* :meth:`ask` returns ``(k, d)`` points inside ``[lower, upper]`` (:func:`metaopt.minimize`
  refuses a batch with a point outside, or NaN, naming the optimiser);
* :meth:`tell` receives the values of exactly the points of the last ask; non-finite
  values arrive as ``+inf`` so they can never become a best;
* :meth:`close` releases whatever a run holds (threads of library-driven adapters);
  :func:`metaopt.minimize` always calls it.

Least-squares optimisers set ``wants_residuals = True``; the run loop then also passes
the residual vectors of every point to :meth:`tell` (the problem must have them).
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray, validate_bounds


class Optimizer:
    """Base class. Subclasses implement ``_setup``, ``_ask`` and ``_tell``.

    ``__init__(self, popsize: int = 20, step: float = 0.5)``: typed keyword arguments with defaults, each
    stored under its own name (``self.popsize = popsize``) and nothing else; there is no need to call
    ``super().__init__()`` (this base class has no constructor). The run state belongs in ``_setup``.
    After :meth:`setup` the attributes ``lower``, ``upper``, ``dim``, ``rng`` and
    ``budget`` (the number of evaluations the run will allow, or None) are set.
    ``python -m metaopt new-optimizer NAME`` writes a template; ``python -m metaopt check module:Class``
    runs the conformance checks (:mod:`metaopt.testing`) on it.
    """

    name: ClassVar[str] = ""  # set by ``register_optimizer``
    wants_residuals: ClassVar[bool] = False
    local_solver: ClassVar[bool] = False  # a local solver (lm, lbfgsb, nelder_mead): polish=auto adds no polish

    lower: FloatArray
    upper: FloatArray
    rng: np.random.Generator
    budget: int | None
    x0: FloatArray | None

    # -- hyperparameters ---------------------------------------------------------------
    @classmethod
    def param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [
            p.name for p in list(sig.parameters.values())[1:] if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        ]

    @classmethod
    def default_params(cls) -> dict[str, Any]:
        sig = inspect.signature(cls.__init__)
        return {n: sig.parameters[n].default for n in cls.param_names()}

    def get_params(self) -> dict[str, Any]:
        """The constructor's keyword arguments, as stored."""
        return {n: getattr(self, n) for n in self.param_names()}

    def clone(self) -> Self:
        """A fresh, un-set-up copy with the same hyperparameters."""
        return type(self)(**self.get_params())

    # -- run protocol --------------------------------------------------------------------
    def setup(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        rng: np.random.Generator,
        budget: int | None = None,
        x0: ArrayLike | None = None,
        single_basin: bool = False,
    ) -> Self:
        """Prepare a run in the box ``[lower, upper]``; resets all run state.

        ``x0`` is an optional start point (inside the box) that optimisers may use:
        local solvers start there, population methods may seed one member with it.
        ``single_basin`` says the problem has one basin (:attr:`Problem.single_basin`), so a
        local solver's restart cannot change the answer.
        """
        self.single_basin = bool(single_basin)
        self.lower, self.upper = validate_bounds(lower, upper)
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        self.rng = rng
        self.budget = None if budget is None else int(budget)
        self.x0 = None if x0 is None else np.clip(np.asarray(x0, dtype=float), self.lower, self.upper)
        if self.x0 is not None and self.x0.shape != self.lower.shape:
            raise MetaoptError(f"x0 has shape {self.x0.shape}, expected ({self.dim},)")
        self._setup()
        return self

    @property
    def dim(self) -> int:
        return int(self.lower.size)

    def ask(self) -> FloatArray:
        """The next population to evaluate, shape ``(k, d)``."""
        if not hasattr(self, "rng"):
            raise MetaoptError(f"call setup() before ask() on optimizer {self.name or type(self).__name__!r}")
        X = np.asarray(self._ask(), dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim or X.shape[0] == 0:
            raise TypeError(f"{type(self).__name__}._ask returned shape {X.shape}, expected (k, {self.dim})")
        return X

    def tell(self, X: ArrayLike, f: ArrayLike, residuals: ArrayLike | None = None) -> None:
        """Report the values ``f`` ``(k,)`` of the points ``X`` ``(k, d)`` of the last ask.

        ``residuals`` ``(k, m)`` is required by (and only passed to) optimisers with
        ``wants_residuals``.
        """
        X = np.asarray(X, dtype=float)
        f = np.asarray(f, dtype=float).reshape(-1)
        if X.ndim != 2 or f.shape != (X.shape[0],):
            raise MetaoptError(f"tell() needs X of shape (k, d) and f of shape (k,), got {X.shape} and {f.shape}")
        self._tell_checked(X, np.where(np.isfinite(f), f, np.inf), residuals)

    def _tell_checked(self, X: FloatArray, f: FloatArray, residuals: ArrayLike | None = None) -> None:
        """:meth:`tell` after its checks: ``X`` ``(k, d)``, ``f`` ``(k,)`` floats with non-finite values as ``+inf``.

        :func:`metaopt.minimize` has made ``f`` so already and calls this directly.
        """
        if self.wants_residuals:
            if residuals is None:
                raise MetaoptError(f"optimizer {self.name or type(self).__name__!r} needs residuals in tell()")
            self._tell_residuals(X, f, np.asarray(residuals, dtype=float))
        else:
            self._tell(X, f)

    def stop(self) -> str | None:
        """A reason string when the optimiser cannot or need not continue, else None."""
        return None

    def close(self) -> None:
        """Release run resources; safe to call more than once."""

    # -- hooks ---------------------------------------------------------------------------
    def _setup(self) -> None:
        """``_setup(self) -> None``: start a run. ``self.lower``, ``self.upper`` (``(d,)`` arrays), ``self.dim``,
        ``self.rng`` (a ``numpy.random.Generator``: the only source of randomness), ``self.budget`` (int or
        None) and ``self.x0`` (a start point or None) are set; reset every piece of run state here, so that
        one instance runs again from scratch. Refuse bad hyperparameters here (``MetaoptError``)."""
        raise NotImplementedError

    def _ask(self) -> FloatArray:
        """``_ask(self) -> numpy.ndarray``: the next points to evaluate, shape ``(k, d)`` with ``k >= 1``, every
        point inside ``[self.lower, self.upper]`` (the run loop refuses one outside). ``k`` may change from one
        ask to the next; a batch that would overshoot the budget is evaluated in part and the run ends."""
        raise NotImplementedError

    def _tell(self, X: FloatArray, f: FloatArray) -> None:
        """``_tell(self, X: numpy.ndarray, f: numpy.ndarray) -> None``: the values ``f`` ``(k,)`` of the points
        ``X`` ``(k, d)``: exactly the points of the last ask; a NaN or infinite value arrives as ``+inf``.
        Update the run state; the best-so-far is the run loop's to keep."""
        raise NotImplementedError

    def _tell_residuals(self, X: FloatArray, f: FloatArray, R: FloatArray) -> None:
        """``_tell_residuals(self, X, f, R) -> None``: :meth:`_tell` with the residual vectors ``R`` ``(k, m)``
        of the points; called instead of it for an optimiser with ``wants_residuals = True``."""
        raise NotImplementedError

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"


def iterations_for_budget(budget: int | None, popsize: int, default: int = 1000) -> int:
    """Number of whole generations a budget allows (at least 1); ``default`` without budget.

    Used by optimisers whose schedule depends on the run length (PSO's inertia ramp).
    """
    if budget is None:
        return default
    return max(1, -(-int(budget) // int(popsize)))


def check_popsize(opt: Optimizer, minimum: int = 1) -> int:
    """``opt.popsize`` as an ``int``; a :class:`~metaopt.errors.MetaoptError` unless it is an integer >= ``minimum``.

    The one population-size rule of the project's optimisers and library adapters.
    """
    popsize = getattr(opt, "popsize", None)
    if isinstance(popsize, bool) or not isinstance(popsize, int | np.integer) or popsize < minimum:
        name = opt.name or type(opt).__name__
        raise MetaoptError(f"optimizer {name!r}: popsize must be an integer >= {minimum}, got {popsize!r}")
    return int(popsize)


def forward_difference_stencil(
    x: FloatArray, lower: FloatArray, upper: FloatArray, step: float
) -> tuple[FloatArray, FloatArray]:
    """The ``(d + 1, d)`` points ``x, x + h_1 e_1, ..., x + h_d e_d`` and the signed steps ``h`` ``(d,)``.

    ``h_i = step * max(1, |x_i|)`` (scipy's ``approx_derivative`` 2-point rule), negated
    where ``x_i + h_i`` would leave ``[lower, upper]``; the points are clipped into the box.
    Shared by the finite-difference gradient of ``lbfgsb`` and the Jacobian of ``lm``.
    """
    h = step * np.maximum(1.0, np.abs(x))
    h = np.where(x + h > upper, -h, h)
    X = np.tile(x, (x.size + 1, 1))
    X[1:] += np.diag(h)
    return np.clip(X, lower, upper), h
