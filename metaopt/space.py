"""Box bounds and the affine map between a problem's box and the unit cube.

Optimisers see ``[0, 1]^d`` by default, so a problem whose parameters differ by
orders of magnitude (IMU biases in thousands of counts beside misalignments of 0.01)
does not favour scale-invariant optimisers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from metaopt.errors import MetaoptError

FloatArray = NDArray[np.float64]


def validate_bounds(lower: ArrayLike, upper: ArrayLike, dim: int | None = None) -> tuple[FloatArray, FloatArray]:
    """Return ``(lower, upper)`` as 1-D float arrays, or raise with the reason.

    A scalar bound is broadcast to ``dim`` entries when ``dim`` is given.
    """
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    if dim is not None:
        lo = np.broadcast_to(lo, (dim,)).copy() if lo.ndim == 0 else lo
        hi = np.broadcast_to(hi, (dim,)).copy() if hi.ndim == 0 else hi
    if lo.ndim != 1 or hi.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
        raise MetaoptError(
            f"bounds must be two 1-D arrays of the same non-zero length, got shapes {lo.shape} and {hi.shape}"
        )
    if dim is not None and lo.size != dim:
        raise MetaoptError(f"bounds have {lo.size} entries but the problem has dimension {dim}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise MetaoptError("bounds must be finite numbers")
    bad = np.flatnonzero(~(lo < hi))
    if bad.size:
        i = int(bad[0])
        raise MetaoptError(
            f"lower bound must be below upper bound in every dimension; dimension {i}: {lo[i]} >= {hi[i]}"
        )
    return lo, hi


@dataclass(frozen=True)
class UnitCubeMap:
    """Affine map ``x = lower + u * (upper - lower)`` between ``[0, 1]^d`` and a box."""

    lower: FloatArray
    upper: FloatArray
    width: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", self.upper - self.lower)

    def to_native(self, U: FloatArray) -> FloatArray:
        """The points of ``U`` ``(k, d)``, each inside ``[0, 1]`` (the run loop checks it), in the box."""
        X = U * self.width
        X += self.lower
        # Round-off can put lower + u * width a few ulps above upper (never below lower: u * width >= 0
        # and rounding is monotone), so only the upper side is clipped: one ufunc, np.clip's Python
        # wrapper costs more than the work on small batches.
        return np.minimum(X, self.upper, out=X)

    def to_unit(self, X: FloatArray) -> FloatArray:
        return (np.asarray(X, dtype=float) - self.lower) / self.width
