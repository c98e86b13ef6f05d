"""The standard test functions (Sphere, Rastrigin, ...) as shifted, optionally rotated instances.

``kernels`` holds the textbook formulas, ``instance`` the shift/rotation machinery and
``standard`` the registered problems; importing this package registers them.
"""

from problems.functions.instance import BenchmarkFunction
from problems.functions.standard import (
    STANDARD_FUNCTIONS,
    Ackley,
    BentCigar,
    Ellipsoid,
    Griewank,
    Rastrigin,
    Rosenbrock,
    Schwefel,
    Sphere,
    StyblinskiTang,
)

__all__ = [
    "STANDARD_FUNCTIONS",
    "Ackley",
    "BenchmarkFunction",
    "BentCigar",
    "Ellipsoid",
    "Griewank",
    "Rastrigin",
    "Rosenbrock",
    "Schwefel",
    "Sphere",
    "StyblinskiTang",
]
