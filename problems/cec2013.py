"""The CEC-2013 real-parameter benchmark F1-F28 [1]_, the suite of the HOD paper [2]_, via opfunu.

``cec2013(function=k, dim=d)`` is opfunu's ``Fk2013`` (``opfunu.cec_based.cec2013``) on its
box [-100, 100]^d, with opfunu's shift vectors and rotation matrices (the competition's data
files), ``x_opt = o_1`` (opfunu's ``x_global``) and ``f_opt`` = the function's bias
(-1400, -1300, ..., -100, 100, ..., 1400; opfunu's ``f_global``).

Values are opfunu 1.0.4's, not those of the competition's C code: opfunu departs from the
report [1]_ in places, e.g. its T_asy exponent is ``1 + beta (i - 1)/(D - 1) sqrt(x_i)`` for
0-based ``i`` (the report's is ``beta i/(D - 1)`` in 0-based terms), F7 lacks the ``1/(D - 1)``
inside the square, F17 and F18 lack Lambda^100 in the cosine term and F18 its rotations. So
errors ``f - f_opt`` are comparable with other opfunu-based results, not digit for digit with
published CEC-2013 tables. In every function each term is non-negative (up to rounding) and
zero at ``o_1``, so ``f_opt`` is the minimum; ``f(x_opt) == f_opt`` to 1e-8 for all 28
functions at all 12 dimensions (measured).

Evaluation: opfunu evaluates one point at a time. With ``vectorised=True`` (the default)
each function is recomputed here on the whole batch ``X (n, d)`` from opfunu's own data
(shift, matrices, lambdas, sigmas), step by step in opfunu's order, so values agree with
opfunu's to 3e-12 relative (most bit for bit; tested at random points for every function),
orders of magnitude faster per point.
``vectorised=False`` loops over rows calling opfunu itself.

opfunu is imported on first use (it is slow to import, through ``pkg_resources``), with
its warnings silenced; importing this module does not load it.

.. [1] J. J. Liang, B. Y. Qu, P. N. Suganthan, A. G. Hernandez-Diaz, "Problem definitions and
   evaluation criteria for the CEC 2013 special session on real-parameter optimization",
   Technical Report 201212, Zhengzhou University and Nanyang Technological University (2013).
.. [2] R. Kaur, R. Kumar, A. P. Bhondekar, P. Kapur, "Human opinion dynamics: an inspiration to
   solve complex optimization problems", Sci. Rep. 3, 3008 (2013).
"""

from __future__ import annotations

import contextlib
import functools
import io
import warnings
from collections.abc import Callable, Iterable
from types import ModuleType
from typing import Any

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.problem import Problem
from metaopt.registry import register_problem
from metaopt.space import FloatArray

Kernel = Callable[[FloatArray], FloatArray]
"""A vectorised objective ``X (n, d) -> (n,)``."""

CEC2013_FUNCTIONS: tuple[int, ...] = tuple(range(1, 29))
"""Function numbers of the suite: F1-F5 unimodal, F6-F20 multimodal, F21-F28 compositions."""

CEC2013_DIMS: tuple[int, ...] = (2, 5, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100)
"""Dimensions with competition data files (opfunu's ``dim_supported`` is checked per function)."""


# -- opfunu access ---------------------------------------------------------------------------
@functools.cache
def _opfunu_cec2013() -> ModuleType:
    """``opfunu.cec_based.cec2013``, imported once with its warnings and prints silenced."""
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")  # pkg_resources deprecation warnings on newer setuptools
        try:
            from opfunu.cec_based import cec2013
        except ImportError:
            raise MetaoptError("problem=cec2013 needs opfunu: pip install 'metaopt[cec2013]'") from None

    return cec2013


def _opfunu_class(function: int) -> Any:
    return getattr(_opfunu_cec2013(), f"F{function}2013")


@functools.cache
def supported_dims(function: int) -> tuple[int, ...]:
    """The dimensions opfunu supports for CEC-2013 ``function`` (its ``dim_supported``)."""
    _check_function(function)
    return tuple(int(d) for d in _opfunu_instance(function, None).dim_supported)


