"""The :class:`Problem` contract: a box, a vectorised objective, optional known optimum.

Shape contract: ``evaluate(X)`` takes ``X`` of shape ``(n, d)`` (or one point ``(d,)``)
and returns ``(n,)`` float values. Input is checked once here, at the public boundary;
subclasses implement :meth:`Problem._evaluate` on already-validated arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray, validate_bounds

if TYPE_CHECKING:
    from metaopt.record import RunRecord, SolutionReport


class Problem:
    """A box-constrained minimisation problem.

    Subclasses call ``super().__init__(lower, upper, ...)`` and implement
    ``_evaluate(X: (n, d)) -> (n,)``. Problems that are sums of squares may also
    implement ``_residuals(X: (n, d)) -> (n, m)`` so least-squares solvers can use them;
    the objective must then equal ``sum(r**2)`` (scale the residuals to make it so).

    Attributes
    ----------
    lower, upper : (d,) arrays
        The search box. Invalid bounds raise :class:`~metaopt.errors.MetaoptError`.
    x_opt : (d,) array or None
        A known minimiser, if any.
    f_opt : float or None
        The known minimum value, if any.
    param_names : tuple of str or None
        Names of the ``d`` coordinates (the IMU problems name their parameters).
    single_basin : bool (class attribute)
        True when a local solver from the box (or the problem's own start) reaches the
        global minimum, so restarting it cannot change the answer (the IMU calibrations);
        local solvers then stop at convergence instead of spending the budget on restarts.
    wants_polish : bool (class attribute)
        True when a metaheuristic's result should be polished by a local least-squares
        solver unless the user says otherwise (``polish=auto``, :func:`metaopt.polish.resolve_polish`):
        a calibration is worth only the floor it reaches (the IMU problems).
    """

    name: ClassVar[str] = ""  # set by ``register_problem``
    description: ClassVar[str] = ""
    single_basin: ClassVar[bool] = False
    wants_polish: bool = False  # polish=auto polishes a metaheuristic's result (the IMU calibrations)

    def __init__(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        *,
        x_opt: ArrayLike | None = None,
        f_opt: float | None = None,
        param_names: Sequence[str] | None = None,
    ) -> None:
        self.lower, self.upper = validate_bounds(lower, upper)
        self.x_opt = None if x_opt is None else np.asarray(x_opt, dtype=float)
        if self.x_opt is not None and self.x_opt.shape != (self.dim,):
            raise MetaoptError(f"x_opt has shape {self.x_opt.shape}, expected ({self.dim},)")
        self.f_opt = None if f_opt is None else float(f_opt)
        self.param_names = None if param_names is None else tuple(str(p) for p in param_names)
        if self.param_names is not None and len(self.param_names) != self.dim:
            raise MetaoptError(f"{len(self.param_names)} parameter names given for dimension {self.dim}")

    @property
    def dim(self) -> int:
        return int(self.lower.size)

    # -- public, validated entry points ------------------------------------------------
    def evaluate(self, X: ArrayLike) -> FloatArray:
        """Objective values of the points in ``X`` ((n, d) or (d,)), shape ``(n,)``."""
        X2 = self._check_points(X)
        f = self._real_array(self._evaluate(X2), "objective values")
        if f.shape != (X2.shape[0],):
            raise TypeError(f"{type(self).__name__}._evaluate returned shape {f.shape}, expected ({X2.shape[0]},)")
        return f

    def __call__(self, X: ArrayLike) -> FloatArray:
        return self.evaluate(X)

    @property
    def has_residuals(self) -> bool:
        """True when the objective is a sum of squares exposed by :meth:`residuals`."""
        return type(self)._residuals is not Problem._residuals

    def least_squares_form(self) -> tuple[Problem, str] | None:
        """A least-squares problem to polish this one with, and what it is; None when there is none.

        Default: this problem itself when it has residuals. A problem whose own cost is not
        a sum of squares may offer a least-squares cost of the same data with the same
        solution (the IMU problems' paper cost offers its squared form).
        """
        return (self, "the same cost") if self.has_residuals else None

    def residuals(self, X: ArrayLike) -> FloatArray:
        """Residual vectors ``(n, m)`` whose squares sum to the objective."""
        if not self.has_residuals:
            raise MetaoptError(f"problem {self.name or type(self).__name__!r} has no residual form")
        X2 = self._check_points(X)
        return self._real_array(self._residuals(X2), "residuals")

    def evaluate_residuals(self, X: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Objective values ``(n,)`` and residuals ``(n, m)`` of the same points, in one pass."""
        R = self.residuals(X)
        return np.einsum("ij,ij->i", R, R), R

    def solution_report(self, x: FloatArray) -> SolutionReport | dict[str, Any]:
        """Problem-specific facts about a solution ``x`` (d,), for printing and result.json.

        A typed report (a dataclass deriving from :class:`metaopt.record.SolutionReport`) or a
        dict of short labels to plain values. The default says nothing; the IMU problems
        report invariants, truth and warnings here.
        """
        return {}

    def save_artifacts(self, record: RunRecord, outdir: Path) -> list[Path]:
        """Write problem-specific files for a finished run into ``outdir``; return their paths.

        ``record`` is the job's :class:`~metaopt.record.RunRecord` (result, resolved config,
        this problem's solution report). The command line calls this once per successful
        job, before ``result.json`` is written (the IMU problems write a calibration file a
        user can apply to a recording). From Python: ``problem.save_artifacts(
        RunRecord.from_run(problem, result), outdir)``. Default: nothing.
        """
        return []

    def info(self) -> dict[str, Any]:
        """A JSON-friendly summary: name, dimension, bounds, known optimum, names."""
        return {
            "name": self.name or type(self).__name__,
            "description": self.description or (type(self).__doc__ or "").strip().split("\n")[0],
            "dim": self.dim,
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "f_opt": self.f_opt,
            "x_opt": None if self.x_opt is None else self.x_opt.tolist(),
            "param_names": None if self.param_names is None else list(self.param_names),
        }

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim})"

    # -- hooks for subclasses ----------------------------------------------------------
    def _evaluate(self, X: FloatArray) -> FloatArray:
        raise NotImplementedError

    def _residuals(self, X: FloatArray) -> FloatArray:
        raise NotImplementedError

    # -- helpers -----------------------------------------------------------------------
    def _real_array(self, values: Any, what: str) -> FloatArray:
        """``values`` as a float array; complex or non-numeric values are refused, not cast."""
        arr = np.asarray(values)
        if arr.dtype.kind == "c":  # np.asarray(..., dtype=float) would drop the imaginary part
            raise MetaoptError(
                f"problem {self.name or type(self).__name__!r} returned complex {what}; "
                "it must return real numbers (take the real part or the modulus in the problem if that is meant)"
            )
        if arr.dtype == np.float64:
            return arr
        try:
            return arr.astype(float)
        except (TypeError, ValueError) as err:
            raise MetaoptError(
                f"problem {self.name or type(self).__name__!r} returned {what} that are not numbers ({err})"
            ) from None

    def _check_points(self, X: ArrayLike) -> FloatArray:
        arr = np.asarray(X, dtype=float)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != self.dim:
            raise MetaoptError(
                f"points for {self.name or type(self).__name__!r} must have shape (n, {self.dim}), got {np.shape(X)}"
            )
        return arr


class FunctionProblem(Problem):
    """Wrap a plain vectorised function ``f(X: (n, d)) -> (n,)`` as a problem."""

    def __init__(self, func: Any, lower: ArrayLike, upper: ArrayLike, **kwargs: Any) -> None:
        super().__init__(lower, upper, **kwargs)
        self._func = func

    def _evaluate(self, X: FloatArray) -> FloatArray:
        return self._func(X)  # evaluate() checks and converts to float
