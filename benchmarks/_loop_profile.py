"""Where one generation's time goes, population 50, 10-D sphere: ``pso`` and ``hod`` step by step.

Each step runs on a mid-run state (100 generations in) and is timed in CPU microseconds per
call; the steps are run in turns, many rounds, and each keeps its fastest round (on a shared
machine the fastest round is the one least disturbed by other jobs). The bare PSO's
generation is timed the same way, so every step reads as a share of it. Used by
``python benchmarks/bench_lean.py --only loop``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from _bare_pso import BUDGET, DIM, LOWER, POPSIZE, UPPER, bare_hod, bare_pso, sphere

from metaopt import FunctionProblem
from metaopt.minimize import _box_test, make_rng
from metaopt.optimizer import Optimizer
from metaopt.optimizers import hod as H
from metaopt.optimizers.pso import PSO
from metaopt.space import UnitCubeMap

GENERATIONS = 20  # the bare runs' length per call (their set-up spread over these generations)


def fastest(steps: dict[str, Callable[[], object]], number: int = 10, rounds: int = 40) -> dict[str, float]:
    """CPU microseconds per call of each step: the fastest of ``rounds`` turns of ``number`` calls."""
    best = dict.fromkeys(steps, float("inf"))
    clock = time.process_time
    for _ in range(rounds):
        for name, fn in steps.items():
            t = clock()
            for _ in range(number):
                fn()
            best[name] = min(best[name], (clock() - t) / number)
    return {k: v * 1e6 for k, v in best.items()}


def _mid_run(opt: Optimizer) -> tuple[Optimizer, np.ndarray, np.ndarray]:
    opt.setup(np.zeros(DIM), np.ones(DIM), make_rng(0), budget=BUDGET)
    cube = UnitCubeMap(LOWER, UPPER)
    for _ in range(100):
        U = opt.ask()
        opt.tell(U, sphere(cube.to_native(U)))
    U = opt.ask()
    return opt, U, sphere(cube.to_native(U))


def _bare_generation(bare: Callable[..., float]) -> Callable[[], object]:
    return lambda: bare(budget=GENERATIONS * POPSIZE)


def _rows(times: dict[str, float], scale: float) -> list[list[str]]:
    return [[k, f"{v:.1f}", f"{100 * v / scale:.0f} %"] for k, v in times.items()]


def loop_profile(rounds: int = 40) -> list[list[str]]:
    """The run loop's own steps per generation and ``pso``'s tell, against the bare PSO's whole generation."""
    opt, U, f = _mid_run(PSO(popsize=POPSIZE))
    problem, cube = FunctionProblem(sphere, LOWER, UPPER), UnitCubeMap(LOWER, UPPER)
    inside, X = _box_test(opt.lower, opt.upper), cube.to_native(U)
    history = np.empty(BUDGET)
    assert isinstance(opt, PSO)
    steps: dict[str, Callable[[], object]] = {
        "run loop: ask() (copy, shape check)": opt.ask,
        "run loop: box check of the batch": lambda: inside(U),
        "run loop: unit cube -> box": lambda: cube.to_native(U),
        "run loop: evaluate() (checks + objective)": lambda: problem.evaluate(X),
        "  of which the sphere itself": lambda: sphere(X),
        "run loop: best-so-far history": lambda: (
            np.minimum.accumulate(f, out=history[:POPSIZE]),
            np.minimum(history[:POPSIZE], 0.5, out=history[:POPSIZE]),
        ),
        "pso tell(): Eq. 16-20, in place": lambda: opt._tell_checked(U, f),
        "bare PSO, one whole generation": _bare_generation(bare_pso),
    }
    times = fastest(steps, rounds=rounds)
    times["bare PSO, one whole generation"] /= GENERATIONS
    return _rows(times, times["bare PSO, one whole generation"])


def hod_profile(rounds: int = 40) -> list[list[str]]:
    """Each step of ``HOD._tell`` on a mid-run state, against the bare PSO's and the bare HOD's generation."""
    opt, X, f = _mid_run(H.HOD(popsize=POPSIZE))
    assert isinstance(opt, H.HOD)
    rank = H.social_rank(f)
    d = H.opinion_distances(X)
    W = H.influence_weights(rank, d, opt._neighbours)
    sigma = H.noise_sigma(f, 0.1, opt._neighbours, opt._pairs)
    z = opt.rng.standard_normal(X.shape)
    drift = H.opinion_drift_fixed_order(X, W, opt._work)
    gap = -np.abs(f[opt._pairs.i] - f[opt._pairs.j])
    total = W.sum(axis=1)
    PT = np.ascontiguousarray((W / total[:, None]).T)
    steps: dict[str, Callable[[], object]] = {
        "social_rank (one sort, distinct values)": lambda: H.social_rank(f),
        "opinion_distances (cdist), O(n^2 d)": lambda: H.opinion_distances(X),
        "influence_weights (Eq. 21), O(n^2)": lambda: H.influence_weights(rank, d, opt._neighbours),
        "noise_sigma (Eq. 23), all": lambda: H.noise_sigma(f, 0.1, opt._neighbours, opt._pairs),
        "  of which portable_exp, 1225 pairs": lambda: H.portable_exp(gap),
        "  (np.exp on the same pairs, CPU-dependent)": lambda: np.exp(gap),
        "opinion_drift_fixed_order (Eq. 22), O(n^2 d)": lambda: H.opinion_drift_fixed_order(X, W, opt._work),
        "  of which the n^2 d products": lambda: np.multiply(X[:, :, None], PT[:, None, :], out=opt._work),
        "  of which the sums over j in order": lambda: np.add.reduce(opt._work, axis=0),
        "  (opinion_drift, BLAS, CPU-dependent)": lambda: H.opinion_drift(X, W),
        "standard_normal (n, d)": lambda: opt.rng.standard_normal(X.shape),
        "moving_mask + opinion_update": lambda: H.opinion_update(
            X, drift, sigma, z, H.moving_mask(f), opt.lower, opt.upper
        ),
        "whole tell()": lambda: opt._tell_checked(X, f),
        "bare HOD, one whole generation (np.exp, BLAS)": _bare_generation(bare_hod),
        "bare PSO, one whole generation": _bare_generation(bare_pso),
    }
    times = fastest(steps, rounds=rounds)
    times["bare HOD, one whole generation (np.exp, BLAS)"] /= GENERATIONS
    times["bare PSO, one whole generation"] /= GENERATIONS
    return _rows(times, times["bare PSO, one whole generation"])