@functools.lru_cache(maxsize=64)
def _opfunu_instance(function: int, dim: int | None) -> Any:
    """opfunu's ``Fk2013(ndim=dim)``; its data are read from disk once per (function, dim)."""
    # opfunu prints and calls exit(1) when a data file is missing; dims are checked before this.
    with contextlib.redirect_stdout(io.StringIO()):
        return _opfunu_class(function)(ndim=dim)


def function_name(function: int) -> str:
    """Short name of CEC-2013 ``function``, e.g. ``"Different Powers"`` for 5 (from opfunu's ``name``)."""
    _check_function(function)
    name = str(_opfunu_class(function).name).split(": ", 1)[-1].replace("\u2019", "'")
    return name.removesuffix(" Function")


def _check_function(function: object) -> int:
    if isinstance(function, bool) or not isinstance(function, int | np.integer) or not 1 <= function <= 28:
        raise MetaoptError(f"cec2013: function must be an integer in 1..28 (problem.function), got {function!r}")
    return int(function)


# -- the CEC-2013 transformations (Liang et al. 2013, section 1.2), as opfunu computes them -------
def t_osz(Z: FloatArray) -> FloatArray:
    """Oscillation transform T_osz of the first and last coordinates of ``Z (n, d)`` (as the C code)."""
    out = np.array(Z, dtype=float)
    ends = [0, Z.shape[1] - 1]
    v = out[:, ends]
    with np.errstate(divide="ignore", invalid="ignore"):
        xh = np.log(np.abs(v))
        c1, c2 = np.where(v > 0, 10.0, 5.5), np.where(v > 0, 7.9, 3.1)
        t = np.sign(v) * np.exp(xh + 0.049 * (np.sin(c1 * xh) + np.sin(c2 * xh)))
    out[:, ends] = np.where(v == 0, 0.0, t)
    return out


def t_asy(Z: FloatArray, beta: float) -> FloatArray:
    """Asymmetric transform T_asy^beta of ``Z (n, d)``, opfunu's exponent ``1 + beta (i-1)/(d-1) sqrt(z_i)``."""
    d = Z.shape[1]
    up = 1 + beta * ((np.arange(d) - 1) / (d - 1)) * np.sqrt(np.abs(Z))
    return np.where(Z > 0, np.abs(Z) ** up, Z)


def lambda_diag(d: int, alpha: float) -> FloatArray:
    """Diagonal of Lambda^alpha: ``alpha^(i / (2 (d - 1)))``, shape ``(d,)``."""
    return np.asarray(alpha ** (np.arange(d) / (2 * (d - 1))), dtype=float)


# -- basic functions on rows of Z (n, d) -> (n,) --------------------------------------------------
def sphere(Z: FloatArray) -> FloatArray:
    return np.sum(Z**2, axis=1)


def elliptic(Z: FloatArray) -> FloatArray:
    d = Z.shape[1]
    return np.sum(10 ** (6.0 * np.arange(d) / (d - 1)) * Z**2, axis=1)


def bent_cigar(Z: FloatArray) -> FloatArray:
    return Z[:, 0] ** 2 + 10**6 * np.sum(Z[:, 1:] ** 2, axis=1)


def discus(Z: FloatArray) -> FloatArray:
    return 1e6 * Z[:, 0] ** 2 + np.sum(Z[:, 1:] ** 2, axis=1)


def different_powers(Z: FloatArray) -> FloatArray:
    d = Z.shape[1]
    return np.sqrt(np.sum(np.abs(Z) ** (2 + 4 * np.arange(d) / (d - 1)), axis=1))


def rosenbrock(Z: FloatArray) -> FloatArray:
    return np.sum(100 * (Z[:, :-1] ** 2 - Z[:, 1:]) ** 2 + (Z[:, :-1] - 1) ** 2, axis=1)


