"""CEC-2013 F1-F28 (problems/cec2013.py): optima, agreement with opfunu point by point, errors, configs, a run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from opfunu.cec_based import cec2013 as opfunu_cec2013

import metaopt
from metaopt import MetaoptError, get_problem
from metaopt.testing import check_problem
from problems.cec2013 import (
    CEC2013,
    CEC2013_DIMS,
    CEC2013_FUNCTIONS,
    cec2013_suite,
    composition_weights,
    supported_dims,
    t_asy,
    t_osz,
)

ROOT = Path(__file__).resolve().parents[1]
# opfunu 1.0.4's x_global is right for every function at every dimension (f(x_global) == f_global
# to 1e-8 for all 28 x 12, measured), so no function is skipped below.


def rng_for(*key: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([2013, *key])))


def report_bias(k: int) -> float:
    """f* of Fk in the CEC-2013 report: -1400, -1300, ..., -100 for F1-F14, then 100, ..., 1400."""
    return -1500.0 + 100 * k if k <= 14 else 100.0 * (k - 14)


def test_suite_listing() -> None:
    assert CEC2013_FUNCTIONS == tuple(range(1, 29))
    assert all(supported_dims(k) == CEC2013_DIMS for k in (1, 17, 28))


@pytest.mark.parametrize("k", CEC2013_FUNCTIONS)
def test_f_at_x_opt_is_the_bias_at_dim_10(k: int) -> None:
    p = get_problem("cec2013", function=k, dim=10)
    assert p.f_opt == report_bias(k)
    assert p.x_opt is not None and np.all(np.abs(p.x_opt) <= 100)
    np.testing.assert_array_equal(p.lower, -100.0)
    np.testing.assert_array_equal(p.upper, 100.0)
    for vectorised in (True, False):
        q = CEC2013(k, 10, vectorised=vectorised)
        assert q.x_opt is not None
        assert q.evaluate(q.x_opt)[0] == pytest.approx(report_bias(k), rel=1e-6, abs=0)


@pytest.mark.parametrize("k", CEC2013_FUNCTIONS)
def test_registered_problem_passes_conformance(k: int) -> None:
    """Shapes, batch == point by point, f(x_opt) == f_opt and 256 random points not below it."""
    check_problem(CEC2013(k, 10))


# every function at d = 2 and 10; d = 30 and 100 for a few (the ill-conditioned F8, the
# discontinuous F13, the composites), to keep the file fast
AGREEMENT_CASES = [
    *[(k, d) for d in (2, 10) for k in CEC2013_FUNCTIONS],
    *[(k, 30) for k in (2, 8, 9, 13, 16, 24, 28)],
    *[(k, 100) for k in (8, 13, 28)],
]


@pytest.mark.parametrize(("k", "dim"), AGREEMENT_CASES)
def test_vectorised_values_equal_opfunu_point_by_point(k: int, dim: int) -> None:
    p = CEC2013(k, dim)
    ref = getattr(opfunu_cec2013, f"F{k}2013")(ndim=dim)  # an independent opfunu object
    rng = rng_for(k, dim)
    assert p.x_opt is not None
    X = np.vstack(
        [
            rng.uniform(-100, 100, (12, dim)),
            np.clip(p.x_opt + rng.normal(0.0, 1e-2, (4, dim)), -100, 100),
            np.clip(p.x_opt + rng.normal(0.0, 3.0, (4, dim)), -100, 100),
            p.x_opt,
            np.zeros(dim),
        ]
    )
    expected = np.array([ref.evaluate(x) for x in X])
    np.testing.assert_allclose(p(X), expected, rtol=1e-9, atol=0)
    np.testing.assert_array_equal(CEC2013(k, dim, vectorised=False)(X), expected)


def test_transforms_by_hand() -> None:
    Z = np.array([[0.0, 2.0, -3.0], [1.0, -1.0, 4.0]])
    osz = t_osz(Z)
    np.testing.assert_array_equal(osz[:, 1], Z[:, 1])  # only the first and last coordinates move
    assert osz[0, 0] == 0.0 and osz[1, 0] == 1.0  # T_osz(0) = 0, T_osz(1) = exp(0) = 1
    x = np.log(3.0)  # negative branch: c1 = 5.5, c2 = 3.1
    assert osz[0, 2] == pytest.approx(-np.exp(x + 0.049 * (np.sin(5.5 * x) + np.sin(3.1 * x))), rel=1e-15)
    asy = t_asy(Z, 0.5)
    assert asy[0, 2] == -3.0 and asy[1, 1] == -1.0  # non-positive entries unchanged
    assert asy[1, 2] == pytest.approx(4.0 ** (1 + 0.5 * (2 - 1) / 2 * 2.0), rel=1e-15)
    w = composition_weights(np.array([[0.0, 0.0], [3.0, 4.0]]), sigma=10.0)
    assert w[0] == 1e99 and w[1] == pytest.approx(np.exp(-25 / 400) / 5, rel=1e-15)


@pytest.mark.parametrize("function", [0, 29, -1, 1.5, True, "3", None])
def test_bad_function_number(function: object) -> None:
    with pytest.raises(MetaoptError, match=r"function must be an integer in 1\.\.28"):
        get_problem("cec2013", function=function)


@pytest.mark.parametrize("dim", [1, 3, 15, 101, 0, 10.0, True])
def test_bad_dim_lists_the_supported_ones(dim: object) -> None:
    with pytest.raises(MetaoptError, match=r"F7 supports dim in \{2, 5, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100\}"):
        get_problem("cec2013", function=7, dim=dim)


def test_description_repr_and_info() -> None:
    p = CEC2013(5, 20)
    info = p.info()
    assert info["description"] == "CEC-2013 F5: Different Powers"
    assert info["name"] == "cec2013" and info["function"] == 5 and info["dim"] == 20 and info["f_opt"] == -1000.0
    assert CEC2013(6).info()["description"] == "CEC-2013 F6: Rotated Rosenbrock's"
    assert CEC2013(28).info()["description"] == "CEC-2013 F28: Composition Function 8"
    assert repr(p) == "CEC2013(function=5, dim=20)"


def test_suite_configs_build_every_problem() -> None:
    configs = cec2013_suite(dims=(2, 10))
    assert len(configs) == 56 and configs[0] == {"name": "cec2013", "function": 1, "dim": 2}
    assert {(c["function"], c["dim"]) for c in configs} == {(k, d) for k in range(1, 29) for d in (2, 10)}
    for c in configs[:28]:
        kwargs = {k: v for k, v in c.items() if k != "name"}
        assert get_problem(c["name"], **kwargs).dim == 2
    with pytest.raises(MetaoptError, match="does not support dim 7"):
        cec2013_suite(dims=(7,))
    with pytest.raises(MetaoptError, match=r"1\.\.28"):
        cec2013_suite(functions=(0,))


@pytest.mark.parametrize("k", [1, 9, 22])
def test_runs_through_minimize(k: int) -> None:
    p = CEC2013(k, 10)
    res = metaopt.minimize(p, "random_search", budget=200, seed=0)
    assert res.n_evals == 200
    assert p.f_opt is not None and res.f >= p.f_opt
    assert res.f == pytest.approx(float(p(res.x)[0]), rel=1e-12)
    again = metaopt.minimize(CEC2013(k, 10), "random_search", budget=200, seed=0)
    assert again.f == res.f and np.array_equal(again.x, res.x)


def test_importing_problems_does_not_load_opfunu() -> None:
    code = "import sys, metaopt; metaopt.list_problems(); assert 'opfunu' not in sys.modules, 'opfunu loaded'"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