def pyswarms_profile(rounds: int = 40) -> list[list[str]]:
    """The ``pyswarms_gbest`` adapter's tell: pyswarms' own backend calls and what the adapter adds around them."""
    import metaopt
    from metaopt.baselines._common import clip_to_box

    opt, U, f = _mid_run(metaopt.get_optimizer("pyswarms_gbest", popsize=POPSIZE))
    s, box = opt._swarm, opt._sandbox  # type: ignore[attr-defined]

    def sandboxed(fn: Callable[[], object]) -> Callable[[], object]:
        def run() -> None:
            with box:
                fn()

        return run

    def empty_sandbox() -> None:
        with box:
            pass

    steps: dict[str, Callable[[], object]] = {
        "pyswarms compute_pbest": lambda: opt._compute_pbest(s),  # type: ignore[attr-defined]
        "pyswarms compute_gbest (Star)": lambda: opt._top.compute_gbest(s),  # type: ignore[attr-defined]
        "pyswarms compute_velocity": sandboxed(lambda: opt._top.compute_velocity(s, opt._clamp, opt._vh, opt._bounds)),  # type: ignore[attr-defined]
        "pyswarms compute_position (periodic)": sandboxed(lambda: opt._top.compute_position(s, opt._bounds, opt._bh)),  # type: ignore[attr-defined]
        "adapter: private global stream in and out": empty_sandbox,
        "adapter: clip into the box": lambda: clip_to_box(s.position, opt.lower, opt.upper),
        "adapter: whole tell()": lambda: opt._tell_checked(U, f),
        "bare PSO, one whole generation": _bare_generation(bare_pso),
    }
    times = fastest(steps, rounds=rounds)
    times["bare PSO, one whole generation"] /= GENERATIONS
    return _rows(times, times["bare PSO, one whole generation"])


def hod_adaptive_profile(rounds: int = 40) -> list[list[str]]:
    """Each step of ``HODAdaptive._tell`` (covariance noise, the default) on a mid-run state."""
    from metaopt.optimizers import hod_adaptive as A

    opt, T, f = _mid_run(A.HODAdaptive(popsize=POPSIZE))
    assert isinstance(opt, A.HODAdaptive)
    O, F = opt.O, opt.F
    rank, k = A.dense_and_ordinal_rank(F)
    d = H.opinion_distances(O)
    W = H.influence_weights(rank, d, None)
    phi = opt._phi_table[len(rank) - 1 - k]
    z = opt.rng.standard_normal(O.shape)
    L = A.covariance_factor(O, opt._floor)[1]
    assert L is not None
    xi = (opt.S * phi)[:, None] * (z @ L.T)
    best = F == F.min()
    drift = H.opinion_drift(O, W)
    steps: dict[str, Callable[[], object]] = {
        "adopt_better (selection)": lambda: A.adopt_better(O, F, T, f),
        "dense_and_ordinal_rank (one sort)": lambda: A.dense_and_ordinal_rank(F),
        "opinion_distances (cdist), O(n^2 d)": lambda: H.opinion_distances(O),
        "influence_weights (Eq. 21), O(n^2)": lambda: H.influence_weights(rank, d, None),
        "phi by table lookup": lambda: opt._phi_table[len(rank) - 1 - k],
        "standard_normal (n, d)": lambda: opt.rng.standard_normal(O.shape),
        "covariance_factor (Cov + Cholesky)": lambda: A.covariance_factor(O, opt._floor),
        "xi = S phi (z L^T)": lambda: (opt.S * phi)[:, None] * (z @ L.T),
        "opinion_drift (BLAS), O(n^2 d)": lambda: H.opinion_drift(O, W),
        "trial_opinions": lambda: A.trial_opinions(O, drift, xi, best, opt.lower, opt.upper),
        "whole tell()": lambda: opt._tell_checked(T, f),
        "bare PSO, one whole generation": _bare_generation(bare_pso),
    }
    times = fastest(steps, rounds=rounds)
    times["bare PSO, one whole generation"] /= GENERATIONS
    return _rows(times, times["bare PSO, one whole generation"])