def schaffer_f7(Y: FloatArray) -> FloatArray:
    """opfunu's F7 kernel ``(sum_i sqrt(s_i) (1 + sin^2(50 s_i^0.2)))^2``, ``s_i = |(y_i, y_i+1)|``."""
    s = np.sqrt(Y[:, :-1] ** 2 + Y[:, 1:] ** 2)
    return np.sum(np.sqrt(s) * (1 + np.sin(50 * s**0.2) ** 2), axis=1) ** 2


def ackley(Z: FloatArray) -> FloatArray:
    d = Z.shape[1]
    t1, t2 = np.sum(Z**2, axis=1), np.sum(np.cos(2 * np.pi * Z), axis=1)
    return -20 * np.exp(-0.2 * np.sqrt(t1 / d)) - np.exp(t2 / d) + 20 + np.e


def _weierstrass_raw(Z: FloatArray, a: float = 0.5, b: float = 3.0, k_max: int = 20) -> FloatArray:
    k = np.arange(k_max + 1)
    ak, bk = a**k, b**k
    terms = np.sum(ak * np.cos(2 * np.pi * bk * (Z[:, :, None] + 0.5)), axis=2)
    return np.sum(terms, axis=1) - Z.shape[1] * np.sum(ak * np.cos(np.pi * bk))


def weierstrass(Z: FloatArray) -> FloatArray:
    """Weierstrass (a = 0.5, b = 3, k_max = 20) minus its value at 0, so zero at the optimum."""
    return _weierstrass_raw(Z) - _weierstrass_raw(np.zeros((1, Z.shape[1])))


def griewank(Z: FloatArray) -> FloatArray:
    i = np.arange(1, Z.shape[1] + 1)
    return np.sum(Z**2, axis=1) / 4000 - np.prod(np.cos(Z / np.sqrt(i)), axis=1) + 1


def rastrigin(Z: FloatArray) -> FloatArray:
    return np.sum(Z**2 - 10 * np.cos(2 * np.pi * Z) + 10, axis=1)


def modified_schwefel(Z: FloatArray) -> FloatArray:
    """Schwefel 2.26 about ``z* = 420.9687...`` with the CEC quadratic penalty outside [-500, 500]."""
    z = Z + 4.209687462275036e002
    d = Z.shape[1]
    r_hi = 500.0 - np.fmod(z, 500)
    m_lo = np.fmod(np.abs(z), 500)
    hi = r_hi * np.sin(np.sqrt(r_hi)) - ((z - 500.0) / 100.0) ** 2 / d
    lo = (-500.0 + m_lo) * np.sin(np.sqrt(500.0 - m_lo)) - ((z + 500.0) / 100.0) ** 2 / d
    mid = z * np.sin(np.sqrt(np.abs(z)))
    fx = -np.where(z > 500, hi, np.where(z < -500, lo, mid))
    return np.sum(fx, axis=1) + 4.189828872724338e002 * d


def katsuura(Z: FloatArray) -> FloatArray:
    d = Z.shape[1]
    p = 2.0 ** np.arange(1, 33)
    pz = Z[:, :, None] * p
    t = np.sum(np.abs(pz - np.round(pz)) / p, axis=2)
    return (np.prod((1 + np.arange(1, d + 1) * t) ** (10.0 / d**1.2), axis=1) - 1) * 10 / d**2


def lunacek_bi_rastrigin(Xh: FloatArray, mu0: float = 2.5, dd: float = 1.0) -> FloatArray:
    """Lunacek bi-Rastrigin of ``x = Xh + mu0`` (opfunu's form, no Lambda^100 in the cosine term)."""
    x = Xh + mu0
    d = x.shape[1]
    s = 1.0 - 1.0 / (2 * np.sqrt(d + 20) - 8.2)
    mu1 = -np.sqrt((mu0**2 - dd) / s)
    term1 = np.sum((x - mu0) ** 2, axis=1)
    term2 = np.sum((x - mu1) ** 2, axis=1) * s + dd * d
    return np.minimum(term1, term2) + 10 * (d - np.sum(np.cos(2 * np.pi * (x - mu0)), axis=1))


