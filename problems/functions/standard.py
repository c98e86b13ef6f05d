"""The standard test functions as registered problems, in any dimension.

Each class binds a kernel of :mod:`problems.functions.kernels` to its textbook box and
textbook minimiser; :class:`~problems.functions.instance.BenchmarkFunction` adds the seeded
shift and the optional rotation. Every class takes ``dim=10, instance=1, shift=True,
rotate=False, lower=None, upper=None``. Boxes are those of [VLSE] (Ellipsoid and Bent
Cigar: the [-5, 5] of [BBOB]); see the kernels module for both references.
"""

from __future__ import annotations

from metaopt.registry import register_problem
from metaopt.space import FloatArray
from problems.functions import kernels
from problems.functions.instance import BenchmarkFunction


@register_problem("sphere")
class Sphere(BenchmarkFunction):
    """Sphere ``sum z_i^2`` on [-5.12, 5.12]^d; f_opt = 0."""

    default_bounds = (-5.12, 5.12)

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.sphere(Z)

    def _residuals(self, X: FloatArray) -> FloatArray:
        return kernels.sphere_residuals(self._to_textbook(X))


@register_problem("ellipsoid")
class Ellipsoid(BenchmarkFunction):
    """Separable ellipsoid of condition 1e6 (BBOB f2 without T_osz) on [-5, 5]^d; f_opt = 0."""

    default_bounds = (-5.0, 5.0)

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.ellipsoid(Z)

    def _residuals(self, X: FloatArray) -> FloatArray:
        return kernels.ellipsoid_residuals(self._to_textbook(X))


@register_problem("bent_cigar")
class BentCigar(BenchmarkFunction):
    """Bent cigar ``z_1^2 + 1e6 sum_{i>=2} z_i^2`` (BBOB f12, CEC 2017 F1) on [-5, 5]^d; f_opt = 0."""

    default_bounds = (-5.0, 5.0)

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.bent_cigar(Z)

    def _residuals(self, X: FloatArray) -> FloatArray:
        return kernels.bent_cigar_residuals(self._to_textbook(X))


@register_problem("rastrigin")
class Rastrigin(BenchmarkFunction):
    """Rastrigin, multimodal and separable, on [-5.12, 5.12]^d; f_opt = 0."""

    default_bounds = (-5.12, 5.12)

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.rastrigin(Z)


@register_problem("rosenbrock")
class Rosenbrock(BenchmarkFunction):
    """Rosenbrock's banana valley on [-5, 10]^d (d >= 2); f_opt = 0 at z* = (1, ..., 1)."""

    default_bounds = (-5.0, 10.0)
    textbook_optimum = 1.0
    min_dim = 2

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.rosenbrock(Z)

    def _residuals(self, X: FloatArray) -> FloatArray:
        return kernels.rosenbrock_residuals(self._to_textbook(X))


@register_problem("ackley")
class Ackley(BenchmarkFunction):
    """Ackley (a=20, b=0.2, c=2 pi) on [-32.768, 32.768]^d; f_opt = 0."""

    default_bounds = (-32.768, 32.768)

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.ackley(Z)


@register_problem("griewank")
class Griewank(BenchmarkFunction):
    """Griewank on [-600, 600]^d; f_opt = 0."""

    default_bounds = (-600.0, 600.0)

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.griewank(Z)


@register_problem("schwefel")
class Schwefel(BenchmarkFunction):
    """Schwefel 2.26 ``418.9829 d - sum z_i sin sqrt|z_i|`` on [-500, 500]^d; f_opt = 1.2727e-5 d.

    The optimum ``z*_i = 420.9687`` is off-centre, and a shift or rotation maps part of the
    box outside the function's domain [-500, 500]^d, where the formula is lower than f_opt.
    There the value is that of the nearest domain point plus the squared distance to the
    domain (:func:`~problems.functions.kernels.schwefel_walled`), which keeps f_opt the
    minimum over any box. Inside the domain the values are the textbook ones.
    """

    default_bounds = (-kernels.SCHWEFEL_BOUND, kernels.SCHWEFEL_BOUND)
    textbook_optimum = kernels.SCHWEFEL_Z_OPT

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.schwefel_walled(Z)


@register_problem("styblinski_tang")
class StyblinskiTang(BenchmarkFunction):
    """Styblinski-Tang on [-5, 5]^d; f_opt = -39.16616570377142 d at z*_i = -2.903534.

    Its minimum is global over all of R^d, so it stays the minimum after any shift or rotation.
    """

    default_bounds = (-5.0, 5.0)
    textbook_optimum = kernels.STYBLINSKI_TANG_Z_OPT

    def _textbook(self, Z: FloatArray) -> FloatArray:
        return kernels.styblinski_tang(Z)


STANDARD_FUNCTIONS: tuple[str, ...] = (
    "sphere",
    "ellipsoid",
    "bent_cigar",
    "rastrigin",
    "rosenbrock",
    "ackley",
    "griewank",
    "schwefel",
    "styblinski_tang",
)
"""Registry names of the standard test functions, unimodal first, for the benchmark suites."""
