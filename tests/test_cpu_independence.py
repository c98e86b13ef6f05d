"""Bit-exact across CPUs: the same seeded runs under emulated CPUs give the same bits.

Another CPU is emulated on this one by the switches the libraries honour: OpenBLAS's
``OPENBLAS_CORETYPE`` (kernels without FMA), numpy's ``NPY_DISABLE_CPU_FEATURES`` (its
SSE loops instead of AVX2 / AVX-512) and glibc's ``GLIBC_TUNABLES`` (libm's ``exp``
without FMA). Each setting runs in its own process; the optimisers claimed bit-exact
(README, docs/BENCHMARKING.md) must give identical histories and results under all of
them. A probe per switch checks that the switch really changed a code path here, so the
test cannot pass because a setting was ignored.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import EMULATED_CPUS, probe_under_cpus
from metaopt.optimizers.hod import opinion_drift_fixed_order, portable_exp

BIT_EXACT = ("pso", "hod", "pyswarms_gbest", "random_search")
"""The optimisers whose results are the same bits on every CPU (the claim of the README)."""

SETTINGS = {k: v for k, v in EMULATED_CPUS.items() if "Sandybridge" not in k}

PROBE = """
import hashlib, json, math, sys, warnings
import numpy as np
from metaopt import get_problem, minimize
from metaopt.optimizers.hod import portable_exp

def digest(*arrays):
    return hashlib.sha1(b"".join(np.ascontiguousarray(a).tobytes() for a in arrays)).hexdigest()

warnings.simplefilter("ignore")
out = {}
problem = get_problem("sphere", dim=6)  # small gaps in f: the exp of Eq. 23 is not all 0
for name in sys.argv[1].split(","):
    r = minimize(problem, name, budget=1500, seed=3)
    out[name] = digest(r.history, r.x)
rng = np.random.default_rng(0)
A, B = rng.normal(size=(50, 50)), rng.normal(size=(50, 10))
x = -rng.exponential(5.0, 20_000)
out["probe: BLAS matmul"] = digest(A @ B)
out["probe: numpy sin"] = digest(np.sin(x))
out["probe: libm exp"] = digest(np.array([math.exp(v) for v in x.tolist()]))
out["probe: portable_exp"] = digest(portable_exp(x))
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def runs() -> dict[str, dict[str, str]]:
    """The probe's digests under each setting, the processes run side by side."""
    return probe_under_cpus(SETTINGS, PROBE, ",".join(BIT_EXACT))


@pytest.mark.parametrize("name", [*BIT_EXACT, "probe: portable_exp"])
def test_same_bits_under_every_emulated_cpu(runs: dict[str, dict[str, str]], name: str) -> None:
    digests = {label: r[name] for label, r in runs.items()}
    assert len(set(digests.values())) == 1, digests


def test_each_setting_really_switches_a_code_path(runs: dict[str, dict[str, str]]) -> None:
    here = runs["this CPU"]
    blas = runs["OpenBLAS Prescott kernels (no FMA, SSE3)"]
    assert blas["probe: BLAS matmul"] != here["probe: BLAS matmul"], "OPENBLAS_CORETYPE was ignored"
    simd = runs["numpy SSE3 loops, libm without FMA"]
    assert simd["probe: numpy sin"] != here["probe: numpy sin"], "NPY_DISABLE_CPU_FEATURES was ignored"
    if "fma" in Path("/proc/cpuinfo").read_text().split():  # without FMA, libm runs its SSE2 exp already
        assert simd["probe: libm exp"] != here["probe: libm exp"], "GLIBC_TUNABLES was ignored"


# -- the kernels that make hod CPU-independent ---------------------------------------------
def test_portable_exp_is_within_one_unit_in_the_last_place_of_exp() -> None:
    rng = np.random.default_rng(1)
    x = np.concatenate([-rng.exponential(5.0, 50_000), rng.uniform(-745.0, 709.0, 50_000), [-1e-300, 1e-300]])
    ours = portable_exp(x)
    ref = np.array([math.exp(v) for v in x.tolist()])
    ulps = np.abs(ours.view(np.int64) - ref.view(np.int64))
    assert ulps.max() <= 1
    assert np.count_nonzero(ulps) < 1e-2 * x.size  # nearly always the correctly rounded value
    special = portable_exp(np.array([0.0, -0.0, -np.inf, -746.0, -1e300, 1.0, -745.1]))
    assert special[:5].tolist() == [1.0, 1.0, 0.0, 0.0, 0.0]
    assert special[5] == math.exp(1.0) and special[6] == 5e-324  # the smallest subnormal


def test_fixed_order_drift_sums_in_index_order() -> None:
    rng = np.random.default_rng(2)
    O, W = rng.uniform(size=(30, 4)), rng.uniform(size=(30, 30))
    W[3] = 0.0  # an individual with no neighbour left: zero drift
    P = W / np.where(W.sum(axis=1) > 0, W.sum(axis=1), 1.0)[:, None]
    expected = np.zeros((30, 4))
    for j in range(30):  # sum_j P_ij O_j, j = 0, 1, ... (one rounding per product and per sum)
        expected = expected + P[:, j : j + 1] * O[j]
    expected[np.arange(30) != 3] -= O[np.arange(30) != 3]
    np.testing.assert_array_equal(opinion_drift_fixed_order(O, W), expected)
    assert not opinion_drift_fixed_order(O, W)[3].any()
