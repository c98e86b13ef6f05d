"""The main command's HOD on ``imu_accel`` gives the same bits under emulated CPUs.

The README's main command (``python -m metaopt problem=imu_accel optimizer=hod``) prints HOD's own
verdict before the LM polish; HOD is chaotic, so it is the same on another machine only if HOD's
kernel (``tests/test_cpu_independence.py``) and the accelerometer cost both are. The cost's
product was a BLAS one (OpenBLAS picks a kernel per CPU); :mod:`problems.imu.fit.fixed_order`
replaced it. Each setting runs in its own process (the switches act when the libraries load): the
same seeded HOD run, through the Python API with the main command's problem and optimizer (and
short runs of the other optimisers the README calls bit-exact), must give identical history, x and
f under all of them, while the product it replaced (run in the same
processes) gives other bits under OpenBLAS's other kernels, so the test cannot pass because a
setting was ignored.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import EMULATED_CPUS, probe_under_cpus
from problems.imu.fit import fixed_order

SETTINGS = EMULATED_CPUS
BLAS_SETTINGS = ("OpenBLAS Prescott kernels (no FMA, SSE3)", "OpenBLAS Sandybridge kernels (AVX, no FMA)")

PROBE = """
import hashlib, json, warnings
import numpy as np
from metaopt import get_problem, minimize

def digest(*arrays):
    return hashlib.sha1(b"".join(np.ascontiguousarray(a).tobytes() for a in arrays)).hexdigest()

warnings.simplefilter("ignore")
problem = get_problem("imu_accel")  # the main command's problem: the built-in synthetic recording
out = {}
for name in ("hod", "pso", "pyswarms_gbest", "random_search"):  # hod: the main command's; all claimed bit-exact
    r = minimize(problem, name, budget=1000 if name == "hod" else 500, seed=0)
    out[name] = digest(r.history, r.x, np.array([r.f]))
X = np.random.default_rng(0).uniform(problem.lower, problem.upper, (49, problem.dim))
K, b = problem.triad_model.Kb(X)
from problems.imu.fit.moments import coefficients
theta = coefficients(K, b, problem._center, problem.gravity)
out["cost"] = digest(problem.evaluate(X))
out["cost squared"] = digest(get_problem("imu_accel", cost="squared").evaluate(X))
out["probe: the BLAS product it replaced"] = digest(theta @ problem._F.T)
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def runs() -> dict[str, dict[str, str]]:
    """The probe's digests under each setting, the processes run side by side."""
    return probe_under_cpus(SETTINGS, PROBE)


@pytest.mark.parametrize("name", ["hod", "pso", "pyswarms_gbest", "random_search", "cost", "cost squared"])
def test_main_command_hod_same_bits_under_every_emulated_cpu(runs: dict[str, dict[str, str]], name: str) -> None:
    digests = {label: r[name] for label, r in runs.items()}
    assert len(set(digests.values())) == 1, digests


def test_other_blas_kernels_really_change_the_replaced_product(runs: dict[str, dict[str, str]]) -> None:
    here = runs["this CPU"]["probe: the BLAS product it replaced"]
    for label in BLAS_SETTINGS:
        assert runs[label]["probe: the BLAS product it replaced"] != here, f"{label}: OPENBLAS_CORETYPE was ignored"


@pytest.mark.parametrize("block", [fixed_order.BLOCK_FLOATS, 100])  # one block; 72 blocks, the last one short
def test_sample_sums_is_the_product_summed_per_candidate(monkeypatch: pytest.MonkeyPatch, block: int) -> None:
    monkeypatch.setattr(fixed_order, "BLOCK_FLOATS", block)
    rng = np.random.default_rng(4)
    theta, F = rng.normal(size=(7, 10)), np.asfortranarray(rng.normal(size=(1001, 10)))
    expected = np.sqrt(np.abs(theta @ F.T)).sum(axis=1)

    def paper_terms(excess: np.ndarray, out: np.ndarray) -> np.ndarray:
        return np.sqrt(np.abs(excess, out=out), out=out)

    np.testing.assert_allclose(fixed_order.sample_sums(theta, F, paper_terms), expected, rtol=1e-13)
    one = fixed_order.sample_sums(theta[:1], F[:1], paper_terms)  # one candidate, one sample
    assert one.shape == (1,)
    np.testing.assert_allclose(one, np.sqrt(abs(theta[0] @ F[0])), rtol=1e-15)
