"""The standard test functions: textbook values, shifted/rotated instances, true optima, configs."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from opfunu.name_based import Cigar
from pymoo.problems import get_problem as pymoo_problem
from pyswarms.utils.functions import single_obj as pyswarms_fx
from scipy.optimize import minimize as scipy_minimize

import metaopt
from metaopt import MetaoptError, get_problem
from problems.functions import STANDARD_FUNCTIONS, BenchmarkFunction, kernels

ROOT = Path(__file__).resolve().parents[1]
MIN_DIM = {"rosenbrock": 2}


def rng_for(*key: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([20261213, *key])))


def textbook(name: str, dim: int, **kw: object) -> BenchmarkFunction:
    return get_problem(name, dim=dim, shift=False, **kw)


def box_points(p: BenchmarkFunction, n: int, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(p.lower, p.upper, size=(n, p.dim))


def x_opt(p: BenchmarkFunction) -> np.ndarray:
    assert p.x_opt is not None
    return p.x_opt


def below_f_opt(p: BenchmarkFunction, f: np.ndarray) -> np.ndarray:
    """Values that beat f_opt by more than floating-point rounding of f near the optimum."""
    assert p.f_opt is not None
    return f < p.f_opt - 1e-9 * max(1.0, abs(p.f_opt))


# -- textbook values against independent implementations ----------------------------------------
@pytest.mark.parametrize("name", ["rastrigin", "rosenbrock", "ackley", "griewank", "schwefel"])
@pytest.mark.parametrize("dim", [2, 5, 13])
def test_textbook_values_match_pymoo(name: str, dim: int) -> None:
    p = textbook(name, dim)
    X = box_points(p, 200, rng_for(dim, len(name)))
    expected = pymoo_problem(name, n_var=dim).evaluate(X, return_values_of=["F"]).ravel()
    np.testing.assert_allclose(p(X), expected, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("dim", [1, 4, 10])
def test_sphere_matches_pymoo_and_pyswarms(dim: int) -> None:
    p = textbook("sphere", dim)
    X = box_points(p, 200, rng_for(dim, 1))
    # pymoo's Sphere is sum (x - 0.5)^2 on [0, 1]^d
    via_pymoo = pymoo_problem("sphere", n_var=dim).evaluate(X + 0.5, return_values_of=["F"]).ravel()
    np.testing.assert_allclose(p(X), via_pymoo, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(p(X), pyswarms_fx.sphere(X), rtol=1e-14)


@pytest.mark.parametrize("name", ["rastrigin", "rosenbrock", "ackley"])
@pytest.mark.parametrize("dim", [2, 7])
def test_textbook_values_match_pyswarms(name: str, dim: int) -> None:
    p = textbook(name, dim)
    # pyswarms refuses Ackley points outside [-32, 32], inside the textbook box [-32.768, 32.768]
    X = np.clip(box_points(p, 200, rng_for(dim, 2)), -32.0, 32.0)
    np.testing.assert_allclose(p(X), getattr(pyswarms_fx, name)(X), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("dim", [2, 6])  # opfunu needs d >= 2
def test_bent_cigar_matches_opfunu(dim: int) -> None:
    p = textbook("bent_cigar", dim)
    X = box_points(p, 50, rng_for(dim, 3))
    ref = Cigar(ndim=dim)
    np.testing.assert_allclose(p(X), [ref.evaluate(x) for x in X], rtol=1e-13)


def _styblinski_tang_loop(x: np.ndarray) -> float:
    return sum(xi**4 - 16 * xi**2 + 5 * xi for xi in x) / 2


def _ellipsoid_loop(x: np.ndarray) -> float:
    d = len(x)
    return sum(10 ** (6 * i / (d - 1)) * x[i] ** 2 for i in range(d)) if d > 1 else x[0] ** 2


@pytest.mark.parametrize(("name", "loop"), [("styblinski_tang", _styblinski_tang_loop), ("ellipsoid", _ellipsoid_loop)])
@pytest.mark.parametrize("dim", [1, 3, 8])
def test_values_match_formula_written_point_by_point(name: str, loop: Callable[[np.ndarray], float], dim: int) -> None:
    p = textbook(name, dim)
    X = box_points(p, 50, rng_for(dim, 4))
    np.testing.assert_allclose(p(X), np.array([loop(x) for x in X]), rtol=1e-12, atol=1e-12)


def test_textbook_optima_values() -> None:
    # published values ([VLSE]): Styblinski-Tang -39.16599 d, Schwefel about 0 with the rounded constant
    for dim in (1, 2, 10):
        assert textbook("styblinski_tang", dim).f_opt == pytest.approx(-39.16599 * dim, abs=2e-4 * dim)
        assert 0 < textbook("schwefel", dim).f_opt < 2e-5 * dim  # type: ignore[operator]
        for name in ("sphere", "ellipsoid", "bent_cigar", "rastrigin", "ackley", "griewank"):
            assert textbook(name, dim).f_opt == 0.0
    assert textbook("rosenbrock", 2).f_opt == 0.0
    np.testing.assert_array_equal(textbook("rosenbrock", 4).x_opt, np.ones(4))
    # the minimisers are stationary points of the 1-D terms
    z = kernels.SCHWEFEL_Z_OPT
    assert abs(math.sin(math.sqrt(z)) + math.sqrt(z) / 2 * math.cos(math.sqrt(z))) < 1e-12
    z = kernels.STYBLINSKI_TANG_Z_OPT
    assert abs(4 * z**3 - 32 * z + 5) < 1e-12


def test_schwefel_wall_is_textbook_inside_and_keeps_the_minimum_outside() -> None:
    rng = rng_for(5)
    inside = rng.uniform(-500, 500, size=(500, 4))
    np.testing.assert_array_equal(kernels.schwefel_walled(inside), kernels.schwefel(inside))
    # the bare formula beats its optimum outside the domain; the walled one never does
    outside = np.full((1, 4), (np.pi / 2 + 8 * np.pi) ** 2)  # sin(sqrt z) = 1 at z = 712.9
    f_opt = kernels.schwefel(np.full((1, 4), kernels.SCHWEFEL_Z_OPT))[0]
    assert kernels.schwefel(outside)[0] < f_opt
    far = rng.uniform(-3000, 3000, size=(5000, 4))
    assert np.all(kernels.schwefel_walled(far) >= f_opt)
    # continuous across the boundary
    edge = np.array([[500.0, 1.0, 2.0, 3.0], [500.0 + 1e-9, 1.0, 2.0, 3.0]])
    assert abs(np.diff(kernels.schwefel_walled(edge))[0]) < 1e-6


# -- instances: shift, rotation, determinism --------------------------------------------------------
@pytest.mark.parametrize("name", STANDARD_FUNCTIONS)
@pytest.mark.parametrize("rotate", [False, True])
def test_shifted_optimum_is_known_and_inside(name: str, rotate: bool) -> None:
    for dim in (MIN_DIM.get(name, 1), 5):
        p = get_problem(name, dim=dim, instance=3, rotate=rotate)
        assert p.x_opt is not None and p.f_opt is not None
        assert p(p.x_opt)[0] == p.f_opt
        assert p.f_opt == textbook(name, dim).f_opt  # shift and rotation keep the value
        width = p.upper - p.lower
        assert np.all(p.x_opt >= p.lower + 0.1 * width - 1e-12)
        assert np.all(p.x_opt <= p.upper - 0.1 * width + 1e-12)
        z_opt = x_opt(textbook(name, dim))
        assert not np.allclose(p.x_opt, z_opt)
        np.testing.assert_allclose(p.textbook_coordinates(p.x_opt)[0], z_opt)


@pytest.mark.parametrize("name", STANDARD_FUNCTIONS)
def test_unshifted_is_the_textbook_function(name: str) -> None:
    p = textbook(name, 4)
    X = box_points(p, 20, rng_for(6))
    np.testing.assert_array_equal(p.textbook_coordinates(X), X)
    assert p(x_opt(p))[0] == p.f_opt


@pytest.mark.parametrize("name", STANDARD_FUNCTIONS)
def test_instances_are_deterministic_and_distinct(name: str) -> None:
    a, b = get_problem(name, dim=6, instance=2, rotate=True), get_problem(name, dim=6, instance=2, rotate=True)
    np.testing.assert_array_equal(a.x_opt, b.x_opt)
    np.testing.assert_array_equal(a.rotation, b.rotation)
    other = get_problem(name, dim=6, instance=7, rotate=True)
    assert not np.allclose(a.x_opt, other.x_opt)
    assert not np.allclose(a.rotation, other.rotation)
    # turning the rotation on leaves the shift where it was
    np.testing.assert_array_equal(get_problem(name, dim=6, instance=2).x_opt, a.x_opt)
    # each function has its own shifts
    assert not np.allclose(a.x_opt, get_problem("sphere" if name != "sphere" else "rastrigin", dim=6, instance=2).x_opt)


def test_instances_are_the_same_in_another_process() -> None:
    code = (
        "import metaopt, numpy as np; p = metaopt.get_problem('schwefel', dim=4, instance=5, rotate=True);"
        "print(repr(p.x_opt.tolist())); print(repr(p.rotation.ravel().tolist()))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    x_line, r_line = out.stdout.strip().splitlines()
    p = get_problem("schwefel", dim=4, instance=5, rotate=True)
    assert eval(x_line) == p.x_opt.tolist()
    np.testing.assert_allclose(eval(r_line), p.rotation.ravel(), rtol=0, atol=1e-14)


@pytest.mark.parametrize("dim", [1, 2, 9])
def test_rotation_is_orthogonal_and_changes_the_landscape(dim: int) -> None:
    p = get_problem("ellipsoid", dim=dim, instance=4, rotate=True)
    R = p.rotation
    assert R is not None and R.shape == (dim, dim)
    np.testing.assert_allclose(R @ R.T, np.eye(dim), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    plain = get_problem("ellipsoid", dim=dim, instance=4)
    assert plain.rotation is None
    X = box_points(p, 20, rng_for(dim, 7))
    # distances to the optimum are kept, values are not (unless d = 1)
    np.testing.assert_allclose(
        np.linalg.norm(p.textbook_coordinates(X), axis=1), np.linalg.norm(X - p.x_opt, axis=1), rtol=1e-12
    )
    if dim > 1:
        assert not np.allclose(p(X), plain(X))


# -- the known optimum is the true minimum over the box -----------------------------------------
@pytest.mark.parametrize("name", STANDARD_FUNCTIONS)
@pytest.mark.parametrize("rotate", [False, True])
def test_no_point_of_the_box_beats_f_opt(name: str, rotate: bool) -> None:
    for instance in (1, 2):
        for dim in (MIN_DIM.get(name, 1), 2, 6):
            p = get_problem(name, dim=dim, instance=instance, rotate=rotate)
            rng = rng_for(instance, dim, int(rotate))
            X = box_points(p, 4000, rng)
            corners = np.where(rng.random((200, dim)) < 0.5, p.lower, p.upper)
            assert not np.any(below_f_opt(p, p(np.vstack([X, corners]))))


@pytest.mark.parametrize("name", STANDARD_FUNCTIONS)
@pytest.mark.parametrize("rotate", [False, True])
def test_local_polish_never_beats_f_opt(name: str, rotate: bool) -> None:
    dim = 3
    p = get_problem(name, dim=dim, instance=6, rotate=rotate)
    rng = rng_for(8, int(rotate))
    bounds = list(zip(p.lower, p.upper, strict=True))
    for x0 in box_points(p, 6, rng):
        res = scipy_minimize(lambda x: float(p(x)[0]), x0, method="L-BFGS-B", bounds=bounds)
        assert not below_f_opt(p, np.array([res.fun]))[0], (res.x, res.fun, p.f_opt)
    # and the polish started near x_opt finds f_opt at x_opt
    x0 = p.x_opt + 1e-3 * (p.upper - p.lower)
    res = scipy_minimize(lambda x: float(p(x)[0]), x0, method="L-BFGS-B", bounds=bounds)
    assert res.fun == pytest.approx(p.f_opt, abs=1e-3 * max(1.0, abs(p.f_opt)))


@settings(max_examples=150, deadline=None)
@given(
    name=st.sampled_from(STANDARD_FUNCTIONS),
    dim=st.integers(2, 8),
    instance=st.integers(0, 10_000),
    rotate=st.booleans(),
    data=st.data(),
)
def test_property_f_at_least_f_opt(name: str, dim: int, instance: int, rotate: bool, data: st.DataObject) -> None:
    p = get_problem(name, dim=dim, instance=instance, rotate=rotate)
    u = np.array(data.draw(st.lists(st.floats(0.0, 1.0), min_size=dim, max_size=dim)))
    x = p.lower + u * (p.upper - p.lower)
    f = p(x)
    assert f.shape == (1,) and np.isfinite(f[0])
    assert not below_f_opt(p, f)[0]
    assert p.lower[0] <= p.x_opt[0] <= p.upper[0]


# -- residual forms ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["sphere", "ellipsoid", "bent_cigar", "rosenbrock"])
def test_residuals_square_to_the_objective(name: str) -> None:
    p = get_problem(name, dim=5, instance=2, rotate=True)
    assert p.has_residuals
    X = box_points(p, 30, rng_for(9))
    np.testing.assert_allclose(np.sum(p.residuals(X) ** 2, axis=1), p(X), rtol=1e-12)
    np.testing.assert_allclose(p.residuals(p.x_opt), 0.0, atol=0)


def test_multimodal_functions_have_no_residual_form() -> None:
    for name in ("rastrigin", "ackley", "griewank", "schwefel", "styblinski_tang"):
        p = get_problem(name, dim=3)
        assert not p.has_residuals
        with pytest.raises(MetaoptError, match="no residual form"):
            p.residuals(np.zeros(3))


# -- input validation ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", STANDARD_FUNCTIONS)
def test_shapes_and_wrong_dimension(name: str) -> None:
    p = get_problem(name, dim=4)
    x = (p.lower + p.upper) / 2
    assert p(x).shape == (1,)
    assert p(np.vstack([x, x, x])).shape == (3,)
    assert p(x)[0] == p(np.vstack([x, p.x_opt]))[0]
    with pytest.raises(MetaoptError, match=r"shape \(n, 4\)"):
        p(np.zeros(3))
    with pytest.raises(MetaoptError, match=r"shape \(n, 4\)"):
        p(np.zeros((2, 5)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dim": 0}, "dim must be an integer >= 1"),
        ({"dim": 2.5}, "dim must be an integer"),
        ({"dim": True}, "dim must be an integer"),
        ({"instance": -1}, "instance must be a non-negative integer"),
        ({"shift": "yes"}, "shift must be true or false"),
        ({"rotate": 1}, "rotate must be true or false"),
        ({"dim": 3, "lower": [0.0, 0.0]}, r"shapes \(2,\) and \(3,\)"),
        ({"dim": 2, "lower": 1.0, "upper": 0.0}, "lower bound must be below upper bound"),
        ({"dim": 2, "shift": False, "lower": 1.0}, "textbook optimum 0.0 lies outside the bounds"),
        ({"bogus": 1}, "has no parameter 'bogus'"),
    ],
)
def test_bad_arguments_raise_clear_errors(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(MetaoptError, match=message):
        get_problem("sphere", **kwargs)


def test_rosenbrock_needs_two_dimensions() -> None:
    with pytest.raises(MetaoptError, match="'rosenbrock': dim must be an integer >= 2"):
        get_problem("rosenbrock", dim=1)


def test_bound_overrides() -> None:
    p = get_problem("rastrigin", dim=3, lower=[-1.0, -2.0, -3.0], upper=4.0, instance=9)
    np.testing.assert_array_equal(p.lower, [-1.0, -2.0, -3.0])
    np.testing.assert_array_equal(p.upper, [4.0, 4.0, 4.0])
    assert np.all((p.x_opt > p.lower) & (p.x_opt < p.upper))
    assert p(p.x_opt)[0] == 0.0
    from omegaconf import OmegaConf  # Hydra hands lists over as ListConfig

    q = get_problem("rastrigin", dim=3, lower=OmegaConf.create([-1.0, -2.0, -3.0]), upper=4.0, instance=9)
    np.testing.assert_array_equal(q.x_opt, p.x_opt)


# -- registry, configs, run loop -------------------------------------------------------------------
def test_registry_lists_the_standard_functions() -> None:
    names = metaopt.list_problems()
    assert set(STANDARD_FUNCTIONS) <= set(names)
    for name in STANDARD_FUNCTIONS:
        p = get_problem(name)
        assert p.name == name and p.dim == 10 and p.shift and not p.rotate and p.instance == 1
        info = p.info()
        assert info["name"] == name and info["f_opt"] == p.f_opt and len(info["x_opt"]) == 10
        assert info["instance"] == 1 and info["shift"] is True and info["rotate"] is False


def test_minimize_runs_on_a_standard_function() -> None:
    res = metaopt.minimize("rastrigin", "random_search", budget=1000, seed=0)
    assert res.n_evals == 1000 and res.f_opt == 0.0
    assert 0.0 < res.f < 400.0
    again = metaopt.minimize("rastrigin", "random_search", budget=1000, seed=0)
    assert again.f == res.f