def griewank_rosenbrock(Z: FloatArray) -> FloatArray:
    """Expanded Griewank of Rosenbrock over the cyclic pairs of ``z + 1``."""
    z = Z + 1.0
    t = 100.0 * (z * z - np.roll(z, -1, axis=1)) ** 2 + (z - 1.0) ** 2
    return np.sum(t**2 / 4000.0 - np.cos(t) + 1.0, axis=1)


def expanded_schaffer_f6(Z: FloatArray) -> FloatArray:
    """Expanded Schaffer F6 over the cyclic pairs ``(z_i, z_i+1)``."""
    r2 = Z**2 + np.roll(Z, -1, axis=1) ** 2
    return np.sum(0.5 + (np.sin(np.sqrt(r2)) ** 2 - 0.5) / (1.0 + 0.001 * r2) ** 2, axis=1)


def composition_weights(D: FloatArray, sigma: float) -> FloatArray:
    """Weights ``w = exp(-|D|^2 / (2 d sigma^2)) / |D|`` of rows ``D = X - o_i`` (n, d) -> (n,); ``1e99`` at ``o_i``."""
    t = np.sum(D**2, axis=1)
    with np.errstate(divide="ignore"):
        w = np.sqrt(1.0 / t) * np.exp(-t / (2 * D.shape[1] * sigma**2))
    return np.where(t != 0, w, 1e99)


# -- one compiled kernel per opfunu function object ---------------------------------------------
# Each builder reads the shift o, matrices M (M1 = rows :d, M2 = rows d:2d) and bias of an
# opfunu object p and returns X (n, d) -> (n,). Matrix products are taken once, as opfunu
# forms them.
def _apply(M: FloatArray, V: FloatArray) -> FloatArray:
    """``M v`` for every row ``v`` of ``V (n, d)``, shape ``(n, m)``.

    A stacked matrix-vector product rounds as opfunu's ``np.dot(M, v)`` does, bit for bit;
    ``V @ M.T`` does not, and T_asy makes that matter: its outputs reach 1e13 at d = 10, where
    F8's ``cos(2 pi z)`` turns a last-bit difference into a 1e-4 relative one.
    """
    return np.matmul(M, V[:, :, None])[:, :, 0]


def _f1(p: Any) -> Kernel:
    return lambda X: sphere(X - p.f_shift) + p.f_bias


def _f2(p: Any) -> Kernel:
    return lambda X: elliptic(t_osz(_apply(p.f_matrix, X - p.f_shift))) + p.f_bias


def _f3(p: Any) -> Kernel:
    d = p.ndim
    M1, M2 = p.f_matrix[:d], p.f_matrix[d : 2 * d]
    return lambda X: bent_cigar(_apply(M2, t_asy(_apply(M1, X - p.f_shift), 0.5))) + p.f_bias


def _f4(p: Any) -> Kernel:
    return lambda X: discus(t_osz(_apply(p.f_matrix, X - p.f_shift))) + p.f_bias


def _f5(p: Any) -> Kernel:
    return lambda X: different_powers(X - p.f_shift) + p.f_bias


def _f6(p: Any) -> Kernel:
    return lambda X: rosenbrock(_apply(p.f_matrix, 2.048 * (X - p.f_shift) / 100) + 1) + p.f_bias


def _asy_rotated(p: Any, inner: Callable[[FloatArray], FloatArray], scale: float | None = None) -> Kernel:
    """F7, F8, F9: ``inner(Lambda^10 M2 T_asy^0.5(M1 (scale (x - o))))`` + bias."""
    d = p.ndim
    M1, A = p.f_matrix[:d], np.diag(lambda_diag(d, 10)) @ p.f_matrix[d : 2 * d]

    def f(X: FloatArray) -> FloatArray:
        Y = X - p.f_shift if scale is None else scale * (X - p.f_shift) / 100
        return inner(_apply(A, t_asy(_apply(M1, Y), 0.5))) + p.f_bias

    return f


def _f7(p: Any) -> Kernel:
    return _asy_rotated(p, schaffer_f7)


def _f8(p: Any) -> Kernel:
    return _asy_rotated(p, ackley)


