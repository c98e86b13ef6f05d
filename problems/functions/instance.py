"""Benchmark instances of a textbook function: a seeded shift of the optimum, an optional rotation.

An instance (as in BBOB [1]_ and nevergrad's ``ArtificialFunction``) evaluates

    ``f(x) = kernel(z)``,  ``z = R (x - x_opt) + z*``,

where ``kernel`` is the textbook function, ``z*`` its textbook minimiser, ``x_opt`` the
instance's minimiser and ``R`` a random rotation (the identity unless ``rotate=True``).
Each kernel's minimum over all of R^d is at ``z*`` (Schwefel's only after it is extended
beyond its domain by :func:`~problems.functions.kernels.schwefel_walled`), so whatever the
shift and rotation ``x_opt`` is the true minimiser over the box and ``f_opt = kernel(z*)``.
At ``x = x_opt`` the difference is exactly zero, so ``f(x_opt) == f_opt`` bit for bit.

* Shift (``shift=True``, the default): ``x_opt`` is uniform in the central 80 % of the box
  in every coordinate (BBOB draws it in [-4, 4] of [-5, 5]), never on or near the bounds.
  ``shift=False`` gives the textbook function with ``x_opt = z*``; with neither shift nor
  rotation the kernel sees ``x`` itself, so values are exactly the textbook ones.
* Rotation (``rotate=True``): ``R`` is Haar-uniform on SO(d) (``scipy.stats.special_ortho_group``),
  which makes separable functions non-separable, about ``x_opt``.
* Determinism: ``SeedSequence([instance, crc32(name), dim])`` is spawned into one stream for
  the shift and one for the rotation, so an instance is the same in every process and on
  every platform (the rotation up to floating-point rounding), and turning the rotation on
  or off leaves the shift unchanged.

.. [1] N. Hansen, S. Finck, R. Ros, A. Auger, "Real-parameter black-box optimization
   benchmarking 2009: noiseless functions definitions", INRIA RR-6829 (2009), section 2.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from metaopt.errors import MetaoptError
from metaopt.problem import Problem
from metaopt.space import FloatArray, validate_bounds

SHIFT_MARGIN = 0.1
"""Fraction of the box width on each side where a shifted optimum is never placed."""


MAX_DIM = 1_000_000  # a larger dimension is a typo (and arrays too large to draw)


class BenchmarkFunction(Problem):
    """A shifted and optionally rotated instance of a textbook function (see the module docstring).

    Subclasses set ``default_bounds``, ``textbook_optimum`` (``z*_i``, the same in every
    coordinate), ``min_dim`` if above 1, and implement ``_textbook(Z: (n, d)) -> (n,)``.

    Parameters
    ----------
    dim
        Number of variables ``d`` (at least ``min_dim``).
    instance
        Non-negative integer that seeds the shift and the rotation.
    shift
        Move the optimum to a seeded random point of the box (default). ``False`` keeps the
        textbook optimum ``z*``.
    rotate
        Apply a seeded random rotation about the optimum.
    lower, upper
        Override the textbook box: a number (every coordinate) or ``d`` numbers. ``None``
        keeps the textbook bounds ``default_bounds``.
    """

    default_bounds: ClassVar[tuple[float, float]]
    textbook_optimum: ClassVar[float] = 0.0
    min_dim: ClassVar[int] = 1

    def __init__(
        self,
        dim: int = 10,
        *,
        instance: int = 1,
        shift: bool = True,
        rotate: bool = False,
        lower: float | Sequence[float] | None = None,
        upper: float | Sequence[float] | None = None,
    ) -> None:
        label = self.name or type(self).__name__
        if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim < self.min_dim:
            raise MetaoptError(f"problem {label!r}: dim must be an integer >= {self.min_dim}, got {dim!r}")
        if dim > MAX_DIM:
            raise MetaoptError(f"problem {label!r}: dim must be at most {MAX_DIM:_}, got {dim!r}")
        if isinstance(instance, bool) or not isinstance(instance, int | np.integer) or instance < 0:
            raise MetaoptError(f"problem {label!r}: instance must be a non-negative integer, got {instance!r}")
        for key, flag in (("shift", shift), ("rotate", rotate)):
            if not isinstance(flag, bool | np.bool_):
                raise MetaoptError(f"problem {label!r}: {key} must be true or false, got {flag!r}")
        dim = int(dim)
        self.instance = int(instance)
        self.shift = bool(shift)
        self.rotate = bool(rotate)
        lo, hi = validate_bounds(
            self.default_bounds[0] if lower is None else _as_bound(lower),
            self.default_bounds[1] if upper is None else _as_bound(upper),
            dim,
        )
        self._z_opt = np.full(dim, float(self.textbook_optimum))
        shift_seq, rotation_seq = np.random.SeedSequence([self.instance, zlib.crc32(label.encode()), dim]).spawn(2)
        if self.shift:
            u = np.random.Generator(np.random.PCG64(shift_seq)).uniform(size=dim)
            x_opt = lo + (hi - lo) * (SHIFT_MARGIN + (1.0 - 2.0 * SHIFT_MARGIN) * u)
        else:
            x_opt = self._z_opt.copy()
            if np.any(x_opt < lo) or np.any(x_opt > hi):
                raise MetaoptError(
                    f"problem {label!r}: the textbook optimum {self.textbook_optimum} lies outside the bounds "
                    f"given by lower/upper; widen them or use shift=True"
                )
        self.rotation: FloatArray | None = None
        if self.rotate:
            rng = np.random.Generator(np.random.PCG64(rotation_seq))
            from scipy.stats import special_ortho_group  # scipy.stats takes ~1 s to import: only when rotating

            self.rotation = np.asarray(special_ortho_group.rvs(dim, random_state=rng), dtype=float).reshape(dim, dim)
        f_opt = float(self._textbook(self._z_opt[None, :])[0])
        super().__init__(lo, hi, x_opt=x_opt, f_opt=f_opt)

    def textbook_coordinates(self, X: ArrayLike) -> FloatArray:
        """The kernel's argument ``z = R (x - x_opt) + z*`` of points ``X`` ((n, d) or (d,)), shape (n, d)."""
        return self._to_textbook(self._check_points(X))

    def info(self) -> dict[str, Any]:
        return super().info() | {"instance": self.instance, "shift": self.shift, "rotate": self.rotate}

    def __repr__(self) -> str:
        flags = f"instance={self.instance}, shift={self.shift}, rotate={self.rotate}"
        return f"{type(self).__name__}(dim={self.dim}, {flags})"

    # -- hooks -------------------------------------------------------------------------
    def _textbook(self, Z: FloatArray) -> FloatArray:
        """The textbook function on textbook coordinates, Z : (n, d) -> (n,)."""
        raise NotImplementedError

    def _evaluate(self, X: FloatArray) -> FloatArray:
        return self._textbook(self._to_textbook(X))

    def _to_textbook(self, X: FloatArray) -> FloatArray:
        if not self.shift and self.rotation is None:
            return X  # textbook coordinates: no arithmetic, so exactly the textbook values
        assert self.x_opt is not None
        D = X - self.x_opt
        if self.rotation is not None:
            D = D @ self.rotation.T
        return D + self._z_opt


def _as_bound(value: float | Sequence[float]) -> FloatArray:
    # list() first so that Hydra's ListConfig and tuples convert like lists
    return np.asarray(value if np.isscalar(value) else list(value), dtype=float)  # type: ignore[arg-type]