def _f9(p: Any) -> Kernel:
    return _asy_rotated(p, weierstrass, scale=0.5)


def _f10(p: Any) -> Kernel:
    A = np.diag(lambda_diag(p.ndim, 100)) @ p.f_matrix
    return lambda X: griewank(_apply(A, 600.0 * (X - p.f_shift) / 100)) + p.f_bias


def _f11(p: Any) -> Kernel:
    lam = lambda_diag(p.ndim, 10)
    return lambda X: rastrigin(lam * t_asy(t_osz(5.12 * (X - p.f_shift) / 100), 0.2)) + p.f_bias


def _f12(p: Any) -> Kernel:
    d = p.ndim
    M1, M2 = p.f_matrix[:d], p.f_matrix[d : 2 * d]
    A = M1 @ np.diag(lambda_diag(d, 10)) @ M2
    return lambda X: rastrigin(_apply(A, t_asy(t_osz(_apply(M1, 5.12 * (X - p.f_shift) / 100)), 0.2))) + p.f_bias


def _f13(p: Any) -> Kernel:
    d = p.ndim
    M1, M2 = p.f_matrix[:d], p.f_matrix[d : 2 * d]
    A = M1 @ np.diag(lambda_diag(d, 10)) @ M2
    rounder = _opfunu_cec2013().operator.rounder  # elementwise already

    def f(X: FloatArray) -> FloatArray:
        xs = _apply(M1, 5.12 * (X - p.f_shift) / 100)
        y = rounder(xs, np.abs(xs))
        return rastrigin(_apply(A, t_asy(t_osz(y), 0.2))) + p.f_bias

    return f


def _f14(p: Any) -> Kernel:
    lam = lambda_diag(p.ndim, 10)
    return lambda X: modified_schwefel(lam * (1000 * (X - p.f_shift) / 100)) + p.f_bias


def _f15(p: Any) -> Kernel:
    A = np.diag(lambda_diag(p.ndim, 10)) @ p.f_matrix
    return lambda X: modified_schwefel(_apply(A, 1000 * (X - p.f_shift) / 100)) + p.f_bias


def _f16(p: Any) -> Kernel:
    d = p.ndim
    M1, A = p.f_matrix[:d], p.f_matrix[d : 2 * d] @ np.diag(lambda_diag(d, 100))
    return lambda X: katsuura(_apply(A, _apply(M1, 5.0 * (X - p.f_shift) / 100))) + p.f_bias


def _f17(p: Any) -> Kernel:
    sign_o = np.sign(p.f_shift)
    return lambda X: lunacek_bi_rastrigin(2 * sign_o * (10.0 * (X - p.f_shift) / 100)) + p.f_bias


def _f18(p: Any) -> Kernel:
    def f(X: FloatArray) -> FloatArray:
        y = 10.0 * (X - p.f_shift) / 100
        return lunacek_bi_rastrigin(2 * np.sign(y) * y) + p.f_bias

    return f


def _f19(p: Any) -> Kernel:
    return lambda X: griewank_rosenbrock(_apply(p.f_matrix, 5 * (X - p.f_shift) / 100)) + p.f_bias


def _f20(p: Any) -> Kernel:
    d = p.ndim
    M1, M2 = p.f_matrix[:d], p.f_matrix[d : 2 * d]
    return lambda X: expanded_schaffer_f6(_apply(M2, t_asy(_apply(M1, X - p.f_shift), 0.5))) + p.f_bias


def _composition(p: Any) -> Kernel:
    """F21-F28: ``sum_i w_i (lambda_i g_i(x) + bias_i) / sum_i w_i`` + bias, g_i compiled likewise."""
    parts = [compile_kernel(getattr(p, f"g{i}")) for i in range(p.n_funcs)]

    def f(X: FloatArray) -> FloatArray:
        G = np.stack([lam * g(X) + b for g, lam, b in zip(parts, p.lamdas, p.bias, strict=True)], axis=1)
        W = np.stack([composition_weights(X - p.f_shift[i], p.xichmas[i]) for i in range(p.n_funcs)], axis=1)
        W = W / np.sum(W, axis=1, keepdims=True)
        return np.sum(W * G, axis=1) + p.f_bias

    return f


_BUILDERS: dict[int, Callable[[Any], Kernel]] = {
    1: _f1, 2: _f2, 3: _f3, 4: _f4, 5: _f5, 6: _f6, 7: _f7, 8: _f8, 9: _f9, 10: _f10,
    11: _f11, 12: _f12, 13: _f13, 14: _f14, 15: _f15, 16: _f16, 17: _f17, 18: _f18, 19: _f19, 20: _f20,
    **{k: _composition for k in range(21, 29)},
}  # fmt: skip


def compile_kernel(p: Any) -> Kernel:
    """The vectorised kernel of an opfunu CEC-2013 object ``p`` (its exact class picks the formula)."""
    for k in CEC2013_FUNCTIONS:
        if type(p) is _opfunu_class(k):
            return _BUILDERS[k](p)
    raise TypeError(f"not an opfunu CEC-2013 function object: {type(p).__name__}")


@functools.lru_cache(maxsize=64)
def _kernel(function: int, dim: int) -> Kernel:
    return compile_kernel(_opfunu_instance(function, dim))


# -- the registered problem --------------------------------------------------------------------
@register_problem("cec2013")
class CEC2013(Problem):
    """CEC-2013 function F1-F28 on [-100, 100]^d, values as opfunu's (see the module docstring).

    Parameters
    ----------
    function
        Function number 1..28.
    dim
        Dimension; one of :func:`supported_dims` (2, 5, 10, 20, ..., 100).
    vectorised
        Evaluate batches with the vectorised kernels (default) or call opfunu point by point.
    """

    description = "CEC-2013 real-parameter benchmark F1-F28 (Liang et al. 2013), via opfunu"

    def __init__(self, function: int = 1, dim: int = 10, vectorised: bool = True) -> None:
        self.function = _check_function(function)
        dims = supported_dims(self.function)
        if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or int(dim) not in dims:
            raise MetaoptError(
                f"cec2013: F{self.function} supports dim in {{{', '.join(map(str, dims))}}} (problem.dim), got {dim!r}"
            )
        self.vectorised = bool(vectorised)
        self._opfunu = _opfunu_instance(self.function, int(dim))
        bounds = np.asarray(self._opfunu.bounds, dtype=float)
        super().__init__(
            bounds[:, 0], bounds[:, 1], x_opt=np.array(self._opfunu.x_global, dtype=float), f_opt=self._opfunu.f_global
        )
        self.title = f"CEC-2013 F{self.function}: {function_name(self.function)}"

    def _evaluate(self, X: FloatArray) -> FloatArray:
        if self.vectorised:
            return _kernel(self.function, self.dim)(X)
        # opfunu's evaluate takes one point (d,) and returns a float
        return np.array([self._opfunu.evaluate(x) for x in X], dtype=float)

    def info(self) -> dict[str, Any]:
        return {**super().info(), "description": self.title, "function": self.function}

    def __repr__(self) -> str:
        return f"CEC2013(function={self.function}, dim={self.dim})"


def cec2013_suite(dims: Iterable[int] = (10,), functions: Iterable[int] = CEC2013_FUNCTIONS) -> list[dict[str, Any]]:
    """Problem configs ``{"name": "cec2013", "function": k, "dim": d}`` for a suite sweep, dims outer.

    Each config is what ``get_problem(**{"name": ...})`` style runners take; the Hydra
    equivalent is ``-m problem=cec2013 problem.function=range(1,29) problem.dim=10,30``.
    Unsupported pairs raise :class:`MetaoptError` here, before any run starts.
    """
    configs = []
    for d in dims:
        for k in functions:
            k = _check_function(k)
            if d not in supported_dims(k):
                raise MetaoptError(f"cec2013_suite: F{k} does not support dim {d!r}; choose from {supported_dims(k)}")
            configs.append({"name": "cec2013", "function": k, "dim": int(d)})
    return configs
